"""``report.md``: every number the paper states, ours beside it, from explicit inputs.

:func:`write_report` takes our numbers (each with the run or sweep it comes from) and
writes a table with the paper's value (:mod:`dynobs.paper`), ours, the relative
difference and the source, followed by the figures. Nothing is looked up on disk: a
number not given is shown as missing, with the command that computes it.

    python -m dynobs.tracking.report <run dir> [<stability run dir>] [<sweep dir> ...]

rebuilds a report from finished runs (each run's ``metrics.json`` and each sweep's
``summary.csv``).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import argparse
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from dynobs.data.cache import write_text_atomic
from dynobs.paper import PAPER, Published

#: the report's rows in order, and the command that computes each
ROWS: tuple[tuple[str, str], ...] = (
    ("re_crit", "python -m dynobs.run experiment=stability"),
    ("omega_lo_inlet", "python -m dynobs.run experiment=stability"),
    ("omega_hi_inlet", "python -m dynobs.run experiment=stability"),
    ("omega_lo_outlet", "python -m dynobs.run experiment=stability"),
    ("omega_hi_outlet", "python -m dynobs.run experiment=stability"),
    ("group_velocity", "python -m dynobs.run experiment=stability"),
    ("pod_energy_10_percent", "python -m dynobs.run"),
    ("fit_energy", "python -m dynobs.run"),
    ("fit_energy_oracle", "python -m dynobs.run"),
    ("t_trans", "python -m dynobs.run"),
    ("t_conv", "python -m dynobs.run (with the stability task's v_g)"),
    ("first_mode_at_sensor", "python -m dynobs.run"),
    ("nsnap_saturation", "python -m dynobs.run -m +sweep=fig10_nsnap"),
    ("k_plateau", "python -m dynobs.run -m +sweep=fig10_k"),
    ("energy_reduction", "python -m dynobs.run experiment=control"),
    ("cp_rms_reduction", "python -m dynobs.run experiment=control control=lqr_cp"),
)

Numbers = Mapping[str, tuple[Any, str]]

#: rows with no published value: the causal Wiener predictor (dynobs.oracle), beside the observer's FIT
OURS_ONLY = {"fit_energy_oracle": Published(None, "§3.2, Eqs. (3.3)-(3.4)",
                                             "FIT of the energy of the best causal estimator (Wiener oracle) (%)")}


def observer_numbers(metrics: Mapping[str, Any], source: str, group_velocity: float | None = None) -> dict:
    """The report's numbers from an observer run's metrics (and v_g for T_conv)."""
    out: dict[str, tuple[Any, str]] = {}
    if metrics.get("pod_energy_10") is not None:
        out["pod_energy_10_percent"] = (100 * metrics["pod_energy_10"], source)
    for key in ("fit_energy", "fit_energy_oracle", "t_trans", "first_mode_at_sensor"):
        if metrics.get(key) is not None:
            out[key] = (metrics[key], source)
    if group_velocity and metrics.get("t_conv_distance") is not None:
        out["t_conv"] = (metrics["t_conv_distance"] / group_velocity,
                         f"distance {metrics['t_conv_distance']:g} / v_g {group_velocity:.4g}")
    return out


def control_numbers(metrics: Mapping[str, Any], source: str) -> dict:
    """The report's §6 number from a control run: the reduction of the run's own objective."""
    key = {"energy": "energy_reduction", "cp": "cp_rms_reduction"}.get(metrics.get("objective"))
    if key is None or metrics.get(key) is None:
        return {}
    return {key: (metrics[key], source)}


def stability_numbers(metrics: Mapping[str, Any], source: str) -> dict:
    """The report's §2.2 numbers from a stability run's metrics."""
    keys = ("re_crit", "omega_lo_inlet", "omega_hi_inlet", "omega_lo_outlet", "omega_hi_outlet", "group_velocity")
    return {k: (metrics[k], source) for k in keys if metrics.get(k) is not None}


def sweep_numbers(summary: pd.DataFrame, key: str, source: str) -> dict:
    """Figure 10's saturation point (N_snap) or plateau (k) from a sweep summary."""
    from .tables import saturation

    name = {"ident.n_snap": "nsnap_saturation", "pod.k": "k_plateau"}.get(key)
    if name is None or key not in summary:
        return {}
    v = saturation(summary, key)
    return {} if v is None else {name: (v, source)}


def write_report(path: Path | str, numbers: Numbers, *, title: str, solver_name: str = "blasius",
                 figures: list[Path] | None = None, notes: list[str] | None = None) -> Path:
    """Write ``report.md`` at ``path`` (atomically) from ``numbers``: key -> (ours, source).

    Only the boundary layer (``solver_name="blasius"``) is compared with the paper; for
    another flow the paper column is left empty.
    """
    path = Path(path)
    paper_flow = solver_name == "blasius"
    lines = [
        f"# dynobs report: {title}",
        "",
        f"Solver: `{solver_name}`."
        + ("" if paper_flow else " The paper's numbers belong to the boundary layer (solver=blasius): "
           "they are not compared here.")
        + " Paper: Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014). "
        "Its values refer to its boundary layer (Nek5000, steady Navier–Stokes base flow; "
        "forcing amplitude and spread not given); ours use the Blasius similarity base flow and the "
        "forcing documented in the solver config.",
        "",
        "| quantity | where | paper | ours | difference | source |",
        "|---|---|---|---|---|---|",
    ]
    for key, how in ROWS:
        pub = PAPER.get(key) or OURS_ONLY[key]
        paper = pub.value if paper_flow else None
        if key not in numbers:
            if not paper_flow:
                continue
            lines.append(f"| {pub.what} | {pub.where} | {_fmt(paper)} | — | not computed | `{how}` |")
            continue
        v, src = numbers[key]
        diff = "" if paper is None or v is None else f"{100 * (float(v) - paper) / paper:+.1f}%"
        lines.append(f"| {pub.what} | {pub.where} | {_fmt(paper)} | {_fmt(v)} | {diff} | {src} |")
    if notes:
        lines += ["", *notes]
    if figures:
        lines += ["", "## Figures", ""]
        lines += [f"![{Path(f).name}]({os.path.relpath(f, path.parent)})" for f in figures]
    write_text_atomic(path, "\n".join(lines) + "\n")
    return path


def _fmt(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m dynobs.tracking.report", description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir", type=Path, help="an observer run directory (report.md is written there)")
    ap.add_argument("others", type=Path, nargs="*",
                    help="stability and control run directories and sweep directories")
    a = ap.parse_args(argv)
    metrics = json.loads((a.run_dir / "metrics.json").read_text(encoding="utf-8"))
    row = json.loads((a.run_dir / "row.json").read_text(encoding="utf-8")) if (a.run_dir / "row.json").exists() else {}
    numbers: dict = {}
    vg = None
    for d in a.others:
        if (d / "summary.csv").exists():
            s = pd.read_csv(d / "summary.csv")
            for key in ("ident.n_snap", "pod.k"):
                numbers.update(sweep_numbers(s, key, str(d)))
        elif (d / "metrics.json").exists():
            m = json.loads((d / "metrics.json").read_text(encoding="utf-8"))
            numbers.update(stability_numbers(m, str(d)))
            numbers.update(control_numbers(m, str(d)))
            vg = m.get("group_velocity", vg)
    numbers.update(observer_numbers(metrics, "this run", vg))
    figs = sorted(a.run_dir.glob("fig*.png")) + [p for d in a.others for p in sorted(d.glob("fig*.png"))]
    print(write_report(a.run_dir / "report.md", numbers, title=a.run_dir.name,
                       solver_name=row.get("solver", "blasius"), figures=figs))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
