# @package compare.estimators.lse
# One LSE whose layout and delays a sweep varies (sweeps/compare_lse.yaml): Eq. (5.1), 20 POD modes.
kind: lse
layout: d
n_modes: 20
