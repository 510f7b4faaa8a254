# @package compare.estimators.observer_two_near
# Past the paper: the identified observer with two inputs, wall sensors at x = 200 and 250 (both upstream).
kind: observer
layout: custom
sensors: [s, lse10_150_600_02]
