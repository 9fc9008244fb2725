# Franka Panda (example-robot-data, fingers locked) under sliding mode control with
# boundary layer: every joint follows a cosine around the robot's ready pose. The
# controller's model is 10 % lighter than the plant; P and Q are computed for +-15 %
# mass error on every link over the region the trajectory visits. |e| <= n / lambda =
# 0.11 deg; the surface dynamics need at most about 1e3 1/s (required_rate_hz), 2 kHz control.
description: "Panda (fingers locked), SMC, cosine motion around the ready pose, controller model 10 % lighter, +-15 % mass bounds"
robot: panda
locked_joints: [panda_finger_joint1, panda_finger_joint2]
duration: 4.0
control_rate_hz: 2000
plant_step_s: 2.5e-4
trajectory:
  type: fourier
  frequency_hz: 0.25
  cos_deg: [15]
  offset_deg: [0, -45, 0, -135, 0, 90, 45]
controller:
  type: smc
  lambda: 50
  n: 0.1
  k: 5
  bounds:
    mass_error_fraction: 0.15
controller_model:
  mass_scale: 0.9
