description: >-
  Monte Carlo robustness of section 7.2.2: 1000 true arms whose link masses lie anywhere within
  Table 7.1's maximum errors of the estimate (m1 = 2.5 +- 0.88 kg, m2 = 2.5 +- 0.76 kg, the
  bounds the SMC and SMFC gains are computed for), for PID, SMC and SMFC at 10 kHz, on the same
  1000 arms.
experiment: [ch7_pid_test1, ch7_smc, ch7_smfc]
set: {control_rate_hz: 10000, plant_step_s: 1.0e-4}
random:
  samples: 1000
  seed: 1
  keys:
    plant.link_masses_kg.link1: {uniform: [1.62, 3.38]}
    plant.link_masses_kg.link2: {uniform: [1.74, 3.26]}
