# Section 7.1.3 / 7.2.2: sliding mode fuzzy control (Palm's diagonal form, chapter VI)
# on the difficult trajectory with Table 7.1's mismatch: lambda = 250 and the boundary
# layers n = 0.025 / 0.030 of Table 7.3 normalize the phase plane; K_iFz|max is computed
# from Table 7.1's maximum mass errors (printed as bounds.K with beta, G, F, U).
#
# Control rate: inside the layer s_i' = -(A_ii G_i K_i / n_i) s_i + ..., with
# A = M^-1 M_hat; for the computed gains that rate is printed as required_rate_hz
# (about 1.7e3 and 8.1e3 1/s): a sampled loop needs rate * T < 2, so 10 kHz.
description: "Section 7.2.2: SMFC (diagonal 7x7 rule table, boundary layer), difficult trajectory, Table 7.1 mismatch, 10 kHz"
extends: ch7_pid_test1.yaml
control_rate_hz: 10000
plant_step_s: 1.0e-4
controller:
  type: smfc
  lambda: 250
  n: [0.025, 0.030]
  eta: 1.0
  bounds:
    mass_error_kg: {link1: 0.88, link2: 0.76}
