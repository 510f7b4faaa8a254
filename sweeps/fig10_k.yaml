# @package _global_
# Figure 10(b) of the paper: validation FIT of the energy versus the number of POD modes k
# at N_snap = 2000, 10 models per point from the learning sections
# t_init = t0 + i dt_section, i = 0..9, of one long learning run (data.learn_duration,
# simulated once, cached, and shared by both panels and the default run).
# Run (2 parallel jobs, local):
#   python -m dynobs.run -m +sweep=fig10_k
# It aggregates itself at the end (summary.csv, results.parquet/csv, fig10_k.png in the
# sweep directory); a failed or killed job does not stop the others, and a sweep cut short
# (a wall-time, a kill) runs its missing jobs into the same directory with
#   python -m dynobs.sweep outputs/multirun/<date>/<time>_fig10_k --resume
# On a SLURM cluster add hydra/launcher=slurm. With solver=ginzburg_landau it takes ~1 min.
experiment: fig10_k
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
      pod.k: 10,20,30,40,50,60,70,80,90,100
      ident.section: range(0,10)
