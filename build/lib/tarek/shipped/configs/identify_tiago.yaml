# Identification of a real TIAGo arm from its raw logs (data/tiago/, FIGAROH's example data,
# Apache-2.0; provenance and constants in data/tiago/README.md). NOT an experiment config: run
# it with `tarek identify configs/identify_tiago.yaml`.
#
# The logs are read as the robot PC wrote them: three files (position, velocity, effort) on
# one uneven clock (7.7 to 12.3 ms steps), resampled to 100 Hz; columns by joint name; effort
# turned into joint torque by reduction ratio x motor constant per joint. The torso and the
# arm move the model; the base, head and hand are locked. FIGAROH fits on rows 921 to 6791
# (the excitation; the arm rests before and after).
description: "TIAGo arm (7 joints + torso) from a real recording: raw logs, effort to torque"
robot: data/tiago/tiago_48_hey5.urdf
joints: [torso_lift_joint, arm_1_joint, arm_2_joint, arm_3_joint, arm_4_joint, arm_5_joint, arm_6_joint, arm_7_joint]
data:
  file: [../data/tiago/tiago_position.csv, ../data/tiago/tiago_effort.csv]
  time_column: t
  position_column: "- {joint}_position"
  torque_column: "- {joint}_effort"
  velocity_column: null   # the controller's velocity is filtered (about 0.2 s lag): differentiate q
  resample_hz: 100
  rows: [921, 6791]
  validation_fraction: 0.25
  # reduction ratio x motor constant (data/tiago/README.md); the torso's effort is taken as N
  torque_gain: [1, 13.6, 13.6, -8.7, -8.7, -20.5968, -20.5968, -20.5968]
  derivatives: {window_s: 0.2}
estimation:
  friction: true
  coulomb: tanh            # smooth Coulomb friction: the slow and sticking samples stay in the fit
  coulomb_speed_deg_s: 1.0
  offsets: true            # a constant torque per joint (sensor bias, cables)
  armature: true           # rotor inertia (arm_1's is absorbed by its link's inertia about the axis)
  # the torso's effort is not a force in N: it moves the model but is not fitted
  fit_joints: [arm_1_joint, arm_2_joint, arm_3_joint, arm_4_joint, arm_5_joint, arm_6_joint, arm_7_joint]
physically_consistent:
  enabled: true
