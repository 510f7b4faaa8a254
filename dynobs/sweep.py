"""Aggregate a multirun sweep from what its jobs wrote to disk (Figure 10 of [1]).

    python -m dynobs.sweep outputs/multirun/<date>/<time>_fig10_nsnap

writes, in the sweep directory, ``results.parquet``/``results.csv`` (one row per job:
config keys, metrics, status, error), ``summary.csv`` (mean and standard deviation of
the metrics over the learning sections, per point of the swept parameter) and
``fig10_<param>.png`` (mean ± std bars, as the paper). Failed, killed and incomplete
jobs are listed with their error and the other points are still drawn. The sweep files
enable :class:`AggregateOnMultirunEnd`, a Hydra callback that runs the same
aggregation when the multirun ends.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import Any

import pandas as pd
from hydra.experimental.callback import Callback

log = logging.getLogger(__name__)


def aggregate(sweep_dir: Path | str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Results table, summary.csv and the Figure 10 PNG of one sweep directory."""
    from .tracking.artefacts import write_sweep_artefacts
    from .tracking.tables import aggregate_sweep

    sweep_dir = Path(sweep_dir)
    df, summary, keys = aggregate_sweep(sweep_dir)
    write_sweep_artefacts(sweep_dir, df, summary, keys)
    for _, r in df[df["status"] != "ok"].iterrows():
        log.warning("%s job %s: %s", r["status"], r["run_dir"], r.get("error", ""))
    return df, summary


def describe(sweep_dir: Path, df: pd.DataFrame) -> str:
    """What a sweep left behind, for the console."""
    sweep_dir = Path(sweep_dir)
    lines = [f"sweep: {len(df)} jobs, {int((df['status'] == 'ok').sum())} ok, "
             f"{int((df['status'] != 'ok').sum())} not ok"]
    for name in ("summary.csv", "results.parquet", "sweep.rrd"):
        if (sweep_dir / name).exists():
            lines.append(f"  {name:<16} {sweep_dir / name}")
    for png in sorted(sweep_dir.glob("fig*.png")):
        lines.append(f"  {'figure':<16} {png}")
    if (sweep_dir / "sweep.rrd").exists():
        lines.append(f"  open all jobs:   rerun {sweep_dir}/sweep.rrd {sweep_dir}/*/run.rrd")
    return "\n".join(lines)


class AggregateOnMultirunEnd(Callback):
    """Hydra callback: aggregate the sweep directory when the multirun ends."""

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        sweep_dir = Path(config.hydra.sweep.dir)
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
    ap.add_argument("sweep_dir", type=Path)
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        df, summary = aggregate(args.sweep_dir)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    with pd.option_context("display.width", 160, "display.max_columns", 20):
        cols = [c for c in summary.columns if not c.startswith(("rho", "fit_y"))]
        print(summary[cols].to_string(index=False))
    print(describe(args.sweep_dir, df))
    return 0


if __name__ == "__main__":
    sys.exit(main())
