# Section 9.4 with measurement noise: as ch9_tarek, and the sampled joint positions carry
# Gaussian noise of 0.01 deg standard deviation (about 1.7e-4 rad, a 15-bit encoder).
# R stays the dissertation's 1e-4 rad^2, far above that variance: a filter tuned to the
# true variance (R = 3e-8) passes the noise into v_hat and theta_hat, and the SMFC with
# lambda = 250 turns it into torques that destabilize the loop (diverges in 0.2 s, as
# does R = 1e-6). The sigma-modification keeps theta within physical a priori bounds.
# Beyond the arm's torque limit at one sample: at t = 0 the SMFC acts on the first, noisy
# measurement and commands 114 N m on joint 1 and 61 N m on joint 2 (two_link_planar.urdf: 50 N m;
# the dissertation's arm has no actuator limits); every later sample stays within. With
# plant.torque_limit_nm: urdf the actuators clip that one sample (max error 0.021 deg instead of 0.023).
description: "TAREK with 0.01 deg position noise, R = 1e-4, sigma-modification; its first sample exceeds the URDF's 50 N m (114 N m at t = 0, the SMFC on the first noisy measurement)"
extends: ch9_tarek.yaml
seed: 1
measurement:
  position_noise_deg: 0.01
estimator:
  theta_min: [0.1, 0.02, 0.0, -0.05]
  theta_max: [0.5, 0.3, 0.2, 0.05]
  alpha: 100
