# @package _global_
# A recorded flow in the open dataset format (docs/dataset.md), made by
#   python -m dynobs.data import FILE --to DATASET.zarr   (or: python -m dynobs.solver.example --to DIR)
# and run with
#   python -m dynobs.run solver=file solver.path=DATASET.zarr solver.sensor=NAME solver.cp=NAME2 \
#       solver.path_test=TEST.zarr          (or solver.split=T: the testing part of one record starts at T)
# or, the same, with the keys under source.* (conf/source/file.yaml):
#   python -m dynobs.run source=file source.path=DATASET.zarr source.sensor=NAME
# A file provides snapshots and signals only: no Wiener oracle (no noise responses), no sensor noise.
# The time scales below are those of the example dataset (the Ginzburg–Landau amplifier sampled
# every 0.5, as python -m dynobs.solver.example writes it); set data.*, pod.*, ident.* and
# validation.* to the time scales of your record.
defaults:
  - /schema/solver@solver: file
  - _self_

data:
  learn_duration: 3600.0
  test_duration: 1100.0
pod:
  n_snap_pod: 1500
  dt: 0.5
  t_start: 100.0
  k: 12
ident:
  t0: 100.0
  dt_section: 50.0
  n_snap: 2000
validation:
  t_start: 100.0
  window: [200.0, 1000.0]
  fields_at: [110.0, 200.0]
  transient_window: 10.0
compare:
  field_at: [500.0]      # instants of the testing run where experiment=compare_file compares fields
