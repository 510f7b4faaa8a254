"""Aggregate a multirun sweep from what its jobs wrote to disk (Figure 10 of [1]); resume it.

    python -m dynobs.sweep outputs/multirun/<date>/<time>_fig10_nsnap
    python -m dynobs.sweep outputs/multirun/<date>/<time>_fig10_nsnap --resume

writes, in the sweep directory, ``results.parquet``/``results.csv`` (one row per planned
job: config keys, metrics, status, error), ``summary.csv`` (mean and standard deviation of
the metrics over the learning sections, per point of the swept parameter, with the
counts of jobs ok, failed, killed, incomplete and never started) and
``fig10_<param>.png`` (mean ± std bars, as the paper). The swept keys are read from the
sweep's plan, ``sweep.json`` (:mod:`dynobs.sweep_jobs`, written before its first job).
Jobs without a result are listed with their error and the other points are still
drawn. ``--resume`` runs the planned jobs that have no result (never started, killed,
incomplete; ``--retry-failed`` adds the failed ones) into the same directory, each in
its own process, then aggregates again. Every multirun aggregates itself when it ends
(:class:`dynobs.callbacks.DynobsCallback`; :class:`AggregateOnMultirunEnd` for the sweep
files that name it).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pandas as pd
from hydra.experimental.callback import Callback

from .sweep_jobs import read_record, run_planned_job
from .tracking.tables import NOT_RUN, aggregate_sweep, job_row, refresh_table

log = logging.getLogger(__name__)

#: statuses that ``--resume`` runs again (and ``failed`` with ``--retry-failed``)
MISSING = ("never-started", "killed", "incomplete")


def aggregate(sweep_dir: Path | str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Results table, summary.csv, the Figure 10 PNG and sweep.rrd of one sweep directory."""
    from .tracking.artefacts import write_sweep_artefacts

    sweep_dir = Path(sweep_dir)
    record = read_record(sweep_dir)
    df, summary, keys = aggregate_sweep(sweep_dir, record)
    try:
        write_sweep_artefacts(sweep_dir, df, summary, keys)
    except Exception as exc:  # the figure and recording are views of the summary; never lose it for them
        log.warning("could not draw the sweep's figure or recording in %s: %s", sweep_dir, exc)
    for _, r in df[df["status"] != "ok"].iterrows():
        log.warning("%s job %s: %s", r["status"], r["run_dir"], r.get("error", ""))
    return df, summary


def describe(sweep_dir: Path, df: pd.DataFrame) -> str:
    """What a sweep left behind, for the console."""
    sweep_dir = Path(sweep_dir)
    counts = df["status"].value_counts()
    parts = [f"{int(counts.get(st, 0))} {st}" for st in ("ok", "diverged", *NOT_RUN) if counts.get(st, 0)
             or st in ("ok", "failed")]
    lines = [f"sweep: {len(df)} jobs, " + ", ".join(parts)]
    missing = int(df["status"].isin(MISSING).sum())
    if missing:
        lines.append(f"  {missing} jobs without a result: python -m dynobs.sweep {sweep_dir} --resume")
    for name in ("summary.csv", "results.parquet", "sweep.rrd"):
        if (sweep_dir / name).exists():
            lines.append(f"  {name:<16} {sweep_dir / name}")
    for png in sorted(sweep_dir.glob("fig*.png")):
        lines.append(f"  {'figure':<16} {png}")
    if (sweep_dir / "sweep.rrd").exists():
        lines.append(f"  open all jobs:   rerun {sweep_dir}/sweep.rrd {sweep_dir}/*/run.rrd")
    return "\n".join(lines)


def resume(sweep_dir: Path | str, *, n_jobs: int = 2, retry_failed: bool = False) -> list[int]:
    """Run the planned jobs of ``sweep_dir`` that have no result, into their own directories.

    The directory of an earlier attempt is kept as ``.attempts/<job>-<time>``. Returns the
    numbers of the jobs that were run.
    """
    sweep_dir = Path(sweep_dir).resolve()
    record = read_record(sweep_dir)
    if record is None:
        raise ValueError(f"{sweep_dir} has no sweep.json (a sweep from an older dynobs, or not a sweep): "
                         "it cannot be resumed; rerun the sweep")
    redo = set(MISSING) | ({"failed"} if retry_failed else set())
    todo = []
    for job in record["planned"]:
        run_dir = sweep_dir / str(job["subdir"])
        exists = (run_dir / "row.json").exists() or (run_dir / "metrics.json").exists()
        status = job_row(run_dir)["status"] if exists else "never-started"
        if status == "running":
            raise ValueError(f"job {job['num']} ({run_dir}) is still running (its process is alive); "
                             "resume when the sweep has ended")
        if status in redo:
            todo.append((job, run_dir))
    cwd = record.get("cwd") if record.get("cwd") and Path(record["cwd"]).is_dir() else None
    n_planned = len(record["planned"])
    print(f"sweep {sweep_dir}: {len(todo)} of {n_planned} planned jobs to run", flush=True)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    for job, run_dir in todo:
        if run_dir.exists():
            aside = sweep_dir / ".attempts" / f"{job['subdir']}-{stamp}"
            aside.parent.mkdir(exist_ok=True)
            os.replace(run_dir, aside)

    def one(item: tuple[dict, Path]) -> dict:
        job, run_dir = item
        return run_planned_job(list(job["overrides"]), list(record["hydra_overrides"]), run_dir,
                               num=int(job["num"]), n_planned=n_planned, swept=list(record["swept"]),
                               stem=Path(record["results_table"]) if record.get("results_table") else None,
                               cwd=cwd)

    with ThreadPoolExecutor(max_workers=max(1, n_jobs)) as pool:
        list(pool.map(one, todo))
    if record.get("results_table") and todo:
        refresh_table(record["results_table"])
    return [int(job["num"]) for job, _ in todo]


class AggregateOnMultirunEnd(Callback):
    """Hydra callback: aggregate the sweep directory when the multirun ends."""

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        sweep_dir = Path(str(config.hydra.sweep.dir))
        df, _ = aggregate(sweep_dir)
        print(describe(sweep_dir, df), flush=True)


class AggregateLSESweep(Callback):
    """Hydra callback of ``+sweep=compare_lse`` (LSE layouts x delays, Figure 15 of [1]): the
    aggregation above plus ``fig_lse_sweep.png`` (mean FIT_E against q, one line per layout)."""

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        from .tracking.artefacts import write_lse_sweep_artefacts

        sweep_dir = Path(config.hydra.sweep.dir)
        df, summary = aggregate(sweep_dir)
        write_lse_sweep_artefacts(sweep_dir, summary)
        print(describe(sweep_dir, df), flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m dynobs.sweep", description=__doc__.split("\n\n")[0])
    ap.add_argument("sweep_dir", type=Path, help="the directory of one multirun")
    ap.add_argument("--resume", action="store_true", help="run the planned jobs that have no result, then aggregate")
    ap.add_argument("--retry-failed", action="store_true", help="with --resume: run the failed jobs again too")
    ap.add_argument("--n-jobs", type=int, default=2, help="with --resume: jobs run at once (default 2)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        if args.resume:
            resume(args.sweep_dir, n_jobs=args.n_jobs, retry_failed=args.retry_failed)
        df, summary = aggregate(args.sweep_dir)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    with pd.option_context("display.width", 160, "display.max_columns", 20):
        cols = [c for c in summary.columns if not c.startswith(("rho", "fit_y", "n_killed", "n_incomplete",
                                                                   "n_never"))]
        print(summary[cols].to_string(index=False))
    print(describe(args.sweep_dir, df))
    return 0


if __name__ == "__main__":
    sys.exit(main())
