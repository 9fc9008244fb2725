# TAREK on the Franka Panda (example-robot-data, fingers locked): the filter estimates
# q, v and the inertial parameters from position measurements only, starting from a
# deliberately wrong model (every link 30 % heavier), while the controller tracks an
# exciting motion (different frequencies per joint, within the joint limits) on the
# filter's estimates. The controller is the sliding mode controller (SMC), its P and Q
# computed for +-30 % mass error around that initial model.
# theta is every body's 10 log-Cholesky parameters (70 values, 84 filter states): every
# estimate is then a physical mass distribution, so the controller's model stays positive
# definite however far the filter moves. P0_theta = 0.1 is a prior standard deviation of
# 0.32 in log units (a body's mass is e^(2 alpha): about a factor 1.9 at one sigma), a loose
# prior around the 30 % the initial model is off (P0_theta 1e-2 reaches 0.8 %, 1e-3 1.0 %,
# 1e-4 1.7 %, 1e-6 17 % in 8 s). With the 43 base
# parameters as theta instead (parameters: base) the filter had to stay cautious
# (P0_theta <= 1e-6: larger ones made the model indefinite and the loop diverge) and the
# relative base-parameter error only fell from 30 % to 29.6 % in 8 s; here it falls to ~0.5 %.
description: "Panda, EKF over every link's log-Cholesky inertial parameters + SMC, initial model 30 % heavier"
robot: panda
locked_joints: [panda_finger_joint1, panda_finger_joint2]
duration: 8.0
control_rate_hz: 1000
plant_step_s: 2.5e-4
trajectory:
  - {type: fourier, frequency_hz: 0.20, cos_deg: [30, 10]}
  - {type: fourier, frequency_hz: 0.25, cos_deg: [25, -8], offset_deg: -45}
  - {type: fourier, frequency_hz: 0.30, cos_deg: [30, 10]}
  - {type: fourier, frequency_hz: 0.35, cos_deg: [25, -8], offset_deg: -135}
  - {type: fourier, frequency_hz: 0.40, cos_deg: [30, 10]}
  - {type: fourier, frequency_hz: 0.45, cos_deg: [25, -8], offset_deg: 90}
  - {type: fourier, frequency_hz: 0.50, cos_deg: [30, 10], offset_deg: 45}
controller:
  type: smc
  lambda: 20
  n: 0.5
  k: 5
  bounds:
    mass_error_fraction: 0.3
controller_model:
  mass_scale: 1.3
estimator:
  type: ekf
  parameters: consistent
  R: 1.0e-6
  Q1: 0.01
  Q2: 1.0e-7
  P0_q: 1.0e-6
  P0_v: 1.0e-4
  P0_theta: 0.1
