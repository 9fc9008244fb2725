# UR5 (example-robot-data) under PID computed torque, tracking a smooth two-harmonic
# Fourier motion on all six joints around a working pose. The controller's model
# is 20 % heavier than the plant (every link's mass and inertia x 1.2).
description: "UR5, PID-CTC, Fourier trajectory on all joints, controller model 20 % heavier"
robot: ur5
duration: 5.0
control_rate_hz: 1000
plant_step_s: 2.0e-4
trajectory:
  type: fourier
  frequency_hz: 0.2
  cos_deg: [20, -5]   # cosines only: the motion starts at rest, where the plant starts
  offset_deg: [0, -90, 90, -90, -90, 0]
controller:
  type: pid
  kp: 100
  kd: 20
  ki: 500
controller_model:
  mass_scale: 1.2
