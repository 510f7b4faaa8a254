# dynobs: the dynamic observer of Guzmán Iñigo, Sipp & Schmid (JFM 2014), §4.
#   python -m dynobs.run                          # the paper's flow (solver=blasius)
#   python -m dynobs.run solver=ginzburg_landau   # the built-in Ginzburg–Landau amplifier (< 1 min)
# Every key is typed by a schema in dynobs/config.py (and the solvers' Config):
# an unknown key or a wrong type fails at composition, naming the key.
defaults:
  - run_schema
  - pod: default
  - ident: markov
  - control: none
  - solver: blasius
  - experiment: null
  # per-flow settings of an experiment (conf/solver_experiment/<solver>_<experiment>.yaml), if any
  - optional solver_experiment: ${solver}_${experiment}
  - override hydra/launcher: local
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
      Commands:
        python -m dynobs.run                                  §4 on the boundary layer (paper grid)
        python -m dynobs.run solver=ginzburg_landau           the built-in amplifier, ~10 s
        python -m dynobs.run experiment=stability             §2.2, Figures 2-3
        python -m dynobs.run experiment=verify_solver         the solver against stability theory
        python -m dynobs.run -m +sweep=fig10_nsnap            Figure 10(a) (also +sweep=fig10_k)
        python -m dynobs.run experiment=control               §6, Figure 16 (control=lqr_energy | lqr_cp)
        python -m dynobs.run -m +sweep=control_weight         §6 trade-off: reduction against u_rms over l
        python -m dynobs.run --cfg job                        print the composed config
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
