# @package _global_
# source=file: a dataset in the open format (docs/dataset.md) as the flow, its keys under source.*:
#   python -m dynobs.run source=file source.path=DATASET.zarr source.sensor=NAME [source.cp=NAME2]
#       [source.path_test=TEST.zarr | source.split=T]
# The same run as solver=file solver.path=... (conf/solver/file.yaml, whose time scales it takes):
# source.* is the schema of solver=file (dynobs/solver/file.py), and solver.* reads every key from it.
defaults:
  - /schema/solver@source: file
  - override /solver: file
  - _self_

solver:
  name: ${source.name}
  path: ${source.path}
  path_test: ${source.path_test}
  sensor: ${source.sensor}
  cp: ${source.cp}
  dt: ${source.dt}
  split: ${source.split}
  sensor_noise: ${source.sensor_noise}
  sensor_noise_seed: ${source.sensor_noise_seed}
