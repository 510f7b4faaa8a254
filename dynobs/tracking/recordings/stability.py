"""Recordings of the stability task (§2.2 of [1], Figures 2-3) and of the solver verification (§2).

Stability: the neutral curve ω(x) of both branches with the bands [1] quotes at the
inlet and the outlet, the dispersion relation ω(α_r) and the spatial growth rate
-α_i(ω) at each station, the group velocity, and the numbers beside the paper's.

Verification (LNS against local theory, :mod:`dynobs.stability.verify`): the TS wave's
wall-shear amplitude and local wavenumber along x against Orr–Sommerfeld, the impulse
wave packet at two sensors (on the time axis), the fringe's local reflection, and the
eigenvalues of the global operator near the imaginary axis.

Everything but the wave packet is drawn against a space or frequency axis
(:mod:`dynobs.tracking.plot2d`).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import rerun.blueprint as rrb

from dynobs.paper import PAPER, PAPER_BANDS, STABILITY_KEYS

from .. import plot2d as P
from ..rerun import RunRecording, time_quantum
from .common import Identity, all_metrics_table, fmt, panels, playback_fps, series_view

if TYPE_CHECKING:
    from dynobs.tasks.stability import StabilityResult
    from dynobs.tasks.verify import VerifyResult


def _open(path: Path, ident: Identity, q: float = 1.0) -> RunRecording:
    return RunRecording(path, application_id=ident.application_id, recording_id=ident.recording_id,
                        name=ident.name, time_quantum=q, properties=ident.properties)


def _top(values: list[np.ndarray], pad: float = 1.1) -> float:
    return pad * max(float(np.nanmax(v)) for v in values)


def _station_label(d: Any) -> str:
    return f"x = {d.x:g} (Re {d.re_local:.0f})"


def _legend(rec: RunRecording, entity: str, frame: P.Frame, items: list[tuple[str, tuple[int, int, int]]],
            *, x: float = 0.62, y: float = 0.93) -> None:
    """Legend entries stacked in ``frame`` from fractional position (x, y) downward."""
    (x0, x1), (y0, y1) = frame.x_range, frame.y_range
    for i, (text, colour) in enumerate(items):
        yy = y - 0.1 * i
        P.draw_text(rec, f"{entity}/{i}", frame, x0 + x * (x1 - x0), y0 + yy * (y1 - y0), f"— {text}", colour=colour)


SHORT = {"re_crit": "Re_δ*,c (local)", "omega_lo_inlet": "ω_I at x = 0", "omega_hi_inlet": "ω_II at x = 0",
         "omega_lo_outlet": "ω_I at outlet", "omega_hi_outlet": "ω_II at outlet", "group_velocity": "v_g"}


def _against_paper(m: dict) -> str:
    """Our §2.2 numbers beside the paper's, short labels (the full names are in report.md)."""
    lines = ["| §2.2 | ours | [1] |", "|:--|--:|--:|"]
    lines += [f"| {SHORT.get(k, k)} | {fmt(m[k])} | {PAPER[k].value:g} |" for k in STABILITY_KEYS if k in m]
    if "alpha_crit" in m:
        lines.append(f"| α_c (local) | {fmt(m['alpha_crit'])} | |")
    return "\n".join(lines)


def stability_recording(res: StabilityResult, path: Path, ident: Identity) -> Path:
    """Write the stability recording: Figures 2-3 as curves and the numbers against [1]."""
    a = res.analysis
    m = res.metrics
    with _open(path, ident) as rec:
        x = np.asarray(a.x, float)
        top = _top([np.asarray(a.omega_hi_curve)])
        nc = P.Frame((float(x[0]), float(x[-1])), (0.0, top), width=100, height=55)
        P.draw_axes(rec, "stability/neutral_curve/axes", nc, x_label="x / δ₀*", y_label="ω δ₀*/U∞")
        P.draw_curve(rec, "stability/neutral_curve/branch_I", nc, x, a.omega_lo_curve, colour=P.BLUE)
        P.draw_curve(rec, "stability/neutral_curve/branch_II", nc, x, a.omega_hi_curve, colour=P.BLUE, width=2.0)
        band_x = np.array([x[0], x[0], x[-1], x[-1]])
        band_w = np.array([*PAPER_BANDS["inlet"], *PAPER_BANDS["outlet"]])
        P.draw_curve(rec, "stability/neutral_curve/paper", nc, band_x, band_w, colour=P.BLACK, markers=True,
                     line=False, width=2.0)
        _legend(rec, "stability/neutral_curve/legend", nc, [("branch I", P.BLUE), ("branch II (bold)", P.BLUE),
                                                            ("[1] §2.2, band ends", P.BLACK)])
        disp = list(a.dispersion)
        colours = [P.PALETTE[i % len(P.PALETTE)] for i in range(len(disp))]
        a_max = _top([d.alpha.real for d in disp])
        w_max = _top([d.omega for d in disp], 1.0)
        dr = P.Frame((0.0, a_max), (0.0, w_max), width=100, height=55)
        gr_top = _top([-d.alpha.imag for d in disp], 1.0)
        gr = P.Frame((0.0, w_max), (-0.6 * gr_top, 1.6 * gr_top), width=100, height=55)
        vg = P.Frame((0.0, w_max), (0.0, _top([np.clip(d.group_velocity, 0, 1) for d in disp], 1.15)),
                     width=100, height=55)
        P.draw_axes(rec, "stability/dispersion/axes", dr, x_label="α_r δ₀*", y_label="ω δ₀*/U∞")
        P.draw_axes(rec, "stability/growth/axes", gr, x_label="ω δ₀*/U∞", y_label="−α_i δ₀*")
        P.draw_axes(rec, "stability/group_velocity/axes", vg, x_label="ω δ₀*/U∞", y_label="v_g / U∞")
        for i, (d, c) in enumerate(zip(disp, colours)):
            grow = -d.alpha.imag
            P.draw_curve(rec, f"stability/dispersion/{i}", dr, d.alpha.real, d.omega, colour=c)
            P.draw_curve(rec, f"stability/growth/{i}", gr, d.omega, grow, colour=c)
            P.draw_curve(rec, f"stability/group_velocity/{i}", vg, d.omega,
                         np.where(grow > 0, d.group_velocity, np.nan), colour=c)
        items = [(_station_label(d), c) for d, c in zip(disp, colours)]
        _legend(rec, "stability/growth/legend", gr, items, x=0.6)
        _legend(rec, "stability/group_velocity/legend", vg, items, x=0.6)
        _legend(rec, "stability/dispersion/legend", dr, items, x=0.22)  # labels are centred: clear of the ticks
        v_paper = PAPER["group_velocity"].value
        P.draw_curve(rec, "stability/group_velocity/paper", vg, np.array([0.0, w_max]), np.array([v_paper] * 2),
                     colour=P.GREY, width=0.75)
        P.draw_text(rec, "stability/group_velocity/paper_label", vg, 0.85 * w_max, v_paper, f"[1]: {v_paper:g}",
                    colour=P.GREY)
        rec.log_text("metrics/stability", _against_paper(m))
        rec.log_text("metrics/all", all_metrics_table(m))
        views = rrb.Grid(
            rrb.Spatial2DView(origin="/stability/neutral_curve", name="Fig. 2: neutral curve ω(x), both branches",
                              visual_bounds=nc.bounds()),
            rrb.Spatial2DView(origin="/stability/growth", name="Fig. 3b: spatial growth −α_i(ω) per station",
                              visual_bounds=gr.bounds()),
            rrb.Spatial2DView(origin="/stability/dispersion", name="Fig. 3a: dispersion ω(α_r) (slope: v_g)",
                              visual_bounds=dr.bounds()),
            rrb.Spatial2DView(origin="/stability/group_velocity", name="group velocity v_g(ω) where unstable",
                              visual_bounds=vg.bounds()),
            grid_columns=2, name="local stability (§2.2)")
        numbers = rrb.Tabs(rrb.TextDocumentView(origin="/metrics/stability", name="against the paper"),
                           rrb.TextDocumentView(origin="/metrics/all", name="all metrics"), name="numbers")
        root = rrb.Horizontal(views, numbers, column_shares=[0.72, 0.28], name=f"stability run {ident.name}")
        rec.send_blueprint(rrb.Blueprint(root, *panels(timeline=None)))
    return path


def _ts_views(rec: RunRecording, ts: list[dict]) -> list[rrb.View]:
    """TS waves: ln|τ_w(x)/τ_w(300)| and the local wavenumber, LNS (curves) against OS (dots)."""
    colours = [P.PALETTE[i % len(P.PALETTE)] for i in range(len(ts))]
    x = np.asarray(ts[0]["x"], float)
    amps, waves = [], []
    for r in ts:
        tau = np.asarray(r["tau"])
        i0 = int(np.argmin(abs(r["x"] - 300.0)))
        amps.append(np.log(np.abs(tau) / abs(tau[i0])))
        waves.append(np.gradient(-np.unwrap(np.angle(tau)), r["x"]))
    lo = min(float(np.nanmin(v)) for v in amps)
    amp = P.Frame((float(x[0]), float(x[-1])), (min(lo, -1.0), _top(amps + [np.array([r["n_os"] for r in ts])], 1.15)),
                  width=100, height=55)
    wav = P.Frame((float(x[0]), float(x[-1])), (0.0, 0.4), width=100, height=55)
    P.draw_axes(rec, "verify/ts/amplitude/axes", amp, x_label="x", y_label="ln |τ_w(x)/τ_w(300)|")
    P.draw_axes(rec, "verify/ts/wavenumber/axes", wav, x_label="x", y_label="α_r")
    for i, (r, c) in enumerate(zip(ts, colours)):
        P.draw_curve(rec, f"verify/ts/amplitude/lns_{i}", amp, x, amps[i], colour=c)
        P.draw_curve(rec, f"verify/ts/amplitude/os_{i}", amp, np.array([800.0]), np.array([r["n_os"]]), colour=c,
                     markers=True, width=2.5)
        P.draw_curve(rec, f"verify/ts/wavenumber/lns_{i}", wav, x, waves[i], colour=c)
        P.draw_curve(rec, f"verify/ts/wavenumber/os_{i}", wav, r["x_os"], np.asarray(r["alpha_os_x"]).real, colour=c,
                     markers=True, width=2.0)
    items = [(f"ω = {r['omega']:g}", c) for r, c in zip(ts, colours)]
    _legend(rec, "verify/ts/amplitude/legend", amp, items + [("dots: OS N(800)", P.GREY)], x=0.05)
    _legend(rec, "verify/ts/wavenumber/legend", wav, items + [("dots: OS α_r", P.GREY)], x=0.05)
    return [rrb.Spatial2DView(origin="/verify/ts/amplitude", name="TS wall-shear amplitude: LNS vs OS N-factor",
                              visual_bounds=amp.bounds()),
            rrb.Spatial2DView(origin="/verify/ts/wavenumber", name="TS wavenumber α_r(x): LNS vs OS",
                              visual_bounds=wav.bounds())]


def verify_recording(res: VerifyResult, path: Path, ident: Identity) -> Path:
    """Write the verification recording (see the module docstring)."""
    r = res.result
    p = r.get("packet")
    q = time_quantum(p["t"]) if p is not None else 1.0
    with _open(path, ident, q) as rec:
        views: list = []
        if r.get("ts"):
            views += _ts_views(rec, r["ts"])
        fps = None
        if p is not None:
            t = np.asarray(p["t"], float)
            rec.log_series("verify/packet/s", t, p["s"] / np.max(np.abs(p["s"])))
            rec.log_series("verify/packet/far", t, p["far"] / np.max(np.abs(p["far"])))
            rec.log_series_style("verify/packet/s", name="s (x = 200)", color=P.BLACK)
            rec.log_series_style("verify/packet/far", name=f"x = {p['x_far']:g}", color=P.RED)
            n = (int(rec.index(t[0])[0]), int(rec.index(t[-1])[0]))
            fps = playback_fps(*n)
            views.append(series_view(f"impulse wave packet (normalised); v_g = {p['packet_group_velocity']:.3f}",
                                     ["verify/packet/s", "verify/packet/far"], n, timeline=rec.timeline))
        if "reflection" in r:
            ref = r["reflection"]
            xr = np.asarray(ref["x"], float)
            curves = {k: np.asarray(v, float) for k, v in ref.items() if k.startswith("reflection_local_")}
            pos = np.concatenate([v[(v > 0) & (xr <= 1000)] for v in curves.values()])
            fr = P.Frame((float(xr[0]), min(1000.0, float(xr[-1]))),
                         (10.0 ** np.floor(np.log10(pos.min())), 10.0 ** np.ceil(np.log10(pos.max()))),
                         width=100, height=55, log_y=True)
            P.draw_axes(rec, "verify/reflection/axes", fr, x_label="x", y_label="|τ − τ_long|/|τ_long|")
            items = []
            for i, (k, v) in enumerate(curves.items()):
                c = P.PALETTE[i % len(P.PALETTE)]
                keep = xr <= 1000
                P.draw_curve(rec, f"verify/reflection/{i}", fr, xr[keep], v[keep], colour=c)
                items.append((f"ω = {k.rsplit('_', 1)[-1]}", c))
            _legend(rec, "verify/reflection/legend", fr, items, x=0.05)
            views.append(rrb.Spatial2DView(origin="/verify/reflection", visual_bounds=fr.bounds(),
                                           name=f"fringe: local reflection (ratio {ref['reflection_ratio']:.2g})"))
        if "eigen" in r:
            e = np.asarray(r["eigen"]["eigenvalues"])
            pad = 0.1 * (np.ptp(e.real) or 1.0)
            fe = P.Frame((float(e.imag.min()) - 0.05, float(e.imag.max()) + 0.05),
                         (float(e.real.min()) - pad, max(float(e.real.max()), 0.0) + pad), width=100, height=55)
            P.draw_axes(rec, "verify/eigenvalues/axes", fe, x_label="Im λ", y_label="Re λ")
            order = np.argsort(e.imag)
            rec.log_at("verify/eigenvalues", None, *P.points(fe, e.imag[order], e.real[order]))
            views.append(rrb.Spatial2DView(origin="/verify/eigenvalues", visual_bounds=fe.bounds(),
                                           name=f"eigenvalues near iω (max Re λ = {r['eigen']['max_growth_rate']:.2e})"))
        rec.log_text("metrics/verify", all_metrics_table(res.metrics))
        grid = rrb.Grid(*views, grid_columns=2, name="LNS against local theory (§2)") if views else None
        text = rrb.TextDocumentView(origin="/metrics/verify", name="verification metrics")
        root = rrb.Horizontal(grid, text, column_shares=[0.74, 0.26], name=f"verification {ident.name}") if grid \
            else rrb.Horizontal(text, name=f"verification {ident.name}")
        rec.send_blueprint(rrb.Blueprint(root, *panels(timeline=rec.timeline if p is not None else None, fps=fps)))
    return path

