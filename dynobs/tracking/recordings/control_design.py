"""The recording of a control run on a recorded flow: the design only (§6 of [1], no closed loop).

Layout, two columns:

- **the testing record**: log₁₀ of the energy E(t) of its POD coefficients on the control
  window beside that of the observer (6.1) driven by its s and u, the input sensor s(t)
  and the actuator signal u(t) (zero on an unforced record);
- **numbers**: the design (FIT of (6.1), spectral radii, the Riccati residual), what was
  not evaluated and why, and all metrics.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import rerun.blueprint as rrb

from ..rerun import RunRecording, time_quantum
from .common import Identity, all_metrics_table, metrics_table, panels, playback_fps, series_view

if TYPE_CHECKING:
    from dynobs.config import RunConfig
    from dynobs.tasks.control_record import ControlDesignResult

RECORD_STYLE = ("testing record", (25, 25, 25))
MODEL_STYLE = ("observer (6.1)", (215, 40, 40))


def design_rows(res: ControlDesignResult) -> list[tuple[str, object]]:
    """The design table's rows (label, value), read from the metrics the design-only mode writes."""
    m = res.metrics
    fit = ("FIT E of (6.1) on the forced testing record (s and u), %", m.get("fit_energy_both")) if res.forced else \
        ("FIT E of (6.1) on the unforced testing record (u = 0), %", m.get("fit_energy"))
    return [fit, ("ρ(A~_s)", m.get("rho_A_s")), ("ρ(A~_w)", m.get("rho_A_w")),
            ("ρ of the design model's loop (control.design)", m.get("rho_design")),
            ("ρ(A~_s + B~_u K)", m.get("rho_feedforward")), ("DARE residual", m.get("dare_residual")),
            ("closed loop", "not evaluated")]


def control_design_recording(cfg: RunConfig, res: ControlDesignResult, path: Path, ident: Identity) -> Path:
    """Write ``path``: see the module docstring for what it holds and how it is laid out."""
    st = max(1, cfg.tracking.series_stride)
    t = np.asarray(res.t)[::st]
    floor = 1e-6 * float(np.max(res.E)) or 1e-300  # six decades below the record's peak
    E_est = np.where(np.isfinite(res.E_est), res.E_est, 0.0)  # before the observer starts: E = 0, at the floor
    series = {"control/energy/record": (np.log10(np.maximum(res.E, floor)), RECORD_STYLE),
              "control/energy/model": (np.log10(np.maximum(E_est, floor)), MODEL_STYLE),
              "control/s/record": (np.asarray(res.test.s, dtype=float), RECORD_STYLE),
              "control/u/record": (res.u, RECORD_STYLE)}
    groups = {"log₁₀ E(t) on the control window (floor 10⁻⁶ of the peak)": "control/energy/",
              "input sensor s(t)": "control/s/", "actuator u(t) of the testing record": "control/u/"}
    with RunRecording(path, application_id=ident.application_id, recording_id=ident.recording_id,
                      name=ident.name, time_quantum=time_quantum(t),
                      properties=ident.properties) as rec:
        for name, (values, style) in series.items():
            rec.log_series(name, t, np.asarray(values)[::st])
            rec.log_series_style(name, name=style[0], color=style[1], width=1.0)
        n_range = (int(rec.index(t[0])[0]), int(rec.index(t[-1])[0]))
        views = [series_view(name, [k for k in series if k.startswith(prefix)], n_range, timeline=rec.timeline,
                             legend=prefix == "control/energy/") for name, prefix in groups.items()]
        why = res.metrics.get("not_evaluated_why", "")
        rec.log_text("metrics/design", metrics_table(design_rows(res), header=("design only", "")) + f"\n\n{why}.")
        rec.log_text("metrics/all", all_metrics_table(res.metrics))
        numbers = rrb.Tabs(rrb.TextDocumentView(origin="/metrics/design", name="design only"),
                           rrb.TextDocumentView(origin="/metrics/all", name="all metrics"), name="numbers")
        root = rrb.Horizontal(rrb.Vertical(*views, name=f"testing record against {rec.timeline}"), numbers,
                              column_shares=[0.7, 0.3], name=f"control design {ident.name}")
        rec.send_blueprint(rrb.Blueprint(root, *panels(timeline=rec.timeline, fps=playback_fps(*n_range))))
    return path
