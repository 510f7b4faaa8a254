# @package _global_
# Robustness to sensor noise, the question §7 of the paper leaves open: validation FIT of the
# energy against G / var(s) (solver.sensor_noise; G of Eq. 3.4a relative to the variance of the
# noise-free sensor), 10 models per point from the learning sections t_init = t0 + i dt_section,
# observer and the causal Wiener predictor (dynobs.oracle) side by side, mean ± std: fit_mse against
# fit_mse_oracle (the mean-square FIT of Y, which the oracle bounds) and fit_energy against
# fit_energy_oracle (FIT_E, Eq. 4.9, where the oracle is a reference). The noise is added to s after simulation, so every point shares the cached
# datasets of the default run.
# Run (~1 min with solver=ginzburg_landau; ~35 min on the paper grid with hydra.launcher.n_jobs=1):
#   python -m dynobs.run -m +sweep=noise solver=ginzburg_landau
#   python -m dynobs.run -m +sweep=noise
# It aggregates itself at the end (summary.csv, results.parquet/csv, fig10_sensor_noise.png).
experiment: noise
tracking:
  fields: false            # each job writes a small signals-only run.rrd
  figures: false
  observer_modes: false    # observer.nc / controller.nc without the POD modes (tens of MB on the paper grid)
hydra:
  callbacks:
    aggregate:
      _target_: dynobs.sweep.AggregateOnMultirunEnd
  sweeper:
    params:
      solver.sensor_noise: 0.0,0.001,0.01,0.05,0.1
      ident.section: range(0,10)
