# @package compare.estimators.lse_three
# The static LSE (5.1) from the three sensors of observer_three (x = 200, 550, 950), for comparison.
kind: lse
layout: three
n_modes: 20
