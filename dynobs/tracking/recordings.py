"""The Rerun recording of each task, built from its result (:mod:`dynobs.tracking.rerun`)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .rerun import RunRecording, default_blueprint

if TYPE_CHECKING:
    import pandas as pd

    from dynobs.config import RunConfig
    from dynobs.pipeline import ObserverResult, StabilityResult, VerifyResult

TRUE_STYLE = ("simulation", (20, 20, 20))
EST_STYLE = ("observer", (220, 40, 40))


def _metrics_table(metrics: dict) -> str:
    rows = "\n".join(f"| {k} | {v:.6g} |" if isinstance(v, float) else f"| {k} | {v} |"
                     for k, v in sorted(metrics.items()))
    return "| metric | value |\n|---|---|\n" + rows


def _sub(cfg: RunConfig, grid, v: np.ndarray) -> np.ndarray:
    """First component of a snapshot vector as a field, subsampled by tracking.field_stride."""
    f = grid.to_fields(v)[0]
    stride = list(cfg.tracking.field_stride) + [1, 1]
    if f.ndim == 2:
        return f[:: max(1, stride[0]), :: max(1, stride[1])]
    return f[:: max(1, stride[1])]


def observer_recording(cfg: RunConfig, res: ObserverResult, path: Path, *, recording_id: str) -> Path:
    """Signals, energy, y_1, y_10, c_p (true and estimated), POD eigenvalues and modes, fields."""
    v = res.validation
    st = max(1, cfg.tracking.series_stride)
    n0 = v.n0
    t = v.t[n0::st]
    series = {
        "signals/s": (res.test.t[::st], res.test.s[::st]),
        "observer/energy/true": (t, v.E[n0::st]),
        "observer/energy/estimated": (t, v.E_est[n0::st]),
        "observer/y1/true": (t, v.Y_true[0, n0::st]),
        "observer/y1/estimated": (t, v.Y_est[0, n0::st]),
        "observer/cp/true": (t, v.cp_true[n0::st]),
        "observer/cp/estimated": (t, v.cp_est[n0::st]),
    }
    if v.Y_true.shape[0] >= 10:
        series["observer/y10/true"] = (t, v.Y_true[9, n0::st])
        series["observer/y10/estimated"] = (t, v.Y_est[9, n0::st])
    groups = {
        "input sensor s": ["signals/s"],
        "energy E, Ẽ": ["observer/energy/true", "observer/energy/estimated"],
        "y1": ["observer/y1/true", "observer/y1/estimated"],
        "y10": ["observer/y10/true", "observer/y10/estimated"] if "observer/y10/true" in series else [],
        "downstream sensor cp": ["observer/cp/true", "observer/cp/estimated"],
    }
    groups = {k: e for k, e in groups.items() if e}
    grid = res.learn.grid
    pod = res.pod.pod
    images = []
    with RunRecording(path, recording_id=recording_id) as rec:
        for name, (tt, vals) in series.items():
            rec.log_series(name, tt, vals)
            if name.endswith("/estimated"):
                rec.log_series_style(name, name=EST_STYLE[0], color=EST_STYLE[1])
            elif name.endswith("/true"):
                rec.log_series_style(name, name=TRUE_STYLE[0], color=TRUE_STYLE[1])
        rec.log_bar_chart("pod/eigenvalues", pod.eigenvalues[: max(100, pod.k)])
        if cfg.tracking.fields:
            for j in range(min(cfg.tracking.n_mode_images, pod.k)):
                name = f"pod/modes/{j + 1}"
                rec.log_image(name, _sub(cfg, grid, pod.modes[:, j]))
                images.append(name)
            for tt, true, est in res.fields:
                rec.log_image("fields/true", _sub(cfg, grid, true), t=tt)
                rec.log_image("fields/estimated", _sub(cfg, grid, est), t=tt)
            if res.fields:
                images += ["fields/true", "fields/estimated"]
        rec.log_text("metrics", _metrics_table(res.metrics))
        rec.send_blueprint(default_blueprint(groups, images, ["pod/eigenvalues"]))
    return path


def stability_recording(res: StabilityResult, path: Path, *, recording_id: str) -> Path:
    """The neutral curve and the metrics of the stability task."""
    a = res.analysis
    with RunRecording(path, recording_id=recording_id) as rec:
        rec.log_text("metrics", _metrics_table(res.metrics))
        rec.log_bar_chart("stability/omega_lo", np.asarray(a.omega_lo_curve))
        rec.log_bar_chart("stability/omega_hi", np.asarray(a.omega_hi_curve))
        rec.send_blueprint(default_blueprint({}, [], ["stability/omega_lo", "stability/omega_hi"]))
    return path


def verify_recording(res: VerifyResult, path: Path, *, recording_id: str) -> Path:
    """The verification metrics and the wave packet of the impulse response."""
    groups = {}
    with RunRecording(path, recording_id=recording_id) as rec:
        rec.log_text("metrics", _metrics_table(res.metrics))
        p = res.result.get("packet")
        if p is not None:
            rec.log_series("verify/packet/s", p["t"], p["s"])
            rec.log_series("verify/packet/far", p["t"], p["far"])
            groups["wave packet"] = ["verify/packet/s", "verify/packet/far"]
        rec.send_blueprint(default_blueprint(groups, [], [], text_entities=["metrics"]))
    return path


def sweep_recording(path: Path, summary: pd.DataFrame, keys: list[str], *, recording_id: str) -> Path:
    """The sweep's summary (mean FIT per point) as bar charts."""
    with RunRecording(path, recording_id=recording_id) as rec:
        bars = []
        if "fit_energy_mean" in summary:
            rec.log_bar_chart("sweep/fit_energy_mean", summary["fit_energy_mean"].fillna(0).to_numpy())
            bars.append("sweep/fit_energy_mean")
        rec.log_text("summary", "```\n" + summary.to_string(index=False) + "\n```")
        rec.send_blueprint(default_blueprint({}, [], bars, text_entities=["summary"]))
    return path


# ---- the comparison of §5 (Figures 13-15) -------------------------------------------------------------

_COMPARE_COLORS = ((220, 40, 40), (40, 90, 220), (30, 150, 60), (150, 60, 180), (230, 140, 20), (0, 160, 170),
                   (120, 120, 120), (180, 120, 60), (220, 80, 160), (90, 90, 20))


def records_markdown(rows: list, columns=None) -> str:
    """A list of dicts as a markdown table (floats with 4 significant digits), ``columns`` (those present) or all."""
    if not rows:
        return "(empty)"
    present = list(dict.fromkeys(k for r in rows for k in r))
    cols = present if columns is None else [c for c in columns if c in present]

    def cell(v) -> str:
        return f"{v:.4g}" if isinstance(v, float) else ("" if v is None else str(v))

    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(cell(r.get(c)) for c in cols) + " |" for r in rows]
    return "\n".join(lines)


def _stack_fields(fields: list[np.ndarray], gap: int = 2) -> np.ndarray:
    """Fields (2-D, or 1-D drawn as bands) stacked top to bottom with NaN rows between: one image, one colour scale."""
    bands = [f if f.ndim == 2 else np.broadcast_to(f, (max(1, f.size // 16), f.size)) for f in fields]
    sep = np.full((gap, bands[0].shape[1]), np.nan)
    out = []
    for b in bands[::-1]:  # log_image draws row 0 at the bottom: the first field ends on top
        out += [b, sep]
    return np.vstack(out[:-1])


def compare_recording(cfg: RunConfig, res, path: Path, *, recording_id: str) -> Path:
    """§5: E, y_1, y_10, y_20 of every estimator against the simulation; the fields of Figure 15 side by side
    with one colour scale (``compare/fields/figure15``, top to bottom in the order of the figure) and each
    field alone; FIT_E per estimator and the studies as bar charts; the comparison table and the claims as text."""
    from dynobs.validation import energy

    st = max(1, cfg.tracking.series_stride)
    n0 = res.plan.val_i0
    t = res.test.t[n0::st]
    Y = res.pod.Y_test
    k = Y.shape[0]
    rows_of = {"y1": 0, "y10": 9, "y20": 19}
    quantities = ["energy"] + [q for q, i in rows_of.items() if i < k]
    groups: dict[str, list[str]] = {}
    bars, images = [], []
    with RunRecording(path, recording_id=recording_id) as rec:
        rec.log_series("signals/s", res.test.t[::st], res.test.s[::st])
        for q in quantities:
            truth = energy(Y) if q == "energy" else Y[rows_of[q]]
            ent = f"compare/{q}/simulation"
            rec.log_series(ent, t, truth[n0::st])
            rec.log_series_style(ent, name=TRUE_STYLE[0], color=TRUE_STYLE[1])
            groups[f"{q}"] = [ent]
            for j, (name, v) in enumerate(res.validations.items()):
                est = v.E_est if q == "energy" else v.Y_est[rows_of[q]]
                ent = f"compare/{q}/{name}"
                rec.log_series(ent, t, est[n0::st])
                rec.log_series_style(ent, name=name, color=_COMPARE_COLORS[j % len(_COMPARE_COLORS)])
                groups[q].append(ent)
        fit = np.array([r["fit_energy"] for r in res.table], float)
        rec.log_bar_chart("compare/fit_energy", np.nan_to_num(np.clip(fit, -100.0, 100.0), nan=-100.0))
        bars.append("compare/fit_energy")
        for layout in dict.fromkeys(r["layout"] for r in res.q_study):
            pts = [r for r in res.q_study if r["layout"] == layout and "fit_energy" in r]
            if pts:
                rec.log_bar_chart(f"compare/q_study/{layout}", np.clip([r["fit_energy"] for r in pts], -100.0, 100.0))
                bars.append(f"compare/q_study/{layout}")
        kpts = [r for r in res.galerkin_study if r["study"] == "k" and "rho_A_w" in r]  # the model, filter or not
        if kpts:
            rec.log_bar_chart("compare/galerkin/rho_A_w", np.array([r["rho_A_w"] for r in kpts]))
            bars.append("compare/galerkin/rho_A_w")
        if cfg.tracking.fields and res.fields:
            grid = res.learn.grid
            fig15 = ["simulation"] + res.figure_estimators(15)
            for tt, fields in res.fields:
                rec.log_image("compare/fields/figure15", _stack_fields([_sub(cfg, grid, fields[n]) for n in fig15]),
                              t=tt)
                for name, f in fields.items():
                    rec.log_image(f"compare/fields/{name}", _sub(cfg, grid, f), t=tt)
            images = ["compare/fields/figure15"] + [f"compare/fields/{n}" for n in res.fields[0][1]]
        text = {"compare/table": records_markdown(res.table), "compare/claims": records_markdown(res.claims),
                "compare/galerkin_study": records_markdown(res.galerkin_study),
                "compare/q_study": records_markdown(res.q_study), "metrics": _metrics_table(res.metrics)}
        for ent, md in text.items():
            rec.log_text(ent, md)
        rec.send_blueprint(default_blueprint(groups, images, bars, text_entities=list(text), image_columns=1))
    return path
