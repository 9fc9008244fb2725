# A config for any arm: nothing in it depends on the number or names of the joints,
# so the robot swaps with one line, e.g. `tarek run generic_pid --set robot=ur5`.
# Every joint follows the same smooth Fourier motion around zero; the controller's
# model is 10 % lighter than the plant.
description: "Any arm, PID-CTC, Fourier motion on every joint, controller model 10 % lighter"
robot: urdf/two_link_arm.urdf
duration: 3.0
control_rate_hz: 1000
plant_step_s: 2.0e-4
trajectory:
  type: fourier
  frequency_hz: 0.25
  cos_deg: [15]   # a cosine starts at rest, where the plant starts
controller:
  type: pid
  kp: 100
  kd: 20
  ki: 500
controller_model:
  mass_scale: 0.9
