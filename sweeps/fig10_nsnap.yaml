# @package _global_
# Figure 10(a) of the paper: validation FIT of the energy versus the length of the learning
# section N_snap, at k = 90 POD modes, 10 models per point from the learning sections
# t_init = t0 + i dt_section, i = 0..9, of one long learning run (data.learn_duration,
# simulated once, cached, and shared by both panels and the default run).
# Run (2 parallel jobs, local):
#   python -m dynobs.run -m +sweep=fig10_nsnap
# It aggregates itself at the end (summary.csv, results.parquet/csv, fig10_n_snap.png in the
# sweep directory); a failed or killed job does not stop the others, and a sweep cut short
# (a wall-time, a kill) runs its missing jobs into the same directory with
#   python -m dynobs.sweep outputs/multirun/<date>/<time>_fig10_nsnap --resume
# On a SLURM cluster add hydra/launcher=slurm. With solver=ginzburg_landau it takes ~1 min.
# N_snap starts at 750: with k = 90 the past-input instruments need p >= 90 block rows and more
# Hankel columns than rows, N_snap - p - f + 1 >= 1.1 (p + f (1 + k)), impossible below ~720 at f = 5.
experiment: fig10_nsnap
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
      ident.n_snap: 750,1000,1250,1500,1750,2000,3000,4000,6000
      ident.section: range(0,10)
