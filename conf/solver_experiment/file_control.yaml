# @package _global_
# experiment=control on a recorded flow (solver=file / source=file): the design only, since a record
# holds the actuator signal but not the flow's response to it (dynobs/tasks/control_record.py). The
# whole snapshot window of the record is the control window (set control.window=[x_min, x_max] for a
# part); no fields open vs closed loop. Time scales: conf/solver/file.yaml's, set them to your record's.
#   python -m dynobs.run source=file source.path=LEARN_U.zarr source.path_test=TEST.zarr experiment=control
pod:
  k: 12                    # the example dataset's (conf/solver/file.yaml); set pod.k for your record
control:
  window: null
  fields_at: []
