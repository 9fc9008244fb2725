# UR5 (example-robot-data) under sliding mode fuzzy control, tracking the smooth
# Fourier motion of ur5_pid. The controller's model is 10 % heavier than the plant and
# its gains are designed for +-15 % mass error on every link. A gentler slope and a wider
# layer than the two-link arm's (|e| <= n / lambda = 0.11 deg) keep the surface dynamics
# slow (required_rate_hz below 300 1/s), so 2 kHz control is ample.
description: "UR5, SMFC, Fourier trajectory on all joints, controller model 10 % heavier, +-15 % mass bounds"
extends: ur5_pid.yaml
control_rate_hz: 2000
plant_step_s: 2.5e-4
controller:
  type: smfc
  lambda: 50
  n: 0.1
  eta: 0.5
  bounds:
    mass_error_fraction: 0.15
controller_model:
  mass_scale: 1.1
