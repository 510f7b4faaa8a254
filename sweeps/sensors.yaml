# @package _global_
# Past the paper: the identified observer (ident.method=markov) from one, two and three wall sensors, on the
# same testing run and POD basis: s alone (x = 200), s and x = 950 (layout f_text), s and x = 250 (two close
# sensors), s, x = 550 and 950 (layout three); 10 learning sections t_init = t0 + i dt_section per point,
# noise-free and with G / var(s) = 0.05 on s (solver.sensor_noise; data.sensor_noise_on=all: on every
# sensor). One comparison table per job (comparison.csv: fit_energy and fit_mse per estimator, and each
# observer's Wiener oracle from its own sensors, fit_energy_oracle and fit_mse_oracle, computed once per
# sensor set and noise level); data and POD from the shared cache.
# Run (paper grid ~3 s per job after the cache, 20 jobs; solver=ginzburg_landau is not meant: it has
# no wall-sensor arrays):
#   nice -n 10 python -m dynobs.run -m +sweep=sensors hydra.launcher.n_jobs=1
# By hand: python -m dynobs.sweep <sweep dir>.
defaults:
  - /estimator: [observer, observer_two, observer_two_near, observer_three]
  - _self_

experiment: compare_sensors
task: compare
tracking:
  fields: false            # each job writes a small signals-only run.rrd
  figures: false
hydra:
  sweeper:
    params:
      solver.sensor_noise: 0.0,0.05
      ident.section: range(0,10)
