"""The Hydra callback of every dynobs command (``hydra.callbacks.dynobs`` in ``conf/config.yaml``).

* a single run: a ``hydra.run.dir`` that already holds a run (its ``metrics.json``) is
  refused before Hydra writes anything into it, so an earlier run is never overwritten;
* a multirun: its plan, ``sweep.json`` (:mod:`dynobs.sweep_jobs`), is written before the
  first job starts, and the sweep is aggregated when it ends (``summary.csv``, the figure,
  ``sweep.rrd``: :func:`dynobs.sweep.aggregate`) unless the sweep's own config names an
  ``aggregate`` callback that does it.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import OmegaConf

from .sweep_jobs import child_job, plan_jobs, write_record


#: the sweep directory of a multirun that started and has not ended (this process's)
_RUNNING: list[Path] = []


def aggregate_unfinished() -> str | None:
    """After a multirun ended by an error (a launcher's worker killed, a lost cluster job): aggregate
    the jobs that ended and return what to tell the user, or None if no multirun was running."""
    if not _RUNNING:
        return None
    from .sweep import aggregate, describe

    sweep_dir = _RUNNING.pop()
    try:
        df, _ = aggregate(sweep_dir)
        print(describe(sweep_dir, df), flush=True)
    except Exception as exc:  # the jobs' own directories still hold everything
        print(f"could not aggregate {sweep_dir}: {exc}", file=sys.stderr)
    return f"the sweep stopped early; run its missing jobs into it with: python -m dynobs.sweep {sweep_dir} --resume"


class DynobsCallback(Callback):
    """Refuse a reused run directory; plan a sweep before it starts and aggregate it at its end."""

    def on_run_start(self, config: Any, **kwargs: Any) -> None:
        run_dir = Path(str(config.hydra.run.dir))
        if (run_dir / "metrics.json").exists() and child_job() is None:
            print(f"config error: hydra.run.dir={run_dir} already holds a run (its metrics.json); choose a new "
                  "directory (or leave hydra.run.dir to its default, which is new for every run)",
                  file=sys.stderr)
            raise SystemExit(2)

    def on_multirun_start(self, config: Any, **kwargs: Any) -> None:
        hc = config.hydra
        params = OmegaConf.to_container(hc.sweeper.params, resolve=False) if hc.sweeper.get("params") else {}
        task = list(OmegaConf.to_container(hc.overrides.task, resolve=False))
        jobs, swept = plan_jobs(task, params)
        sweep_dir = Path(str(hc.sweep.dir))
        table = str(Path(str(config.tracking.results_table)).resolve()) if "tracking" in config else None
        write_record(sweep_dir, jobs, swept, list(OmegaConf.to_container(hc.overrides.hydra, resolve=False)), table)
        print(f"sweep: {len(jobs)} jobs planned over {' '.join(swept) or '(no swept key)'} in {sweep_dir}",
              flush=True)
        _RUNNING.append(sweep_dir)

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        from .sweep import aggregate, describe
        from .tracking.tables import refresh_table

        _RUNNING.clear()

        if "tracking" in config:  # the jobs appended their rows without refreshing the views
            try:
                refresh_table(str(config.tracking.results_table))
            except Exception as exc:  # the table is a convenience
                print(f"could not refresh the results table: {exc}", file=sys.stderr)
        if "aggregate" in (config.hydra.get("callbacks") or {}):
            return  # the sweep's own callback aggregates

        sweep_dir = Path(str(config.hydra.sweep.dir))
        df, _ = aggregate(sweep_dir)
        print(describe(sweep_dir, df), flush=True)
