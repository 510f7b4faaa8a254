# @package compare.estimators.observer_two
# Past the paper: the identified observer with two inputs, wall sensors at x = 200 and 950 (layout f_text).
kind: observer
layout: f_text
