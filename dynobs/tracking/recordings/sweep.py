"""``sweep.rrd``: Figure 10 of [1] (validation FIT of the energy against the swept parameter).

Mean (black) ± standard deviation (blue bars) over the learning sections, every job's
FIT as a grey dot, points below the axis as arrows at its bottom edge with their value,
and the summary and job tables. Its application id is the sweep's with " summary"
(:func:`~.common.sweep_application_id`), so its layout is its own: opened with the
jobs, ``rerun <sweep>/sweep.rrd <sweep>/*/run.rrd`` lists it beside them and every
view of whichever is selected is filled.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import rerun.blueprint as rrb

from .. import plot2d as P
from ..describe import fixed_parameters
from ..rerun import RunRecording
from .common import Identity, sweep_overrides, job_name, panels
from .observer import SWEEP_ENTITY

LABELS = {"ident.n_snap": "N_snap", "pod.k": "k (POD modes)"}


def _fig10(rec: RunRecording, df: pd.DataFrame, summary: pd.DataFrame, key: str) -> P.Frame | None:
    s = summary.sort_values(key)
    x = pd.to_numeric(s[key], errors="coerce").to_numpy(float)
    mean = pd.to_numeric(s.get("fit_energy_mean"), errors="coerce").to_numpy(float)
    if not np.isfinite(mean).any() or not np.isfinite(x).all():
        return None
    std = np.nan_to_num(pd.to_numeric(s.get("fit_energy_std"), errors="coerce").to_numpy(float))
    ok = df[df["status"] == "ok"]
    jx = pd.to_numeric(ok[key], errors="coerce").to_numpy(float)
    jy = pd.to_numeric(ok["fit_energy"], errors="coerce").to_numpy(float)
    lo = np.nanmin(np.r_[mean - std, jy[np.isfinite(jy)]]) if jy.size else np.nanmin(mean - std)
    span = max(1.0, float(x.max() - x.min()))
    frame = P.Frame((float(x.min()) - 0.05 * span, float(x.max()) + 0.05 * span), (max(lo - 5.0, -50.0), 101.0),
                    width=100, height=60)
    base = f"{SWEEP_ENTITY}/fig10"
    P.draw_axes(rec, f"{base}/axes", frame, x_label=LABELS.get(key, key), y_label="FIT of E (%)",
                x_ticks=x if x.size <= 10 else None)
    y_bottom = frame.y_range[0]
    if jx.size:
        keep = np.isfinite(jx) & np.isfinite(jy)
        # a job below the axis sits on its bottom edge (its value is in the jobs table)
        rec.log_at(f"{base}/jobs", None, *P.points(frame, jx[keep], np.maximum(jy[keep], y_bottom), colour=P.GREY,
                                                  size=1.5))
    P.draw_errorbars(rec, f"{base}/std", frame, x, mean - std, mean + std)
    P.draw_curve(rec, f"{base}/mean", frame, x, mean, markers=True, width=1.5)
    for xv, m in zip(x, mean):  # a mean below the axis: an arrow at the bottom edge with its value
        if np.isfinite(m) and m < y_bottom:
            P.draw_text(rec, f"{base}/below/{xv:g}", frame, float(xv), y_bottom + 0.06 * (101.0 - y_bottom),
                        f"↓ {m:.3g}", colour=P.RED)
    n = int(s["n_jobs"].max())
    items = [(f"mean over {n} sections", P.BLACK), ("± standard deviation", P.BLUE), ("each job", P.GREY)]
    (x0, x1), (y0, y1) = frame.x_range, frame.y_range
    for i, (text, colour) in enumerate(items):
        P.draw_text(rec, f"{base}/legend/{i}", frame, x0 + 0.55 * (x1 - x0), y0 + (0.25 - 0.09 * i) * (y1 - y0),
                    f"— {text}", colour=colour)
    for _, r in s[(s["n_failed"] > 0) | (s["n_diverged"] > 0)].iterrows():
        note = ", ".join(f"{int(r[c])} {c[2:]}" for c in ("n_failed", "n_diverged") if r[c] > 0)
        P.draw_text(rec, f"{base}/notes/{r[key]}", frame, float(r[key]), y0 + 0.05 * (y1 - y0), note, colour=P.RED)
    return frame


def _tables(df: pd.DataFrame, summary: pd.DataFrame, keys: list[str], common: list[str] = ()) -> str:
    """The per-point and per-job tables; jobs in the order of the swept keys (and section), named by the
    overrides that tell them apart (``common``: the sweep's own, left out)."""
    cols = [c for c in (*keys, "n_jobs", "n_ok", "n_failed", "n_diverged", "fit_energy_mean", "fit_energy_std",
                        "fit_cp_mean") if c in summary]
    short = {"n_jobs": "jobs", "n_ok": "ok", "n_failed": "failed", "n_diverged": "diverged",
             "fit_energy_mean": "FIT E", "fit_energy_std": "± std", "fit_cp_mean": "FIT c_p", **LABELS}
    heads = [short.get(c, c).split(" ")[0] if c in LABELS else short.get(c, c) for c in cols]
    lines = ["### per point (FIT in %: mean and std over the jobs)", "| " + " | ".join(heads) + " |",
             "|" + "--:|" * len(cols)]
    for _, r in summary.sort_values(keys).iterrows():
        lines.append("| " + " | ".join(f"{r[c]:.4g}" if isinstance(r[c], float) else str(r[c]) for c in cols) + " |")
    lines += ["", "### jobs", "| job | status | FIT E |", "|:--|:--|--:|"]
    order = [k for k in (*keys, "ident.section") if k in df]
    for _, r in (df.sort_values(order, kind="stable") if order else df).iterrows():
        fit = pd.to_numeric(pd.Series([r.get("fit_energy")]), errors="coerce").iloc[0]
        name = job_name(str(r.get("overrides") or ""), common) or Path(str(r.get("run_dir", ""))).name
        lines.append(f"| {name} | {r.get('status')} | {fit:.4g} |")
    return "\n".join(lines)


def sweep_recording(path: Path, df: pd.DataFrame, summary: pd.DataFrame, keys: list[str], ident: Identity) -> Path:
    """Write ``sweep.rrd`` (see the module docstring).

    Parameters
    ----------
    path : Path
    df : DataFrame
        One row per job (:func:`dynobs.tracking.tables.aggregate_sweep`).
    summary : DataFrame
        Mean and std per point of the swept parameter.
    keys : list of str
        The swept config keys; Figure 10 is drawn when there is one.
    ident : Identity
    """
    with RunRecording(path, application_id=ident.application_id, recording_id=ident.recording_id,
                      name=ident.name, properties=ident.properties) as rec:
        frame = _fig10(rec, df, summary, keys[0]) if len(keys) == 1 and keys[0] in summary else None
        rec.log_text(f"{SWEEP_ENTITY}/summary", _tables(df, summary, keys, sweep_overrides(Path(path).parent)))
        what = LABELS.get(keys[0], keys[0]) if len(keys) == 1 else ", ".join(keys)
        fixed = fixed_parameters(df, keys)
        at = "".join(f"; {LABELS.get(k, k).split(' ')[0]} = {v:g}" for k, v in fixed.items())
        views: list = []
        if frame is not None:
            views.append(rrb.Spatial2DView(origin=f"/{SWEEP_ENTITY}/fig10", visual_bounds=frame.bounds(),
                                           name=f"Fig. 10: FIT of E against {what}, mean ± std{at}"))
        views.append(rrb.TextDocumentView(origin=f"/{SWEEP_ENTITY}/summary", name="summary and jobs"))
        root = rrb.Horizontal(*views, column_shares=[0.6, 0.4] if len(views) == 2 else None,
                              name=f"sweep {ident.name}")
        rec.send_blueprint(rrb.Blueprint(root, *panels(timeline=None, sources=True)))
    return path
