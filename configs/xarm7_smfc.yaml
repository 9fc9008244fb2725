# xArm7 (example-robot-data) under sliding mode fuzzy control with the slope and layers
# `tarek tune` proposes for 2 kHz control and encoder-like noise (0.005 deg, 0.2 deg/s).
# ur5_smfc's lambda = 50, n = 0.1 need up to 1.9e4 1/s here (the light distal links: joint7
# carries 0.17 kg) and the torque chatters; these need 1000 1/s on every joint (kappa T = 0.5)
# and it does not (docs/tuning.md has the before/after numbers). The error bound n / lambda
# (0.25 to 6.6 deg) is the worst case over +-15 % mass errors; the run stays far inside it.
description: "xArm7, SMFC with tarek tune's lambda and n for 2 kHz, Fourier trajectory, noisy encoders"
extends: ur5_smfc.yaml
robot: xarm7
trajectory:
  type: fourier
  frequency_hz: 0.2
  cos_deg: [20, -5]
  offset_deg: [0, 20, 0, 80, 0, 60, 0]
controller:
  lambda: 12.6191
  n: [0.248286, 0.0547968, 0.37601, 0.108182, 0.834265, 0.75761, 1.4474]
measurement:
  position_noise_deg: 0.005
  velocity_noise_deg_s: 0.2
