"""The recording of a comparison run (§5 of [1], Figures 13-15).

Layout, three columns:

- **time series of the testing run** on the whole record, one tab per group of
  estimators (those of Figures 13, 14 and 15, then the others in one tab, or one per
  kind when they are more than :data:`TAB_ESTIMATORS`; each with the observer, a tab
  only where it has some): s, then E (taller, with the legend), y₁, y₁₀ and y₂₀ of the simulation (black)
  and of the tab's estimators (one colour each, the same everywhere; the observer
  wider, so that an estimator on top of it does not hide it). A view whose estimator
  goes beyond ``CLIP_FACTOR`` times the simulation's largest value (the Galerkin
  observer's start-up) has its y axis fixed to the simulation's range, and says so;
- **fields** (Figure 15): per instant of ``validation.fields_at``, the simulation and
  every estimator's reconstruction (4.2b) stacked top to bottom on one colour scale,
  shown by one colour bar (2-D fields: y stretched, y <= 10; 1-D fields: curves on
  one axis); the time-delay LSE study as FIT_E against q with the observer's FIT_E
  (failed points marked at the bottom edge);
- **numbers**, in short tabs: the FITs, the claims of §5 (a list, which wraps), the
  comparison table in a few narrow tables, the studies, all metrics.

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
from .common import TRUE_STYLE, Identity, all_metrics_table, escape_cell, panels, pinned, playback_fps, series_view
from .observer import stack_fields

if TYPE_CHECKING:
    from dynobs.tasks.compare import CompareResult
    from dynobs.config import RunConfig

COLOURS = ((215, 40, 40), (40, 90, 220), (30, 150, 60), (150, 60, 180), (230, 140, 20), (0, 160, 170),
           (120, 120, 120), (180, 120, 60), (220, 80, 160), (90, 90, 20))
ROWS = {"y1": 0, "y10": 9, "y20": 19}


def records_markdown(rows: list, columns=None) -> str:
    """A list of dicts as a markdown table (floats with 4 significant digits), ``columns`` (those present) or all.

    A ``|`` inside a cell (``|FIT_E difference| <= 1``) is escaped, so the row keeps its columns.
    """
    if not rows:
        return "(empty)"
    present = list(dict.fromkeys(k for r in rows for k in r))
    cols = present if columns is None else [c for c in columns if c in present]

    def cell(v) -> str:
        return f"{v:.4g}" if isinstance(v, float) else ("" if v is None else escape_cell(str(v)))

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
    for root, names, what in (("compare/fields", first, "Fig. 15"),
                              ("compare/fields_other", ["simulation"] + others, "others")):
        if len(names) < 2:
            continue
        colour = {n: COLOURS[j % len(COLOURS)] for j, n in enumerate(res.validations)}  # as in the time series
        rows = [(n, n, TRUE_STYLE[1] if n == "simulation" else colour.get(n, COLOURS[-1])) for n in names]
        bounds = stack_fields(rec, cfg, grid, root, rows, res.fields, vmax, label, height=14.0)
        for tt, _ in res.fields:
            views.append(rrb.Spatial2DView(origin=f"/{root}", name=f"{what}, {label} at t = {tt:g}", visual_bounds=bounds,
                                           time_ranges=pinned(rec.timeline, int(rec.index(tt)[0]))))
    return views


def _q_study(rec: RunRecording, res: CompareResult) -> rrb.View | None:
    """FIT_E of the time-delay LSE against q, per layout, with the observer's FIT_E as a line; points that
    failed (no FIT) are marked by a cross at the bottom edge, points below it by their value there."""
    pts = [r for r in res.q_study if np.isfinite(r.get("fit_energy", np.nan))]
    failed = [r for r in res.q_study if not np.isfinite(r.get("fit_energy", np.nan))]
    if not pts:
        return None
    q = np.array([r["q"] for r in pts], float)
    y_min = -50.0
    fit = np.array([r["fit_energy"] for r in pts], float)
    obs = [r["fit_energy"] for r in res.table if r.get("kind") == "observer"]
    lo = max(y_min, min(float(fit.min()), *(obs or [100.0])))
    q_max = max([float(q.max())] + [float(r["q"]) for r in failed])
    frame = P.Frame((0.0, q_max * 1.05 + 1.0), (min(0.0, lo - 5.0), 105.0), width=100, height=50)
    bottom = frame.y_range[0]
    P.draw_axes(rec, "compare/q_study/axes", frame, x_label="q (delays per sensor)", y_label="FIT E, %")
    if obs:  # first, so that the LSE curves that reach it are drawn over it, and wide
        P.draw_curve(rec, "compare/q_study/observer", frame, np.array(frame.x_range), np.array([obs[0]] * 2),
                     colour=COLOURS[0], width=2.5, label=f"observer {obs[0]:.1f}")
    for j, layout in enumerate(dict.fromkeys(r["layout"] for r in pts)):
        sel = [i for i, r in enumerate(pts) if r["layout"] == layout]
        P.draw_curve(rec, f"compare/q_study/{layout}", frame, q[sel], np.clip(fit[sel], bottom, None),
                     colour=COLOURS[(j + 1) % len(COLOURS)], markers=True, label=f"LSE {layout}")
        for i in sel:
            if fit[i] < bottom:
                P.draw_text(rec, f"compare/q_study/below/{layout}_{int(q[i])}", frame, float(q[i]), bottom,
                            f"↓ {fit[i]:.0f}", colour=COLOURS[(j + 1) % len(COLOURS)])
    for r in failed:
        P.draw_text(rec, f"compare/q_study/failed/{r['layout']}_{r['q']}", frame, float(r["q"]), bottom,
                    "✘ failed", colour=P.RED)
    return rrb.Spatial2DView(origin="/compare/q_study", name="q study",
                             visual_bounds=frame.bounds())


#: columns of the comparison table, a few per table so that a narrow column shows them all
TABLE_GROUPS = (("FITs (%)", ("estimator", "fit_energy", "fit_y1", "fit_y10", "fit_y20", "fit_cp")),
                ("mean-square FIT and each observer's oracle (%)",
                 ("estimator", "fit_mse", "fit_mse_oracle", "fit_energy_oracle")),
                ("what each uses", ("estimator", "kind", "layout", "n_sensors", "q", "n_parameters")),
                ("transient and cost", ("estimator", "t_trans", "seconds_fit", "seconds_run")),
                ("models", ("estimator", "rho_A_s", "rho_A_w", "growth_rate", "galerkin_k")))
HEADERS = {"fit_energy": "E", "fit_y1": "y₁", "fit_y10": "y₁₀", "fit_y20": "y₂₀", "fit_cp": "c_p",
           "n_sensors": "sensors", "n_parameters": "parameters", "seconds_fit": "fit (s)", "seconds_run": "run (s)",
           "fit_mse": "FIT_mse", "fit_mse_oracle": "oracle FIT_mse (a bound)",
           "fit_energy_oracle": "oracle E (a reference)", "rho_A_s": "ρ(Ã_s)", "rho_A_w": "ρ(Ã_w)", "growth_rate": "growth", "galerkin_k": "k"}
#: a curve whose |value| exceeds this many times the simulation's largest sets no y range: it is clipped
CLIP_FACTOR = 3.0


def tables_markdown(rows: list, groups=TABLE_GROUPS) -> str:
    """The comparison table as a few narrow tables (a heading each), columns renamed by :data:`HEADERS`."""
    out = []
    for title, cols in groups:
        present = [c for c in cols if any(r.get(c) is not None and r.get(c) == r.get(c) for r in rows)]
        if len(present) < 2:
            continue
        md = records_markdown([{HEADERS.get(c, c): r.get(c) for c in present} for r in rows])
        out += [f"#### {title}", "", md, ""]
    return "\n".join(out) or "(empty)"


def claims_markdown(claims: list) -> str:
    """The claims of §5 as a list (it wraps in a narrow column): verdict and claim, then criterion and ours."""
    if not claims:
        return "(no claim checked)"
    lines = []
    for c in claims:
        mark = {True: "✔ holds", False: "✘ does not hold"}.get(c.get("verdict"), str(c.get("verdict")))
        lines += [f"- **{mark}**: {c.get('claim')} ({c.get('where')})",
                  f"    - criterion: {c.get('criterion')}", f"    - ours: {c.get('ours')}"]
    return "\n".join(lines)


#: at most this many estimators besides the observer in one tab: with the simulation, every entry
#: of the E view's legend shows at 1280 x 800
TAB_ESTIMATORS = 5
#: a tab of the estimators of one kind not in a figure
KIND_TABS = {"observer": "observers", "lse": "LSE", "galerkin_kalman": "Galerkin", "true_kalman": "Kalman"}


def _groups(res: CompareResult) -> dict[str, list[str]]:
    """Tab name -> estimators (each tab with the observer): Figures 13, 14 and 15, then the rest in one
    tab, or one tab per kind (in chunks of :data:`TAB_ESTIMATORS`) when they are more; no empty tab."""
    names = list(res.validations)
    obs = res.pick("observer", "s")
    head = [obs] if obs in names else []
    out: dict[str, list[str]] = {}
    seen = {obs}
    for fig in (13, 14, 15):
        members = [n for n in res.figure_estimators(fig) if n in names]
        if [n for n in members if n not in seen]:  # a figure whose estimators all have a tab adds none
            out[f"Fig. {fig}"] = members
            seen.update(members)
    rest = [n for n in names if n not in seen]
    if len(rest) <= TAB_ESTIMATORS:
        if rest:
            out["other estimators" if out else "estimators"] = head + rest
        return out
    kinds: dict[str, list[str]] = {}
    for n in rest:
        kinds.setdefault(res.configs[n].kind, []).append(n)
    for kind, members in kinds.items():
        chunks = [members[i:i + TAB_ESTIMATORS] for i in range(0, len(members), TAB_ESTIMATORS)]
        for j, chunk in enumerate(chunks):
            tab = KIND_TABS.get(kind, kind) + (f" {j + 1}" if len(chunks) > 1 else "")
            out[tab] = head + chunk
    return out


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
    obs = res.pick("observer", "s")
    colour = {name: COLOURS[j % len(COLOURS)] for j, name in enumerate(res.validations)}
    with RunRecording(path, application_id=ident.application_id, recording_id=ident.recording_id,
                      name=ident.name, time_quantum=q_t, properties=ident.properties) as rec:
        rec.log_series("signals/s", res.test.t[::st], res.test.s[::st])
        peaks: dict[str, dict[str, float]] = {}
        for q in quantities:
            truth = energy(Y) if q == "energy" else Y[ROWS[q]]
            rec.log_series(f"compare/{q}/simulation", t, truth[n0::st])
            rec.log_series_style(f"compare/{q}/simulation", name=TRUE_STYLE[0], color=TRUE_STYLE[1], width=1.5)
            peaks[q] = {"simulation": float(np.nanmax(np.abs(truth[n0:])))}
            for name, v in res.validations.items():
                est = v.E_est if q == "energy" else v.Y_est[ROWS[q]]
                rec.log_series(f"compare/{q}/{name}", t, est[n0::st])
                # the observer wider, so that an estimator drawn over it (the true Kalman filter) leaves its edges visible
                rec.log_series_style(f"compare/{q}/{name}", name=name, color=colour[name],
                                     width=3.0 if name == obs else 1.0)
                peaks[q][name] = float(np.nanmax(np.abs(est[n0:])))
        n_range = (int(rec.index(res.test.t[0])[0]), int(rec.index(res.test.t[-1])[0]))
        label = {"energy": "E", "y1": "y₁", "y10": "y₁₀", "y20": "y₂₀"}
        tabs = []
        for tab, members in _groups(res).items():
            views = [series_view("input sensor s", ["signals/s"], n_range, timeline=rec.timeline, legend=False)]
            for q in quantities:
                ents = [f"compare/{q}/simulation"] + [f"compare/{q}/{n}" for n in members]
                ref = max(peaks[q]["simulation"], peaks[q].get(obs, 0.0))
                wild = [n for n in members if peaks[q][n] > CLIP_FACTOR * ref]
                y_range = None
                # a title that fits a 1280-pixel screen: the names are in the legend when there are many
                title = (f"{label[q]}: simulation and {', '.join(members)}" if len(members) <= 2
                         else f"{label[q]}: simulation and {len(members)} estimators")
                if wild:
                    y_range = (0.0, 1.2 * ref) if q == "energy" else (-1.2 * ref, 1.2 * ref)
                    title += " · clipped: " + ", ".join(f"{n} ↑ {peaks[q][n]:.0e}" for n in wild)
                views.append(series_view(title, ents, n_range, timeline=rec.timeline, legend=q == "energy",
                                         y_range=y_range))
            # the E view, with the legend, taller than the others: every entry of the legend shows at 1280 x 800
            shares = [0.7] + [2.2 if q == "energy" else 1.0 for q in quantities]
            tabs.append(rrb.Vertical(*views, row_shares=shares, name=tab))
        time_col = rrb.Tabs(*tabs, name="testing run")
        text = {"compare/summary": ("FITs", records_markdown(
                    [{"estimator": r.get("estimator"), "E %": r.get("fit_energy"), "y₁ %": r.get("fit_y1"),
                      "c_p %": r.get("fit_cp")} for r in res.table])),  # T_trans: in "table", transient and cost
                "compare/claims": ("claims", claims_markdown(res.claims)),
                "compare/table": ("table", tables_markdown(res.table)),
                "compare/galerkin_study": ("Galerkin", records_markdown(res.galerkin_study)),
                "compare/q_study_table": ("q study", records_markdown(res.q_study)),
                "metrics": ("metrics", all_metrics_table(res.metrics))}
        for ent, (_, md) in text.items():
            rec.log_text(ent, md)
        numbers = rrb.Tabs(*[rrb.TextDocumentView(origin=f"/{e}", name=n) for e, (n, _) in text.items()],
                           name="numbers")
        middle = list(_fields(rec, cfg, res)) if fields else []
        qv = _q_study(rec, res)
        if qv is not None:
            middle.append(qv)
        cols = [time_col] + ([rrb.Tabs(*middle, name="fields and studies")] if middle else []) + [numbers]
        shares = [0.47, 0.27, 0.26] if middle else [0.62, 0.38]  # a wide time column: the viewer ticks by width
        root = rrb.Horizontal(*cols, column_shares=shares, name=f"estimators compared, {ident.name}")
        rec.send_blueprint(rrb.Blueprint(root, *panels(timeline=rec.timeline, fps=playback_fps(*n_range))))
    return path
