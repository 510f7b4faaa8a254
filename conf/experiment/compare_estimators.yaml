# @package _global_
# §5 of the paper (Figures 13, 14, 15): the identified observer against the Galerkin-Kalman observer
# (§3, §5.1) and LSE (§5.2) from the sensor layouts of Figure 15, plus two estimators past the paper (the
# time-delay LSE from s and the observer from two or three wall sensors), all on the same testing run and
# POD basis; one comparison table (comparison.csv), the §5 claims checked in report.md, everything in run.rrd.
# Paper grid, 2 cores: ~5 min for the full-domain impulse response of w (once, cached) + ~4 min per run.
#   nice -n 10 python -m dynobs.run experiment=compare_estimators
# The Ginzburg–Landau version (the layouts c-f need the boundary layer's sensor arrays): experiment=compare_gl.
defaults:
  - /estimator:
      - observer
      - galerkin_kalman
      - lse_c
      - lse_d
      - lse_e
      - lse_f_caption
      - lse_f_text
      - lse_d_all_modes
      - lse_s
      - lse_delay_s
      - observer_two
      - observer_two_near
      - lse_three
      - observer_three
  - _self_

experiment: compare_estimators
task: compare
galerkin:
  k_study: [10, 20, 30, 40, 50, 60, 70, 80, 90, 100, 120, 150]
  stride_study: [1, 2, 4, 8, 16]         # snapshot interval 5, 10, 20, 40, 80
  length_study: [500, 1000, 1500, 2000, 2500, 3500]
compare:
  q_study:
    layouts: [s]
    q: [1, 50, 100, 200, 300, 350, 400, 425, 450, 475, 500, 600, 800]
    ridge: 1.0e-6            # s is narrow-band: its lagged samples are nearly collinear
