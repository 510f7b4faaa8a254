# dynobs: the dynamic observer of Guzmán Iñigo, Sipp & Schmid (JFM 2014), §4.
#   dynobs                          # the paper's flow (solver=blasius); dynobs is python -m dynobs.run
#   dynobs solver=ginzburg_landau   # the built-in Ginzburg–Landau amplifier (< 1 min)
# Installed with the package as dynobs.conf (Hydra's pkg://dynobs.conf); a user's own config
# directory joins it with --config-dir <dir> or hydra.searchpath=[file://<dir>].
# Every key is typed by a schema in dynobs/config.py (and the solvers' Config):
# an unknown key or a wrong type fails at composition, naming the key.
defaults:
  - run_schema
  - pod: default
  - ident: markov
  - control: none
  - solver: blasius
  # source=file: the file source with its keys under source.* (conf/source/file.yaml); none by default
  - source: null
  - experiment: null
  # per-flow settings of an experiment (conf/solver_experiment/<solver>_<experiment>.yaml), if any
  - optional solver_experiment: ${solver}_${experiment}
  - override hydra/launcher: local
  - override hydra/sweeper: dynobs
  - _self_

hydra:
  callbacks:
    # refuses a reused run directory; plans every multirun (sweep.json) and aggregates it at its end
    dynobs:
      _target_: dynobs.callbacks.DynobsCallback
  run:
    dir: outputs/runs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${experiment}_${solver.name}_${run_uid:}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}_${experiment}_${run_uid:}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  help:
    app_name: dynobs
    header: |
      dynobs: dynamic observers of noise amplifiers (Guzmán Iñigo, Sipp & Schmid, JFM 2014).
      Runs one task of the paper per call and leaves metrics.json, run.rrd, figures and a
      row of the results table in its run directory.
    footer: |
      Commands (dynobs is python -m dynobs.run):
        dynobs                                                §4 on the boundary layer (paper grid)
        dynobs solver=ginzburg_landau                         the built-in amplifier, ~10 s
        dynobs experiment=stability                           §2.2, Figures 2-3
        dynobs experiment=verify_solver                       the solver against stability theory
        dynobs -m +sweep=fig10_nsnap                          Figure 10(a) (also +sweep=fig10_k)
        dynobs experiment=control                             §6, Figure 16 (control=lqr_energy | lqr_cp)
        dynobs -m +sweep=control_weight                       §6 trade-off: reduction against u_rms over l
        dynobs --cfg job                                      print the composed config
        dynobs --config-dir <dir> solver=<yours>              your own configs beside these (same groups)
        dynobs 'hydra.searchpath=[file://<dir>]' ...          the same, as a search-path entry
        python -m dynobs.sweep <sweep dir>                    aggregate a sweep by hand
        rerun <run dir>/run.rrd                               open a recording
      Every key is typed: an unknown key or a bad value fails before any work, naming the key.
    template: |
      ${hydra.help.header}
      == Config groups (choose one of each, e.g. solver=ginzburg_landau) ==
      $APP_CONFIG_GROUPS
      == Keys (override any, e.g. pod.k=50 ident.n_snap=1500) ==
      $CONFIG

      ${hydra.help.footer}
