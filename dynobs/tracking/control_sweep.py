"""The trade-off sweep of §6 (``+sweep=control_weight``): reduction against u_rms over l.

    python -m dynobs.tracking.control_sweep outputs/multirun/<date>/<time>_control_weight

reads the sweep's job directories (``row.json`` + ``metrics.json``), writes
``control_summary.csv`` (per objective and l: mean and standard deviation over the
learning sections of the reduction of the objective, both reductions, u_rms, the
closed-loop spectral radius and, where known, the same for the true-system LQG) and
``fig_control_tradeoff.png``. :class:`AggregateControlSweep` does it when the multirun ends.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import Any

import pandas as pd
from hydra.experimental.callback import Callback

from dynobs.data.cache import write_text_atomic

from .tables import collect_runs

log = logging.getLogger(__name__)

#: metrics summarised per point (those absent from every job are skipped)
CONTROL_METRICS = ("reduction", "energy_reduction", "cp_rms_reduction", "u_rms", "rho_closed_loop", "fit_energy",
                   "fit_energy_both", "ref_reduction", "ref_energy_reduction", "ref_cp_rms_reduction", "ref_u_rms",
                   "gap_energy_reduction", "gap_cp_rms_reduction")


def summarize_control(df: pd.DataFrame) -> pd.DataFrame:
    """Mean, std (over learning sections) and counts per (objective, l) of the finished jobs."""
    ok = df[df["status"] == "ok"].copy()
    if ok.empty:
        raise ValueError("no finished control job in the sweep")
    ok["control.objective"] = ok["objective"]
    ok["control.weight"] = pd.to_numeric(ok["weight"])
    keys = ["control.objective", "control.weight"]
    metrics = [m for m in CONTROL_METRICS if m in ok and pd.to_numeric(ok[m], errors="coerce").notna().any()]
    g = ok.groupby(keys)
    out = g[metrics].agg(["mean", "std"])
    out.columns = [f"{m}_{stat}" for m, stat in out.columns]
    out["n_ok"] = g.size()
    counts = df.assign(**{"control.objective": df.get("objective"), "control.weight": pd.to_numeric(df.get("weight"))})
    out["n_jobs"] = counts.groupby(keys).size().reindex(out.index).fillna(0).astype(int)
    return out.reset_index()


def aggregate_control_sweep(sweep_dir: Path | str) -> pd.DataFrame:
    """``control_summary.csv`` and ``fig_control_tradeoff.png`` of a sweep directory; returns the summary."""
    from .figures import save
    from .figures.control import tradeoff

    sweep_dir = Path(sweep_dir)
    df = collect_runs(sweep_dir)
    if df.empty:
        raise ValueError(f"{sweep_dir} holds no job directory with a row.json; is it a sweep directory?")
    for _, r in df[df["status"] != "ok"].iterrows():
        log.warning("%s job %s: %s", r["status"], r["run_dir"], r.get("error", ""))
    summary = summarize_control(df)
    write_text_atomic(sweep_dir / "control_summary.csv", summary.to_csv(index=False))
    save(tradeoff(summary), sweep_dir / "fig_control_tradeoff.png")
    return summary


class AggregateControlSweep(Callback):
    """Hydra callback: the trade-off summary and figure when the multirun ends."""

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        sweep_dir = Path(config.hydra.sweep.dir)
        aggregate_control_sweep(sweep_dir)
        print(f"  control summary  {sweep_dir / 'control_summary.csv'}\n"
              f"  figure           {sweep_dir / 'fig_control_tradeoff.png'}", flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m dynobs.tracking.control_sweep", description=__doc__.split("\n\n")[0])
    ap.add_argument("sweep_dir", type=Path, help="the multirun directory of +sweep=control_weight")
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        summary = aggregate_control_sweep(ap.parse_args(argv).sweep_dir)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    cols = ["control.objective", "control.weight", "reduction_mean", "reduction_std", "u_rms_mean", "n_ok"]
    cols += [c for c in ("ref_reduction_mean",) if c in summary]
    with pd.option_context("display.width", 160):
        print(summary[cols].to_string(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
