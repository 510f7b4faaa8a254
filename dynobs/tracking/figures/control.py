"""The figures of §6 of [1]: Figure 16, fields open vs closed loop, and the trade-off sweep.

Each function takes arrays (or a summary table) and returns a :class:`matplotlib.figure.Figure`.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

from dynobs.data import SnapshotGrid

from ..describe import field_label

from . import new_figure

OPEN = dict(color="tab:red", lw=0.7, label="uncontrolled")
CLOSED = dict(color="k", lw=0.7, label="controlled")
REFERENCE = dict(color="tab:blue", lw=0.7, ls="--", label="LQG of the true system")


def fig16_control(t: np.ndarray, E_open: np.ndarray, E_closed: np.ndarray, u: np.ndarray, s: np.ndarray,
                  cp_open: np.ndarray, cp_closed: np.ndarray, window, *, objective: str,
                  E_reference: np.ndarray | None = None, cp_reference: np.ndarray | None = None):
    """Figure 16: E(t) open and closed loop (log axis), u(t), s(t), c_p(t) open and closed loop."""
    fig = new_figure((8.5, 8.0))
    axes = fig.subplots(4, 1, sharex=True)
    ax = axes[0]
    a, b = np.searchsorted(t, window[0]), np.searchsorted(t, window[1])
    shown = [E for E in (E_open, E_closed, E_reference) if E is not None]
    lo = 0.3 * min(float(E[a:b].min()) for E in shown)
    hi = 3.0 * max(float(E.max()) for E in shown)
    ax.semilogy(t, np.clip(E_open, lo, None), **OPEN)
    ax.semilogy(t, np.clip(E_closed, lo, None), **CLOSED)
    if E_reference is not None:
        ax.semilogy(t, np.clip(E_reference, lo, None), **REFERENCE)
    ax.set_ylim(lo, hi)
    ax.set_ylabel("E(t)")
    ax.legend(loc="upper right", fontsize=8, framealpha=0.9, ncol=3)
    ax.set_title(f"objective: {'energy in the window (Q = I)' if objective == 'energy' else 'c_p (Q = C_p* C_p)'}")
    axes[1].plot(t, u, "k", lw=0.6)
    axes[1].set_ylabel("u(t)")
    axes[2].plot(t, s, "k", lw=0.6)
    axes[2].set_ylabel("s(t)")
    axes[3].plot(t, cp_open, **OPEN)
    axes[3].plot(t, cp_closed, **CLOSED)
    if cp_reference is not None:
        axes[3].plot(t, cp_reference, **REFERENCE)
    axes[3].set_ylabel("c_p(t)")
    for a in axes:
        a.axvspan(window[0], window[1], color="0.93", zorder=-1)
    axes[-1].set_xlabel("t")
    return fig


def control_fields(grid: SnapshotGrid, times, open_fields, closed_fields):
    """The first component (streamwise velocity) open vs closed loop at a few instants, on one colour scale
    (±max of the uncontrolled field over the instants) shown by a colour bar; 1-D fields as curves."""
    n = len(times)
    if len(grid.shape) == 1:
        fig = new_figure((8, 2.2 * n))
        axes = fig.subplots(n, 1, squeeze=False)[:, 0]
        for ax, tt, a, b in zip(axes, times, open_fields, closed_fields):
            ax.plot(grid.coords["x"], grid.to_fields(a)[0], color=OPEN["color"], label=OPEN["label"])
            ax.plot(grid.coords["x"], grid.to_fields(b)[0], color=CLOSED["color"], label=CLOSED["label"])
            ax.set_title(f"t = {tt:g}")
            ax.set_ylabel(field_label(grid.components[0]))
        axes[0].legend(fontsize=8)
        axes[-1].set_xlabel("x")
        return fig
    fig = new_figure((11, 2.0 * n + 0.9))
    axes = fig.subplots(n, 2, squeeze=False, sharex=True, sharey=True)
    x, y = grid.coords["x"], grid.coords["y"]
    comp = grid.components[0]
    opens = [grid.to_fields(a)[0] for a in open_fields]
    lim = max(float(np.nanmax(np.abs(f))) for f in opens) or 1.0  # one scale: the uncontrolled flow's
    mesh = None
    for i, (tt, fa, b) in enumerate(zip(times, opens, closed_fields)):
        for ax, f, what in ((axes[i, 0], fa, "uncontrolled"), (axes[i, 1], grid.to_fields(b)[0], "controlled")):
            mesh = ax.pcolormesh(x, y, f, cmap="RdBu_r", vmin=-lim, vmax=lim, shading="auto")
            ax.set_ylim(0, min(float(y.max()), 10.0))
            ax.set_title(f"{comp} at t = {tt:g}, {what}", fontsize=9)
        axes[i, 0].set_ylabel("y")
    for ax in axes[-1]:
        ax.set_xlabel("x")
    fig.colorbar(mesh, ax=axes, orientation="horizontal", fraction=0.06, pad=0.12 / n, aspect=50,
                 label=f"{comp} (one scale for all panels: ±{lim:.3g}, the uncontrolled flow's largest)")
    return fig


def tradeoff(summary: pd.DataFrame, *, x: str = "u_rms", key: str = "control.weight"):
    """Reduction of each objective against u_rms over l (mean ± std over learning sections)."""
    fig = new_figure((6.5, 4.2))
    ax = fig.subplots()
    for objective, g in summary.groupby("control.objective"):
        g = g.sort_values(key)
        eb = ax.errorbar(g[f"{x}_mean"], g["reduction_mean"], xerr=g[f"{x}_std"], yerr=g["reduction_std"],
                         fmt="o-", capsize=3,
                         label="energy (Q = I)" if objective == "energy" else "c_p (Q = C_p* C_p)")
        for _, r in g.iterrows():
            ax.annotate(f"l={r[key]:g}", (r[f"{x}_mean"], r["reduction_mean"]), fontsize=7,
                        textcoords="offset points", xytext=(4, -8))
        if "ref_reduction_mean" in g and g["ref_reduction_mean"].notna().any():
            ax.plot(g["ref_u_rms_mean"], g["ref_reduction_mean"], "--", color=eb.lines[0].get_color(), lw=1,
                    alpha=0.7, label=f"true-system LQG ({objective})")
    ax.set_xscale("log")
    ax.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))  # 0.01, 0.02, 0.05, 0.1, ...
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("u_rms over the evaluation window")
    ax.set_ylabel("reduction of the objective (%)")
    ax.set_title(f"l over {summary[key].min():g}..{summary[key].max():g}, "
                 f"{int(summary['n_ok'].max())} learning sections per point")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return fig
