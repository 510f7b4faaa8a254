# @package _global_
# experiment=control on the Ginzburg–Landau flow: the whole snapshot window, the flow's own k
# (conf/solver/ginzburg_landau.yaml) and time scales.
pod:
  k: 12
control:
  window: null
  fields_at: [300.0, 800.0]
