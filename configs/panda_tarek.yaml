# TAREK on the Franka Panda (example-robot-data, fingers locked): the filter estimates
# q, v and all 43 base inertial parameters from position measurements only, starting
# from a deliberately wrong model (every link 30 % heavier), while the controller tracks an
# exciting motion (different frequencies per joint, within the joint limits) on the
# filter's estimates. The controller is the sliding mode controller (SMC), its P and Q
# computed for +-30 % mass error around that initial model. With position measurements
# only, 43 parameters converge slowly: the filter must stay cautious (small P0_theta and
# Q2) or nonphysical intermediate estimates make the controller's model indefinite and
# the loop diverges (seen with P0_theta = 1e-5 after 1.9 s, and with P0_theta = 3e-6,
# Q2 = 3e-8 after 4.1 s). In 8 s the relative parameter error falls only from 30 % to 29.6 %.
# panda_tarek_consistent.yaml estimates the same arm's parameters in a physically
# consistent (log-Cholesky) form and gets to 0.5 %.
# Beyond the Panda's limits, on purpose: from t = 2.5 s the SMC on those estimates commands up to
# 122 N m on the wrist (joints 5-7, URDF effort 12 N m; joint 6 beyond it 28 % of the run), 94 N m
# on joint 4 (87 N m), and joint 7 turns at up to 10 rad/s (URDF 2.61 rad/s): this config shows
# what the slowly converging 43-parameter filter does to the controller, not a motion a real
# Panda could make. With
# plant.torque_limit_nm: urdf the run still ends ok, with joint 6's error up to 8.7 deg (1.1 deg
# without); panda_tarek_consistent stays within every limit.
description: "Panda, EKF over all 43 base parameters + SMC, initial model 30 % heavier; explores beyond the wrist's torque and speed limits (up to 122 N m against 12 N m from t = 2.5 s, the cost of the slow estimate)"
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
  parameters: base
  R: 1.0e-6
  Q1: 0.01
  Q2: 1.0e-7
  P0_q: 1.0e-6
  P0_v: 1.0e-4
  P0_theta: 1.0e-6
