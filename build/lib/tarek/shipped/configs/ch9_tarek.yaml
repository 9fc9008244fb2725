# Section 9.4: TAREK, the sliding mode fuzzy controller driven by the extended Kalman
# filter's estimates, with position measurements only. The horizontal arm of
# urdf/two_link_planar.urdf (true theta = p1..p4 = [0.24, 0.06, 0.09, 0] kg m^2), the
# filter starting from [0.3, 0.2, 0.1, 0], R = 1e-4 I, Q1 = 0.01 I, Q2 = 0.0025 I,
# P(0) = 1e-4 I, the difficult trajectory, and the SMFC parameters of chapter VII: lambda,
# the boundary layers and the published gains K_Fz|max = 150.4 / 157 ("all parameters of
# the SMFC controller"); G = 1 because the controller's model is the filter's own
# estimate. 10 kHz control and measurement sampling (the SMFC's surface rate).
description: "Section 9.4: TAREK (EKF + SMFC), planar two-link arm, position measurements only, no noise"
robot: urdf/two_link_planar.urdf
duration: 6.28
control_rate_hz: 10000
plant_step_s: 1.0e-4
trajectory: {type: difficult}
controller:
  type: smfc
  lambda: 250
  n: [0.025, 0.030]
  K_Fz_max: [150.4, 157.0]
  G: [1.0, 1.0]
estimator:
  type: ekf
  parameters: planar
  initial_estimate: [0.3, 0.2, 0.1, 0.0]
  R: 1.0e-4
  Q1: 0.01
  Q2: 0.0025
  P0_q: 1.0e-4
  P0_v: 1.0e-4
  P0_theta: 1.0e-4
