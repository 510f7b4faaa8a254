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


# ---- §6: the control task ------------------------------------------------------------------------------

OPEN_STYLE = ("uncontrolled", (220, 40, 40))
CLOSED_STYLE = ("controlled", (20, 20, 20))
REFERENCE_STYLE = ("LQG of the true system", (40, 90, 220))


def control_recording(cfg: RunConfig, res, path: Path, *, recording_id: str) -> Path:
    """§6: E(t), c_p(t) open and closed loop (and the true-system LQG), u(t), s(t), fields, metrics."""
    st = max(1, cfg.tracking.series_stride)
    t = res.t[::st]
    cl, ref = res.closed, res.reference
    series = {
        "control/energy/open": (res.E_open, OPEN_STYLE),
        "control/energy/closed": (cl.E, CLOSED_STYLE),
        "control/cp/open": (res.cp_open, OPEN_STYLE),
        "control/cp/closed": (cl.cp, CLOSED_STYLE),
        "control/u": (cl.u, None),
        "control/s": (cl.s, None),
    }
    if ref is not None:
        series["control/energy/reference"] = (ref.E, REFERENCE_STYLE)
        series["control/cp/reference"] = (ref.cp, REFERENCE_STYLE)
        series["control/u_reference"] = (ref.u, REFERENCE_STYLE)
    groups = {
        "energy E(t) in the control window": [k for k in series if k.startswith("control/energy/")],
        "actuator u(t)": ["control/u"] + (["control/u_reference"] if ref is not None else []),
        "input sensor s(t)": ["control/s"],
        "downstream sensor c_p(t)": [k for k in series if k.startswith("control/cp/")],
    }
    images = []
    with RunRecording(path, recording_id=recording_id) as rec:
        for name, (values, style) in series.items():
            rec.log_series(name, t, np.asarray(values)[::st])
            if style is not None:
                rec.log_series_style(name, name=style[0], color=style[1])
        if cfg.tracking.fields and res.fields:
            for tt, V_open, V_closed in res.fields:
                rec.log_image("control/fields/open", _sub(cfg, res.window.grid, V_open), t=tt)
                rec.log_image("control/fields/closed", _sub(cfg, res.window.grid, V_closed), t=tt)
            images = ["control/fields/open", "control/fields/closed"]
        rec.log_bar_chart("control/pod_eigenvalues", res.pod.pod.eigenvalues[: max(100, res.pod.pod.k)])
        rec.log_text("metrics", _metrics_table(res.metrics))
        rec.send_blueprint(default_blueprint(groups, images, ["control/pod_eigenvalues"]))
    return path
