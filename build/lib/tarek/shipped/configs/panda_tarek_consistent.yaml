# panda_tarek with theta = every body's 10 log-Cholesky parameters (70 values, 84 filter
# states) instead of the 43 base parameters: every estimate is then a physical mass
# distribution, so the controller's model stays positive definite however far the filter
# moves, and the filter can start with a realistic prior. P0_theta = 0.1 is a prior
# standard deviation of 0.32 in log units (a body's mass is e^(2 alpha): about a factor 1.9
# at one sigma), a loose prior around the 30 % the initial model is off. The relative
# base-parameter error falls from 30 % to 1 % in 1.2 s and 0.5 % in 8 s (panda_tarek:
# 29.6 %); P0_theta 1e-2 reaches 0.8 %, 1e-3 1.0 %, 1e-4 1.7 %, 1e-6 17 % in 8 s.
description: "Panda, EKF over every link's log-Cholesky inertial parameters + SMC, initial model 30 % heavier"
extends: panda_tarek.yaml
estimator:
  parameters: consistent
  P0_theta: 0.1
