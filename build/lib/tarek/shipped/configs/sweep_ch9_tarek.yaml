description: >-
  TAREK (chapter IX) from 300 random initial estimates of p1..p4 (every one a positive definite
  mass matrix) and noise seeds, with 0.01 deg position noise: on the difficult trajectory
  (ch9_tarek_noise, weakly exciting) and on the exciting one (ch9_tarek_exciting).
experiment: [ch9_tarek_noise, ch9_tarek_exciting]
set: {measurement.position_noise_deg: 0.01}
random:
  samples: 300
  seed: 3
  keys:
    estimator.initial_estimate.0: {uniform: [0.2, 0.4]}
    estimator.initial_estimate.1: {uniform: [0.1, 0.3]}
    estimator.initial_estimate.2: {uniform: [0.05, 0.12]}
    estimator.initial_estimate.3: {uniform: [-0.02, 0.02]}
    seed: {integers: [0, 1000000]}
