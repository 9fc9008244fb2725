# Identification of the UR5 (example-robot-data): its 36 base inertial parameters and the
# viscous and Coulomb friction of its 6 joints. NOT an experiment config: run it with
# `tarek identify configs/identify_ur5.yaml`.
# The simulated arm carries an unknown 1.5 kg tool on its last link; a PID computed-torque
# controller (on the nominal model, which does not know the tool) tracks a 5-harmonic Fourier
# motion (period 10 s, 2 periods) whose coefficients minimize the condition number of the
# stacked base regressor within the joint limits below. Measurement noise (seeded): 0.005 deg
# on positions, 0.5 N m on the torques of joints 1-3 and 0.1 N m on joints 4-6.
description: "UR5 with an unknown 1.5 kg tool: 36 base parameters + friction from a simulated exciting run"
robot: ur5
excitation:
  harmonics: 5
  frequency_hz: 0.1
  periods: 2
  center_deg: [0, -90, 0, -90, 0, 0]
  limits:
    lower_deg: [-170, -180, -150, -180, -170, -180]
    upper_deg: [170, 0, 150, 0, 170, 180]
    velocity_fraction: 0.8   # of the URDF's 180 deg/s
    acceleration_deg_s2: 300
  samples: 60
  max_iterations: 40
simulation:
  control_rate_hz: 1000
  plant_step_s: 5.0e-4
  controller: {type: pid, kp: 400, kd: 40, ki: 0}
  friction:
    viscous: [2.0, 2.0, 1.5, 0.5, 0.5, 0.5]
    coulomb: [3.0, 3.0, 2.0, 0.8, 0.8, 0.8]
  payload: {link: 6, mass_kg: 1.5, position_m: [0.0, 0.0, 0.08]}
  position_noise_deg: 0.005
  torque_noise_nm: [0.5, 0.5, 0.5, 0.1, 0.1, 0.1]
  seed: 0
validation:
  duration_s: 10.0
estimation:
  weighted: true
  friction: true
physically_consistent:
  enabled: true
