# Identification of the two-link arm of chapters II and VII (urdf/two_link_arm.urdf).
# NOT an experiment config: run it with `tarek identify configs/identify_two_link.yaml`.
# The simulated arm carries an unknown 0.5 kg payload at the end of link 2 and has joint
# friction; a PID tracks a 5-harmonic Fourier motion (period 5 s) whose coefficients are
# optimized for the condition number of the stacked base regressor, recorded for 4 periods. Positions are measured
# with 0.01 deg noise, torques with 0.05 N m noise (seeded).
description: "two-link arm: 6 base parameters + friction from a simulated exciting run"
robot: urdf/two_link_arm.urdf
excitation:
  harmonics: 5
  frequency_hz: 0.2
  periods: 4
  center_deg: [0, 0]
  limits:
    lower_deg: [-120, -120]
    upper_deg: [120, 120]
    velocity_deg_s: 180
    acceleration_deg_s2: 600
  samples: 100
  max_iterations: 60
simulation:
  control_rate_hz: 1000
  plant_step_s: 2.0e-4
  controller: {type: pid, kp: 400, kd: 40, ki: 0}
  friction: {viscous: [0.2, 0.1], coulomb: [0.3, 0.2]}
  payload: {link: 2, mass_kg: 0.5}
  position_noise_deg: 0.01
  torque_noise_nm: 0.05
  seed: 0
validation:
  duration_s: 10.0
estimation:
  weighted: true
  friction: true
physically_consistent:
  enabled: true
