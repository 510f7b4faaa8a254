# @package _global_
# §6 trade-off (the curve a designer needs; the paper gives one point per objective): reduction of
# the objective against u_rms, l over two decades, both objectives (Q = I and Q = C~_p^T C~_p),
# 10 models per point from the learning sections t_init = t0 + i dt_section, i = 0..9, of one long
# learning run with excitation (simulated once, cached), mean ± std. experiment=control's set-up.
# Run (2 parallel jobs, local):
#   python -m dynobs.run -m +sweep=control_weight                          # paper grid
#   python -m dynobs.run -m +sweep=control_weight solver=ginzburg_landau   # GL, ~20 min
# It aggregates itself at the end: summary.csv, results.parquet/csv (dynobs.sweep) and
# control_summary.csv, fig_control_tradeoff.png (dynobs.tracking.control_sweep); by hand:
#   python -m dynobs.tracking.control_sweep outputs/multirun/<date>/<time>_control_weight
# Paper grid: 140 jobs of ~2 min after the data exist (~2.5 h on 2 cores).
defaults:
  - override /experiment: control
experiment: control_weight
tracking:
  fields: false            # each job writes a small signals-only run.rrd
  figures: false
  observer_modes: false    # observer.nc / controller.nc without the POD modes (tens of MB on the paper grid)
hydra:
  callbacks:
    aggregate:
      _target_: dynobs.sweep.AggregateOnMultirunEnd
    tradeoff:
      _target_: dynobs.tracking.control_sweep.AggregateControlSweep
  sweeper:
    params:
      control.objective: energy,cp
      control.weight: 1,2,5,10,20,50,100
      ident.section: range(0,10)
