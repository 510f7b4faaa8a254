# @package _global_
# §5.2 and past the paper: LSE of 20 POD modes from each sensor layout of Figure 15 (and from s), with
# q = 1 (Eq. 5.1) up to 100 samples per sensor, fitted on the learning run from ident.t0 (so that q * sensors
# regressors stay well below the samples). One LSE per job; data and POD from the shared cache.
# Run (2 parallel jobs, local; paper grid ~20 s per job after the cache, 30 jobs):
#   nice -n 10 python -m dynobs.run -m +sweep=compare_lse
# It aggregates itself at the end (summary.csv, results.parquet/csv, fig_lse_sweep.png in the sweep
# directory); by hand: python -m dynobs.sweep <sweep dir>.
defaults:
  - /estimator: [lse]
  - _self_

experiment: compare_lse
task: compare
compare:
  estimators:
    lse:
      learn: run
tracking:
  fields: false            # each job writes a small signals-only run.rrd
  figures: false
hydra:
  callbacks:
    aggregate:
      _target_: dynobs.sweep.AggregateLSESweep
  sweeper:
    params:
      compare.estimators.lse.layout: s,c,d,e,f_caption,f_text
      compare.estimators.lse.q: 1,5,20,50,100
