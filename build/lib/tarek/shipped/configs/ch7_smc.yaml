# Section 7.1.2 / 7.2.2: sliding mode control with boundary layer (Chen et al., eq. 4.55)
# on the difficult trajectory with Table 7.1's mismatch. Table 7.3: lambda = 250,
# n = 0.025 / 0.030, k = 120 / 70. P and Q are computed from Table 7.1's maximum mass
# errors (0.88 kg, 0.76 kg) over the region the trajectory visits.
#
# Control rate: inside the boundary layer s obeys M s' = -(Q/n + P) s + ..., a filter of
# rate (Q_i/n_i + P_i) (M^-1)_ii = about 1.6e3 1/s (joint 1) and 3.7e3 1/s (joint 2) for
# these gains (printed as required_rate_hz). A zero-order hold of period T is stable only
# for rate * T < 2 and smooth for rate * T < 1: 1 kHz (rate * T = 3.7) chatters and
# diverges, 10 kHz (0.37) is smooth. The dissertation's "400 Hz control bandwidth"
# cannot be a sample rate for these gains.
description: "Section 7.2.2: SMC with boundary layer, Table 7.3, difficult trajectory, Table 7.1 mismatch, 10 kHz"
extends: ch7_pid_test1.yaml
control_rate_hz: 10000
plant_step_s: 1.0e-4
controller:
  type: smc
  lambda: 250
  n: [0.025, 0.030]
  k: [120, 70]
  bounds:
    mass_error_kg: {link1: 0.88, link2: 0.76}
