"""The recording of a control run (§6 of [1], Figure 16).

Layout, three columns:

- **time series of the testing run**, all on the whole record: log₁₀ of the energy E(t)
  in the control window (uncontrolled red, controlled black, the LQG of the true
  system blue where it is known), the actuator u(t), the input sensor s(t) of the
  controlled flow, the downstream sensor c_p(t) open and closed loop;
- **fields**: one view per instant of ``control.fields_at``, the uncontrolled field
  above the controlled one, on one colour scale (2-D fields: y stretched, y <= 10);
- **numbers**: the reductions, u_rms, the closed-loop spectral radius, all metrics.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import rerun.blueprint as rrb

from ..describe import flow_words
from ..rerun import RunRecording, time_quantum
from .common import Identity, all_metrics_table, metrics_table, panels, playback_fps, series_view
from .observer import paired_fields

if TYPE_CHECKING:
    from dynobs.config import RunConfig
    from dynobs.tasks.control import ControlResult

OPEN_STYLE = ("uncontrolled", (215, 40, 40))
CLOSED_STYLE = ("controlled", (25, 25, 25))
REFERENCE_STYLE = ("LQG of the true system", (40, 90, 220))


def _log10(e: np.ndarray, floor: float) -> np.ndarray:
    """log10 E, with E floored at ``floor`` (the flow starts from rest: E = 0 at t = 0)."""
    return np.log10(np.maximum(np.asarray(e, dtype=float), floor))


def numbers_rows(res: ControlResult) -> list[tuple[str, object]]:
    """The closed-loop table's rows (label, value), read from the metrics the control task writes;
    the true-system rows only where the reference LQG was computed."""
    m = res.metrics
    rows = [("E reduction, %", m.get("energy_reduction")), ("c_p r.m.s. reduction, %", m.get("cp_rms_reduction")),
            ("u r.m.s.", m.get("u_rms")), ("ρ closed loop", m.get("rho_closed_loop")),
            ("FIT E of the model (s and u), %", m.get("fit_energy_both"))]
    if res.reference is not None:  # the LQG of the true system
        rows += [("true LQG: E reduction, %", m.get("ref_energy_reduction")),
                 ("true LQG: c_p reduction, %", m.get("ref_cp_rms_reduction")),
                 ("true LQG: u r.m.s.", m.get("ref_u_rms"))]
    return rows


def _numbers(res: ControlResult) -> str:
    """The closed-loop table; a row whose metric is missing shows "—" (a test reads that none does)."""
    table = metrics_table([(label, "—" if v is None else v) for label, v in numbers_rows(res)],
                          header=("closed loop", ""))
    return table + ("\n\ntrue LQG: the LQG controller designed on the true system (the reference)."
                    if res.reference is not None else "")


def control_recording(cfg: RunConfig, res: ControlResult, path: Path, ident: Identity) -> Path:
    """Write ``path``: see the module docstring for what it holds and how it is laid out."""
    st = max(1, cfg.tracking.series_stride)
    t = np.asarray(res.t)[::st]
    cl, ref = res.closed, res.reference
    floor = 1e-6 * float(np.max(res.E_open)) or 1e-300  # six decades below the uncontrolled peak
    series = {"control/energy/open": (_log10(res.E_open, floor), OPEN_STYLE),
              "control/energy/closed": (_log10(cl.E, floor), CLOSED_STYLE),
              "control/u/closed": (cl.u, CLOSED_STYLE), "control/s/closed": (cl.s, CLOSED_STYLE),
              "control/cp/open": (res.cp_open, OPEN_STYLE), "control/cp/closed": (cl.cp, CLOSED_STYLE)}
    if ref is not None:
        series["control/energy/reference"] = (_log10(ref.E, floor), REFERENCE_STYLE)
        series["control/u/reference"] = (ref.u, REFERENCE_STYLE)
        series["control/cp/reference"] = (ref.cp, REFERENCE_STYLE)
    words = flow_words(cfg.solver, cfg.solver.name)
    groups = {"log₁₀ E(t) (Fig. 16; floor 10⁻⁶ of the uncontrolled peak)": "control/energy/",
              "actuator u(t)": "control/u/", f"input sensor s(t) ({words.sensor_s}), controlled": "control/s/",
              f"c_p(t) ({words.sensor_cp})": "control/cp/"}
    fields = res.fields if cfg.tracking.fields else []
    q = time_quantum(t, np.array([f[0] for f in fields]))
    with RunRecording(path, application_id=ident.application_id, recording_id=ident.recording_id,
                      name=ident.name, time_quantum=q, properties=ident.properties) as rec:
        for name, (values, style) in series.items():
            rec.log_series(name, t, np.asarray(values)[::st])
            rec.log_series_style(name, name=style[0], color=style[1], width=1.5 if style is CLOSED_STYLE else 1.0)
        n_range = (int(rec.index(t[0])[0]), int(rec.index(t[-1])[0]))
        ts_views = [series_view(name, [k for k in series if k.startswith(prefix)], n_range, timeline=rec.timeline,
                                legend=prefix != "control/s/") for name, prefix in groups.items()]
        time_col = rrb.Vertical(*ts_views, name=f"testing run, open and closed loop, against {rec.timeline}")
        rec.log_text("metrics/control", _numbers(res))
        rec.log_text("metrics/all", all_metrics_table(res.metrics))
        numbers = rrb.Tabs(rrb.TextDocumentView(origin="/metrics/control", name="closed loop"),
                           rrb.TextDocumentView(origin="/metrics/all", name="all metrics"), name="numbers")
        if fields:
            comp = res.window.grid.components[0]
            views = paired_fields(rec, cfg, res.window.grid, fields, "Re q" if comp == "re" else comp,
                                  titles=("uncontrolled", "controlled, LQR on the observer"),
                                  root="control/fields", names=("open", "closed"),
                                  colours=(OPEN_STYLE[1], CLOSED_STYLE[1]))
            root = rrb.Horizontal(time_col, rrb.Vertical(*views, name="fields, open vs closed loop"), numbers,
                                  column_shares=[0.48, 0.28, 0.24], name=f"control run {ident.name}")
        else:
            root = rrb.Horizontal(time_col, numbers, column_shares=[0.75, 0.25], name=f"control run {ident.name}")
        rec.send_blueprint(rrb.Blueprint(root, *panels(timeline=rec.timeline, fps=playback_fps(*n_range))))
    return path
