# @package _global_
# §5 of the paper on the Ginzburg–Landau amplifier, where the true system is known: the identified
# observer, the Galerkin-Kalman observer, the static LSE from s and the time-delay LSE from s (FIT_E against q),
# against the Kalman filter of the true system (the best any of them can do).
# ~1 min on 2 cores.   python -m dynobs.run experiment=compare_gl
defaults:
  - /estimator:
      - observer
      - galerkin_kalman
      - lse_s
      - lse_delay_s
      - true_kalman
  - override /solver: ginzburg_landau
  - _self_

experiment: compare_gl
task: compare
galerkin:
  k: 12
  k_study: [2, 4, 6, 8, 10, 12, 16, 20, 24]
  stride_study: [1, 2, 4, 8]
  length_study: [10, 25, 50, 100]
compare:
  field_at: [500.0]
  estimators:
    lse_delay_s:
      q: 800
  q_study:
    layouts: [s]
    q: [1, 10, 25, 50, 100, 200, 300, 400, 600, 800, 1000]
    ridge: 1.0e-6
