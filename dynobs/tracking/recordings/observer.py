"""The recording of an observer run (§4 of [1]): the testing run, the fields, the POD basis.

Layout (1280 x 800 and up), three columns:

- **time series of the testing run**, all on the same, whole, time range: a lane
  with the observer's phases (no estimate before ``validation.t_start``, the
  transient, the FIT window of Eq. (4.9)), then s, E and Ẽ, y₁, y₁₀ and c_p,
  simulation (black) against observer (red) — Figure 8;
- **fields and POD**: one view per instant of ``validation.fields_at`` (Figure 9),
  the simulated field above the one recovered from s by (4.2b), both on one
  colour scale shown by a colour bar (2-D fields: the wall-normal direction
  stretched, y <= 10) or as curves against x on one axis (1-D fields); the POD
  eigenvalues on a log axis (Figure 5a) and the first modes (Figure 5b);
- **numbers**: the FITs, the model, the run.

With ``tracking.fields=false`` (sweep jobs) only the signals are logged: s, E, Ẽ
and c_p.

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
from ..describe import flow_words
from ..rerun import RunRecording, time_quantum
from .common import (EST_STYLE, TRUE_STYLE, Identity, all_metrics_table, axis_note, metrics_table, panels, pinned,
                     playback_fps, series_view, time_range)

if TYPE_CHECKING:
    from dynobs.config import RunConfig
    from dynobs.tasks.observer import ObserverResult

Y_MAX = 10.0  #: wall-normal extent of the 2-D fields shown (the TS waves live below y ~ 10)
STRETCH_ROWS = 48  #: rows of a 2-D field after resampling onto a uniform y grid in [0, Y_MAX]
PHASES = {
    "before": ("no estimate", (205, 205, 205)),
    "transient": ("observer transient", (244, 180, 0)),
    "fit": ("FIT window", (76, 175, 80)),
    "after": ("after the window", (225, 225, 225)),
}
SWEEP_ENTITY = "sweep"  #: entities of sweep.rrd


def _series(res: ObserverResult, stride: int, full: bool, sensor_s: str = "upstream",
            sensor_cp: str = "downstream") -> tuple[dict, dict]:
    """Entities -> (t, values), and view name -> entities, of the testing run (``sensor_s``: what s is)."""
    v, test = res.validation, res.test
    n0 = v.n0
    t = v.t[n0::stride]
    series = {"signals/s": (test.t[::stride], test.s[::stride])}
    pairs = {"energy": (v.E, v.E_est), "cp": (v.cp_true, v.cp_est)}
    if full:
        pairs["y1"] = (v.Y_true[0], v.Y_est[0])
        if v.Y_true.shape[0] >= 10:
            pairs["y10"] = (v.Y_true[9], v.Y_est[9])
    for key, (true, est) in pairs.items():
        series[f"observer/{key}/true"] = (t, true[n0::stride])
        series[f"observer/{key}/estimated"] = (t, est[n0::stride])
    names = {"energy": "energy E (simulation), Ẽ (observer)", "y1": "POD coefficient y₁: simulation, observer",
             "y10": "POD coefficient y₁₀: simulation, observer", "cp": f"c_p ({sensor_cp}): simulation, observer"}
    views = {f"input sensor s ({sensor_s})": ["signals/s"]}
    for key in ("energy", "y1", "y10", "cp"):
        if key in pairs:
            views[names[key]] = [f"observer/{key}/true", f"observer/{key}/estimated"]
    return series, views


def _phases(rec: RunRecording, res: ObserverResult) -> str:
    """The observer's phases as a state lane; returns the lane's view name."""
    v = res.validation
    a, b = v.window
    t = v.t
    times = [t[0], t[v.n0], t[a], t[min(b, t.size - 1)]]
    states = ["before", "transient", "fit", "after"] if times[0] < times[1] else [None, "transient", "fit", "after"]
    rec.log_states("observer/phase", times, states, PHASES)
    return f"observer from t = {t[v.n0]:g}; FIT window [{t[a]:g}, {t[b - 1]:g}] · {axis_note(rec.timeline)}"


def _component_label(res: ObserverResult) -> str:
    comp = res.learn.grid.components[0]
    return "Re q" if comp == "re" else comp


def _field_2d(grid, vec: np.ndarray, stride_x: int) -> tuple[np.ndarray, np.ndarray]:
    """First component, y <= Y_MAX resampled on a uniform grid, every stride_x-th column; and x."""
    f = grid.to_fields(vec)[0]
    y, x = grid.coords["y"], grid.coords["x"]
    y_new = np.linspace(0.0, min(Y_MAX, float(y.max())), STRETCH_ROWS)
    return P.resample_rows(f, y, y_new)[:, ::stride_x], x[::stride_x]


def stack_fields(rec: RunRecording, cfg: RunConfig, grid, root: str, rows, fields, vmax: float, label: str,
                 *, height: float = 24.0) -> rrb.VisualBounds2D:
    """Fields under ``root`` on one colour scale ±``vmax``; returns the bounds of the drawing.

    ``rows`` is [(entity, title, colour), ...] and ``fields`` [(t, {entity: snapshot}), ...].
    2-D fields: one image per panel, stacked top to bottom (y <= Y_MAX, stretched to
    ``height``), titled, with one colour bar below. 1-D fields: one curve per panel on one
    axis (the first wider), the legend beside the axes.
    """
    x = grid.coords["x"]
    if len(grid.shape) == 1:
        frame = P.Frame((float(x[0]), float(x[-1])), (-1.15 * vmax, 1.15 * vmax), width=100, height=40)
        P.draw_axes(rec, f"{root}/axes", frame, x_label="x", y_label=label)
        for j, (entity, title, colour) in enumerate(rows):
            P.draw_text(rec, f"{root}/axes/legend/{j}", frame, float(x[-1]) + 0.08 * (x[-1] - x[0]),
                        (1.0 - 0.2 * j) * vmax, f"— {title}", colour=colour)
            for tt, f in fields:
                P.draw_curve(rec, f"{root}/{entity}", frame, x, grid.to_fields(f[entity])[0], colour=colour,
                             t=tt, width=1.5 if j == 0 else 1.0)
        return frame.bounds(right=30)
    sx = max(1, int(cfg.tracking.field_stride[1]))
    y_top = min(Y_MAX, float(grid.coords["y"].max()))
    frames = [P.Frame((float(x[0]), float(x[-1])), (0.0, y_top), width=100, height=height)]
    for _ in rows[1:]:
        frames.append(frames[-1].below(7))
    last = frames[-1]
    bar = P.Frame((-vmax, vmax), (0.0, 1.0), left=30, top=last.top + last.height + 13, width=40, height=2.5)
    y_ticks = np.array([0.0, y_top / 2, y_top]) if height >= 20 else np.array([0.0, y_top])
    for j, ((entity, title, _), fr) in enumerate(zip(rows, frames)):
        end = j == len(rows) - 1
        P.draw_axes(rec, f"{root}/axes/{j}", fr, x_label="x" if end else "", y_label="y" if j == 0 else "",
                    title=title, zero_line=False, x_tick_labels=end, y_ticks=y_ticks, grid=False)
        for tt, f in fields:
            P.draw_image(rec, f"{root}/{entity}", fr, _field_2d(grid, f[entity], sx)[0], limits=(-vmax, vmax), t=tt)
    P.draw_colour_bar(rec, f"{root}/colour_bar", bar, (-vmax, vmax), label=label)
    return P.union_bounds(*frames, bar, bottom=6)


def paired_fields(rec: RunRecording, cfg: RunConfig, grid, fields, label: str,
                  titles: tuple[str, str] = ("simulation", "observer, from s by (4.3), (4.2b)"),
                  root: str = "fields", names: tuple[str, str] = ("true", "estimated"),
                  colours: tuple = (TRUE_STYLE[1], EST_STYLE[1])) -> list[rrb.View]:
    """Per instant of ``fields`` [(t, upper, lower), ...], two fields on one colour scale (or one axis).

    The colour scale is ±max|upper| over all instants (:func:`stack_fields`); the fields are
    logged as ``<root>/<names[0]>`` and ``<root>/<names[1]>``, in ``colours`` (those of the
    time series). Returns one view per instant, named by it.
    """
    vmax = max(float(np.nanmax(np.abs(grid.to_fields(f[1])[0]))) for f in fields) or 1.0
    one_d = len(grid.shape) == 1
    short = titles[1].split(",")[0]
    rows = [(names[0], titles[0], colours[0]), (names[1], short if one_d else titles[1], colours[1])]
    bounds = stack_fields(rec, cfg, grid, root, rows, [(tt, {names[0]: a, names[1]: b}) for tt, a, b in fields],
                          vmax, label)
    what = f"(x) at t = {{}}: {titles[0]}, {short}" if one_d else f" at t = {{}}, y stretched; one colour scale ±{vmax:.3g}"
    return [rrb.Spatial2DView(origin=f"/{root}", name=f"{label}" + what.format(f"{tt:g}"), visual_bounds=bounds,
                              time_ranges=pinned(rec.timeline, rec.index(tt)[0])) for tt, _, _ in fields]


def _fields(rec: RunRecording, cfg: RunConfig, res: ObserverResult) -> list[rrb.View]:
    """Figure 9: per instant, simulation and observer on one colour scale (or one axis)."""
    return paired_fields(rec, cfg, res.learn.grid, res.fields, _component_label(res))


def _pod(rec: RunRecording, cfg: RunConfig, res: ObserverResult) -> list[rrb.View]:
    """Figure 5: eigenvalues on a log axis, the first modes (curves for 1-D, images for 2-D)."""
    pod = res.pod.pod
    lam = np.asarray(pod.eigenvalues[: max(100, pod.k)], dtype=float)
    rel = lam / lam[0]
    pos = rel[rel > 0]
    frame = P.Frame((0.0, rel.size + 1.0), (10.0 ** np.floor(np.log10(pos.min())), 2.0), width=100, height=60,
                    log_y=True)
    P.draw_axes(rec, "pod/eigenvalues/axes", frame, x_label="mode i")
    P.draw_curve(rec, "pod/eigenvalues", frame, np.arange(1, rel.size + 1), rel, markers=rel.size <= 120)
    P.draw_vline(rec, "pod/eigenvalues/k", frame, pod.k + 0.5, label=f"k = {pod.k}", colour=P.RED)
    P.draw_text(rec, "pod/eigenvalues/energy", frame, 0.55 * rel.size, 10 ** (0.75 * np.log10(frame.y_range[0])),
                f"10 modes: {100 * pod.energy_fraction(10):.1f}% of E")
    views = [rrb.Spatial2DView(origin="/pod/eigenvalues", name="POD spectrum λᵢ/λ₁ (Fig. 5a)",
                               visual_bounds=frame.bounds())]
    grid = res.learn.grid
    n = min(cfg.tracking.n_mode_images, pod.k)
    if n == 0:
        return views
    label = _component_label(res)
    x = grid.coords["x"]
    frames = []
    for j in range(n):
        mode = pod.modes[:, j]
        if len(grid.shape) == 1:
            f = grid.to_fields(mode)[0]
            m = float(np.max(np.abs(f))) or 1.0
            frame = P.Frame((float(x[0]), float(x[-1])), (-1.15 * m, 1.15 * m), top=j * 26.0, width=100, height=18)
            P.draw_axes(rec, f"pod/modes/axes/{j + 1}", frame, x_label="x" if j == n - 1 else "",
                        title=f"Φ{j + 1}", y_ticks=np.array([0.0]), x_tick_labels=j == n - 1)
            P.draw_curve(rec, f"pod/modes/{j + 1}", frame, x, f)
        else:
            f, _ = _field_2d(grid, mode, max(1, int(cfg.tracking.field_stride[1])))
            m = float(np.max(np.abs(f))) or 1.0
            frame = P.Frame((float(x[0]), float(x[-1])), (0.0, min(Y_MAX, float(grid.coords["y"].max()))),
                            top=j * 30.0, width=100, height=20)
            P.draw_axes(rec, f"pod/modes/axes/{j + 1}", frame, x_label="x" if j == n - 1 else "",
                        title=f"Φ{j + 1} ({label}), colour ±{m:.2g}", zero_line=False, x_tick_labels=j == n - 1)
            P.draw_image(rec, f"pod/modes/{j + 1}", frame, f, limits=(-m, m))
        frames.append(frame)
    views.append(rrb.Spatial2DView(origin="/pod/modes", name=f"POD modes Φ1–Φ{n} ({label}, Fig. 5b)",
                                   visual_bounds=P.union_bounds(*frames)))
    return views


def numbers_rows(res: ObserverResult) -> list[tuple[str, object]]:
    """The rows (label, value) of the FIT-and-model table; FIT y₁₀ only with 10 modes or more."""
    m = res.metrics
    rows = [("FIT E, %", m.get("fit_energy")), ("FIT y₁, %", m.get("fit_y1"))]
    if res.validation.Y_true.shape[0] >= 10:
        rows.append(("FIT y₁₀, %", m.get("fit_y10")))
    rows += [("FIT c_p, %", m.get("fit_cp")), ("T_trans", m.get("t_trans")), ("ρ(Ã_s)", m.get("rho_A_s")),
             ("ρ(Ã_w)", m.get("rho_A_w")), ("k", res.pod.pod.k), ("N_snap", res.plan.n_snap),
             ("p", m.get("past_horizon")), ("E in 10 modes, %", None if m.get("pod_energy_10") is None
                                            else 100 * m["pod_energy_10"]),
             ("‖s−C̃Y‖/‖s‖", m.get("sensor_rel_err_lstsq"))]
    return rows


def _numbers(res: ObserverResult) -> str:
    """The FIT-and-model table; a missing metric shows "—" (a test reads that none does)."""
    v = res.validation
    a, b = v.window
    head = f"FIT over [{v.t[a]:g}, {v.t[b - 1]:g}]"
    return metrics_table([(label, "—" if x is None else x) for label, x in numbers_rows(res)], header=(head, ""))


def observer_recording(cfg: RunConfig, res: ObserverResult, path: Path, ident: Identity) -> Path:
    """Write ``path``: see the module docstring for what it holds and how it is laid out.

    Parameters
    ----------
    cfg : RunConfig
        For ``tracking.*`` (series stride, fields, number of modes).
    res : ObserverResult
    path : Path
        The ``.rrd`` file to write.
    ident : Identity
        Application id, recording id and name (:func:`~.common.run_identity`).

    Returns
    -------
    Path
    """
    stride = max(1, cfg.tracking.series_stride)
    full = bool(cfg.tracking.fields)
    words = flow_words(cfg.solver, cfg.solver.name, res.learn.grid.components[0])
    series, groups = _series(res, stride, full, words.sensor_s, words.sensor_cp)
    v = res.validation
    q = time_quantum(*(tt for tt, _ in series.values()), v.t[v.n0], v.t[v.window[0]], v.t[v.window[1] - 1],
                     np.array([f[0] for f in res.fields] if full else []))
    with RunRecording(path, application_id=ident.application_id, recording_id=ident.recording_id,
                      name=ident.name, time_quantum=q, properties=ident.properties) as rec:
        for name, (tt, vals) in series.items():
            rec.log_series(name, tt, vals)
            who = EST_STYLE if name.endswith("/estimated") else TRUE_STYLE if name.endswith("/true") else None
            if who is not None:
                rec.log_series_style(name, name=who[0], color=who[1], width=1.0 if who is EST_STYLE else 1.5)
        lane = _phases(rec, res)
        n_range = (int(rec.index(res.test.t[0])[0]), int(rec.index(res.test.t[-1])[0]))
        axis = dict(timeline=rec.timeline)
        ts_views: list = [rrb.StateTimelineView(origin="/observer/phase", name=lane,
                                                time_view=rrb.TimeAxis(view_range=time_range(*n_range)))]
        ts_views += [series_view(name, ents, n_range, legend=name.startswith("energy"), **axis)
                     for name, ents in groups.items()]
        time_col = rrb.Vertical(*ts_views, row_shares=[0.7] + [1.0] * (len(ts_views) - 1),
                                name=f"testing run against {rec.timeline}")
        rec.log_text("metrics/observer", _numbers(res))
        rec.log_text("metrics/all", all_metrics_table(res.metrics))
        numbers = rrb.Tabs(rrb.TextDocumentView(origin="/metrics/observer", name="FIT and model"),
                           rrb.TextDocumentView(origin="/metrics/all", name="all metrics"), name="numbers")
        if full and res.fields:
            field_views = _fields(rec, cfg, res)
            eig_view, *mode_views = _pod(rec, cfg, res)
            middle = rrb.Tabs(rrb.Vertical(*field_views, name="fields (Fig. 9)"), *mode_views,
                              name="fields and POD modes")
            right = rrb.Vertical(numbers, eig_view, row_shares=[1.1, 1.0], name="numbers and POD spectrum")
            root = rrb.Horizontal(time_col, middle, right, column_shares=[0.48, 0.33, 0.19],
                                  name=f"observer run {ident.name}")
        elif ident.sweep:
            root = sweep_layout(time_col, numbers)
        else:
            root = rrb.Horizontal(time_col, numbers, column_shares=[0.75, 0.25], name=f"observer run {ident.name}")
        rec.send_blueprint(rrb.Blueprint(root, *panels(timeline=rec.timeline, fps=playback_fps(*n_range),
                                                        sources=ident.sweep)))
    return path


def sweep_layout(job_views: rrb.Container, job_numbers: rrb.Container | rrb.View) -> rrb.Container:
    """The layout of a sweep's jobs: the selected job's signals and numbers (nothing else, so no view is empty).

    The sweep's own curves are in ``sweep.rrd``, under an application id and a layout of
    their own (:func:`~.common.sweep_application_id` with ``summary=True``).
    """
    return rrb.Horizontal(job_views, job_numbers, column_shares=[0.72, 0.28],
                          name="one job of the sweep (select another in the left panel)")
