"""The recording of a comparison run (§5 of [1], Figures 13-15).

Layout, three columns:

- **time series of the testing run** on the whole record: s, then E, y₁, y₁₀ and y₂₀ of
  the simulation (black) and of every estimator (one colour each);
- **fields** (Figure 15): per instant of ``validation.fields_at``, the simulation and
  every estimator's reconstruction (4.2b) stacked top to bottom on one colour scale,
  shown by one colour bar (2-D fields: y stretched, y <= 10; 1-D fields: curves on
  one axis); the time-delay LSE study as FIT_E against q with the observer's FIT_E;
- **numbers**: the comparison table, the claims of §5 with their verdicts, the studies.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import rerun.blueprint as rrb

from .. import plot2d as P
from ..rerun import RunRecording, time_quantum
from .common import TRUE_STYLE, Identity, all_metrics_table, panels, pinned, playback_fps, series_view
from .observer import stack_fields

if TYPE_CHECKING:
    from dynobs.tasks.compare import CompareResult
    from dynobs.config import RunConfig

COLOURS = ((215, 40, 40), (40, 90, 220), (30, 150, 60), (150, 60, 180), (230, 140, 20), (0, 160, 170),
           (120, 120, 120), (180, 120, 60), (220, 80, 160), (90, 90, 20))
ROWS = {"y1": 0, "y10": 9, "y20": 19}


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


def _fields(rec: RunRecording, cfg: RunConfig, res: CompareResult) -> list[rrb.View]:
    """Figure 15 (simulation, observer, LSE c-f'), then the other estimators: per instant, stacked
    on one colour scale (that of the simulation), one view per group and instant."""
    grid = res.learn.grid
    present = res.fields[0][1]
    first = ["simulation"] + [n for n in res.figure_estimators(15) if n in present]
    others = [n for n in present if n not in first]
    label = "Re q" if grid.components[0] == "re" else grid.components[0]
    vmax = max(float(np.nanmax(np.abs(grid.to_fields(f["simulation"])[0]))) for _, f in res.fields) or 1.0
    views = []
    for root, names, what in (("compare/fields", first, "Fig. 15: simulation, observer, LSE layouts"),
                              ("compare/fields_other", ["simulation"] + others, "the other estimators")):
        if len(names) < 2:
            continue
        rows = [(n, n, TRUE_STYLE[1] if j == 0 else COLOURS[(j - 1) % len(COLOURS)]) for j, n in enumerate(names)]
        bounds = stack_fields(rec, cfg, grid, root, rows, res.fields, vmax, label, height=14.0)
        for tt, _ in res.fields:
            views.append(rrb.Spatial2DView(origin=f"/{root}", name=f"{label} at t = {tt:g} ({what}), one colour "
                                           f"scale ±{vmax:.3g}", visual_bounds=bounds,
                                           time_ranges=pinned(rec.timeline, int(rec.index(tt)[0]))))
    return views


def _q_study(rec: RunRecording, res: CompareResult) -> rrb.View | None:
    """FIT_E of the time-delay LSE against q, per layout, with the observer's FIT_E as a line."""
    pts = [r for r in res.q_study if np.isfinite(r.get("fit_energy", np.nan))]
    if not pts:
        return None
    q = np.array([r["q"] for r in pts], float)
    fit = np.clip(np.array([r["fit_energy"] for r in pts], float), -100.0, 100.0)
    obs = [r["fit_energy"] for r in res.table if r.get("kind") == "observer"]
    lo = min(float(fit.min()), *(obs or [100.0]))
    frame = P.Frame((0.0, float(q.max()) * 1.05 + 1.0), (min(0.0, lo - 5.0), 105.0), width=100, height=50)
    P.draw_axes(rec, "compare/q_study/axes", frame, x_label="q (delays per sensor)", y_label="FIT E, %")
    for j, layout in enumerate(dict.fromkeys(r["layout"] for r in pts)):
        sel = [i for i, r in enumerate(pts) if r["layout"] == layout]
        P.draw_curve(rec, f"compare/q_study/{layout}", frame, q[sel], fit[sel], colour=COLOURS[j % len(COLOURS)],
                     markers=True, label=f"LSE {layout}")
    if obs:
        P.draw_curve(rec, "compare/q_study/observer", frame, np.array(frame.x_range), np.array([obs[0]] * 2),
                     colour=TRUE_STYLE[1], width=1.0, label=f"observer {obs[0]:.1f}")
    return rrb.Spatial2DView(origin="/compare/q_study", name="time-delay LSE: FIT E against q",
                             visual_bounds=frame.bounds())


def compare_recording(cfg: RunConfig, res: CompareResult, path: Path, ident: Identity) -> Path:
    """Write ``path``: see the module docstring for what it holds and how it is laid out."""
    from dynobs.validation import energy

    st = max(1, cfg.tracking.series_stride)
    n0 = res.plan.val_i0
    t = res.test.t[n0::st]
    Y = res.pod.Y_test
    quantities = ["energy"] + [q for q, i in ROWS.items() if i < Y.shape[0]]
    fields = res.fields if cfg.tracking.fields else []
    q_t = time_quantum(res.test.t[::st], np.array([f[0] for f in fields]))
    with RunRecording(path, application_id=ident.application_id, recording_id=ident.recording_id,
                      name=ident.name, time_quantum=q_t, properties=ident.properties) as rec:
        rec.log_series("signals/s", res.test.t[::st], res.test.s[::st])
        groups = {"input sensor s": ["signals/s"]}
        for q in quantities:
            truth = energy(Y) if q == "energy" else Y[ROWS[q]]
            ents = [f"compare/{q}/simulation"]
            rec.log_series(ents[0], t, truth[n0::st])
            rec.log_series_style(ents[0], name=TRUE_STYLE[0], color=TRUE_STYLE[1], width=1.5)
            for j, (name, v) in enumerate(res.validations.items()):
                est = v.E_est if q == "energy" else v.Y_est[ROWS[q]]
                ents.append(f"compare/{q}/{name}")
                rec.log_series(ents[-1], t, est[n0::st])
                rec.log_series_style(ents[-1], name=name, color=COLOURS[j % len(COLOURS)], width=1.0)
            groups[{"energy": "energy E"}.get(q, q) + ": simulation and estimators"] = ents
        n_range = (int(rec.index(res.test.t[0])[0]), int(rec.index(res.test.t[-1])[0]))
        ts = [series_view(name, ents, n_range, timeline=rec.timeline, legend=name.startswith("energy"))
              for name, ents in groups.items()]
        time_col = rrb.Vertical(*ts, name=f"testing run against {rec.timeline}")
        short = ("estimator", "fit_energy", "fit_y1", "fit_y10", "fit_cp", "t_trans", "n_parameters")
        text = {"compare/summary": ("FITs", records_markdown(res.table, short)),
                "compare/table": ("comparison table", records_markdown(res.table)),
                "compare/claims": ("claims of §5", records_markdown(res.claims)),
                "compare/galerkin_study": ("Galerkin study", records_markdown(res.galerkin_study)),
                "compare/q_study_table": ("time-delay LSE study", records_markdown(res.q_study)),
                "metrics": ("all metrics", all_metrics_table(res.metrics))}
        for ent, (_, md) in text.items():
            rec.log_text(ent, md)
        numbers = rrb.Tabs(*[rrb.TextDocumentView(origin=f"/{e}", name=n) for e, (n, _) in text.items()],
                           name="numbers")
        middle = list(_fields(rec, cfg, res)) if fields else []
        qv = _q_study(rec, res)
        if qv is not None:
            middle.append(qv)
        cols = [time_col] + ([rrb.Tabs(*middle, name="fields and studies")] if middle else []) + [numbers]
        shares = [0.4, 0.35, 0.25] if middle else [0.6, 0.4]
        root = rrb.Horizontal(*cols, column_shares=shares, name=f"estimators compared, {ident.name}")
        rec.send_blueprint(rrb.Blueprint(root, *panels(timeline=rec.timeline, fps=playback_fps(*n_range))))
    return path
