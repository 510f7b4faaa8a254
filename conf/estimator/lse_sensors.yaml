# @package compare.estimators.lse_sensors
# The static LSE (5.1) from sensors of one's choice, any signals of the data (a file's sensors by their names;
# its input sensor is s, its downstream sensor cp): compare.estimators.lse_sensors.sensors=[s,NAME,...].
kind: lse
layout: custom
sensors: [s]
n_modes: null
