# @package compare.estimators.observer_three
# Past the paper: the identified observer with three inputs, wall sensors at x = 200, 550 and 950.
kind: observer
layout: three
