# @package _global_
# §5 of the paper on a recorded flow (source=file): the identified observer against LSE (Eq. 5.1) from s, LSE
# with time delays from s, and the static LSE from any sensors of the file (lse_sensors; default s alone), on one
# testing run and POD basis; comparison.csv, claims.csv, run.rrd. The Galerkin-Kalman observer and the Kalman
# filter of the true system need the flow's operator, which a file does not hold (refused, naming the capability).
# The example dataset (GL, 2 cores): ~15 s.
#   python -m dynobs.run experiment=compare_file source=file source.path=example/learn.zarr \
#       source.path_test=example/test.zarr source.sensor=s source.cp=cp \
#       'compare.estimators.lse_sensors.sensors=[s,NAME2]'
defaults:
  - /estimator:
      - observer
      - lse_sensors
      - lse_delay_s
  - _self_

experiment: compare_file
task: compare
compare:
  primary: observer
  estimators:
    lse_delay_s:
      q: 400           # 200 time units of s at the example's dt = 0.5 (set it to your record's convective delay)
