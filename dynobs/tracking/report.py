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
from dynobs.sources import REGISTRY, get_source

from .describe import flow_words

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
                                             "FIT of the energy of the least-mean-square causal estimator (Wiener predictor): "
                                             "a reference, not a bound on FIT_E (%)")}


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


#: published ranges (the paper gives a value inside a range): a number inside is scored "within range"
PAPER_RANGES: dict[str, tuple[float, float]] = {"k_plateau": (40.0, 50.0)}  # §4.6, Fig. 10(b): "k = 40-50"

#: counts, whose difference is told as a count (a mode index: "-1", not "-4.5%")
COUNTS = frozenset({"first_mode_at_sensor"})

#: captions of the figures, by the start of their file name, in the paper's order
CAPTIONS: tuple[tuple[str, str], ...] = (
    ("fig02", "Fig. 2: neutral curve of the local stability analysis, ω against x (§2.2)."),
    ("fig03", "Fig. 3: dispersion relation and group velocity at the stations (§2.2)."),
    ("fig05", "Fig. 5(a): POD eigenvalues λᵢ/λ₁ of the learning snapshots (§4.2)."),
    ("fig06", "Fig. 6: power spectrum of the input sensor s and the Nyquist frequency of Δt (§4.3)."),
    ("fig07", "Fig. 7: the learning data, s and the POD coefficients y₁, y₁₀ (§4.3)."),
    ("fig08", "Fig. 8: validation on the testing run: s, E against Ẽ, y₁, y₁₀, c_p, simulation (black) and "
              "observer (red); the FIT window shaded (§4.5)."),
    ("fig09", "Fig. 9: the field at a few instants, simulated and recovered from s by the observer (4.2b), "
              "one colour scale (§4.5)."),
    ("fig10_n_snap", "Fig. 10(a): validation FIT of E against N_snap, mean ± std over the learning sections (§4.6)."),
    ("fig10_k", "Fig. 10(b): validation FIT of E against k, mean ± std over the learning sections (§4.6)."),
    ("fig10", "Fig. 10: validation FIT of E against the swept parameter (§4.6)."),
    ("fig11", "Fig. 11: relative error of s against C̃Y with the number of POD modes (§4.6)."),
    ("fig12", "Fig. 12: local energy of selected POD modes along x, the sensor s marked (§4.6)."),
    ("fig13_galerkin", "Fig. 13: y₁, y₁₀ and E from s: identified and Galerkin–Kalman observers (§5.1)."),
    ("fig13_impulse", "Fig. 13 (as in its caption): responses to a unit pulse of s (§5.1)."),
    ("fig14", "Fig. 14: E, y₁, y₁₀, y₂₀: simulation, observer and LSE (§5.2)."),
    ("fig15_fields_other", "Beside Fig. 15: the same instant from the other estimators (§5)."),
    ("fig15", "Fig. 15: the field at one instant from the simulation and each estimator, one colour scale (§5.2)."),
    ("fig_galerkin", "§3.3: the Galerkin–Kalman observer's FIT of E and the stability of its model."),
    ("fig_q_study", "Past the paper: FIT of E of the time-delay LSE against q."),
    ("fig_lse_sweep", "Past the paper: the LSE sweep, FIT of E against q."),
    ("fig16_control", "Fig. 16: E(t) uncontrolled and controlled, u(t), s(t), c_p(t) (§6)."),
    ("fig16_fields", "Beside Fig. 16: the field uncontrolled and controlled at a few instants (§6)."),
    ("verify", "Solver verification."),
)


def _caption(path: Path) -> tuple[int, str]:
    """(position in the paper's order, caption) of a figure file; unknown files last, captioned by name."""
    stem = Path(path).stem
    for i, (start, caption) in enumerate(CAPTIONS):
        if stem.startswith(start):
            return i, caption
    return len(CAPTIONS), stem


def figure_lines(figures: list[Path], report_dir: Path) -> list[str]:
    """Markdown of the figures in the paper's order, each with its caption and the file it is (path
    relative to the report, so two runs' ``fig16_control.png`` stay apart)."""
    order = sorted(range(len(figures)), key=lambda i: (_caption(figures[i])[0], i))
    lines: list[str] = []
    for i in order:
        rel = os.path.relpath(figures[i], report_dir)
        caption = _caption(figures[i])[1]
        lines += [f"![{rel}]({rel})", "", f"*{caption}* (`{rel}`)", ""]
    return lines


def _percent(pub: Published) -> bool:
    return pub.what.rstrip().endswith("(%)")


def difference(key: str, pub: Published, ours: float) -> str:
    """Ours against the paper's value: points for percentages, relative % otherwise, "within range" inside
    a published range (:data:`PAPER_RANGES`)."""
    paper = float(pub.value)
    if key in PAPER_RANGES:
        lo, hi = PAPER_RANGES[key]
        if lo <= ours <= hi:
            return f"within the paper's range {lo:g}–{hi:g}"
        edge = lo if ours < lo else hi
        return f"{ours - edge:+.3g} outside the paper's range {lo:g}–{hi:g}"
    if _percent(pub):
        return f"{ours - paper:+.2f} points"
    if key in COUNTS:
        return f"{ours - paper:+g}"
    return f"{100 * (ours - paper) / paper:+.1f}%"


def _flow_sentence(solver_name: str, flow: str | None) -> str:
    """What our flow is. The boundary layer's numbers are compared with the paper's, so its caveat is said
    (our base flow is the Blasius similarity solution, :mod:`dynobs.solver.baseflow`); for another
    flow, ``flow`` or the first line of its solver's docstring (:func:`~.describe.flow_words`)."""
    if solver_name in REGISTRY and get_source(solver_name).paper_flow:
        return "Ours use the Blasius similarity base flow"
    text = flow if flow is not None else flow_words(None, solver_name).flow
    return "Ours: " + text[:1].lower() + text[1:]


def write_report(path: Path | str, numbers: Numbers, *, title: str, solver_name: str = "blasius",
                 figures: list[Path] | None = None, notes: list[str] | None = None, flow: str | None = None) -> Path:
    """Write ``report.md`` at ``path`` (atomically) from ``numbers``: key -> (ours, source).

    Only the flow of the paper (a source whose ``paper_flow`` is true: the boundary layer) is
    compared with the paper; for another flow the paper column is left empty. Differences of percentages are in
    points; a number inside a range the paper gives is "within range". Figures follow
    in the paper's order, each with a caption. ``flow`` says what our flow is (default:
    the first line of the solver's docstring).
    """
    path = Path(path)
    paper_flow = solver_name in REGISTRY and get_source(solver_name).paper_flow
    lines = [
        f"# dynobs report: {title}",
        "",
        f"Solver: `{solver_name}`."
        + ("" if paper_flow else " The paper's numbers belong to the boundary layer (solver=blasius): "
           "they are not compared here.")
        + " Paper: Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014). "
        "Its values refer to its boundary layer (Nek5000, steady Navier–Stokes base flow; "
        "forcing amplitude and spread not given). " + _flow_sentence(solver_name, flow)
        + "; the forcing as documented in the solver config.",
        "",
        "Difference: ours minus the paper's, in points for percentages, relative otherwise.",
        "",
        "| quantity | where | paper | ours | difference | source |",
        "|---|---|---|---|---|---|",
    ]
    for key, how in ROWS:
        pub = PAPER.get(key) or OURS_ONLY[key]
        paper = pub.value if paper_flow else None
        shown = _fmt(paper) if key not in PAPER_RANGES or not paper_flow else "{:g}–{:g}".format(*PAPER_RANGES[key])
        if key not in numbers:
            if not paper_flow:
                continue
            lines.append(f"| {pub.what} | {pub.where} | {shown} | — | not computed | `{how}` |")
            continue
        v, src = numbers[key]
        diff = "" if paper is None or v is None else difference(key, pub, float(v))
        lines.append(f"| {pub.what} | {pub.where} | {shown} | {_fmt(v)} | {diff} | {src} |")
    if notes:
        lines += ["", *notes]
    if figures:
        lines += ["", "## Figures", ""] + figure_lines(list(figures), path.parent)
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
