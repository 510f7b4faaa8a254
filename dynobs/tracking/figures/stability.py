"""Figures 2 and 3 of [1] and the solver-verification figures.

Plotting only: the numbers come from :func:`dynobs.stability.blasius.run_stability_analysis`
and :func:`dynobs.stability.verify.run_verification`.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014), "A dynamic observer to
    capture and control perturbation energy in noise amplifiers".
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from dynobs.paper import PAPER_BANDS
from dynobs.solver.baseflow import virtual_origin

from . import new_figure as _figure

if TYPE_CHECKING:
    from dynobs.stability.blasius import StabilityAnalysis

__all__ = ["plot_neutral_curve", "plot_dispersion", "plot_verification"]


def plot_neutral_curve(result: "StabilityAnalysis", show_paper: bool = True) -> Figure:
    """Figure 2 of [1]: neutral frequencies (inlet units) against x.

    Parameters
    ----------
    result : StabilityAnalysis
    show_paper : bool
        Mark the band edges quoted in section 2.2 of [1] at x = 0 and x = x_max.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _figure((6.0, 4.0))
    ax = fig.add_subplot()
    ax.fill_between(result.x, result.omega_lo_curve, result.omega_hi_curve, color="C0", alpha=0.2,
                    label="unstable (local spatial analysis)")
    ax.plot(result.x, result.omega_lo_curve, "C0-", label="branch I")
    ax.plot(result.x, result.omega_hi_curve, "C0--", label="branch II")
    if show_paper:
        x_end = result.config.x_max
        for x, key in ((0.0, "inlet"), (x_end, "outlet")):
            ax.plot([x, x], PAPER_BANDS[key], "kx", ms=8,
                    label="[1], section 2.2" if key == "inlet" else None)
    ax.set_xlabel(r"$x / \delta_0^*$")
    ax.set_ylabel(r"$\omega\,\delta_0^*/U_\infty$")
    ax.set_xlim(result.x[0], result.x[-1])
    ax.legend(loc="upper right", fontsize=8)
    top = ax.secondary_xaxis("top", functions=(
        lambda x: result.config.re_inlet * np.sqrt(1.0 + np.asarray(x) / _x0(result)),
        lambda r: _x0(result) * ((np.asarray(r) / result.config.re_inlet) ** 2 - 1.0)))
    top.set_xlabel(r"$Re_{\delta^*}(x)$")
    ax.text(0.02, 0.03, rf"$Re_{{\delta^*,c}} = {result.re_crit:.1f}$ (local)",
            transform=ax.transAxes, fontsize=8)
    return fig


def _x0(result: "StabilityAnalysis") -> float:
    return virtual_origin(result.config.re_inlet)


def plot_dispersion(result: "StabilityAnalysis") -> Figure:
    """Figure 3 of [1]: spatial dispersion relation at the inlet, middle and outlet.

    Left: omega against alpha_r (its slope is the real-axis group velocity);
    right: spatial growth rate -alpha_i against omega. Unstable parts are drawn bold.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _figure((9.0, 3.8))
    ax_r, ax_i = fig.subplots(1, 2)
    for k, disp in enumerate(result.dispersion):
        growth = -disp.alpha.imag
        unstable = np.where(growth > 0.0, growth, np.nan)
        label = rf"$x = {disp.x:g}$, $Re_{{\delta^*}} = {disp.re_local:.0f}$"
        ax_r.plot(disp.alpha.real, disp.omega, f"C{k}-", lw=0.8)
        ax_r.plot(np.where(growth > 0.0, disp.alpha.real, np.nan), disp.omega, f"C{k}-", lw=2.5,
                  label=label)
        ax_i.plot(disp.omega, growth, f"C{k}-", lw=0.8)
        ax_i.plot(disp.omega, unstable, f"C{k}-", lw=2.5, label=label)
    ax_r.set_xlabel(r"$\alpha_r\,\delta_0^*$")
    ax_r.set_ylabel(r"$\omega\,\delta_0^*/U_\infty$")
    ax_r.set_title(rf"$v_g \approx {result.group_velocity:.3f}\,U_\infty$ (real axis)",
                   fontsize=9, loc="left")
    ax_i.axhline(0.0, color="k", lw=0.5)
    ax_i.set_xlabel(r"$\omega\,\delta_0^*/U_\infty$")
    ax_i.set_ylabel(r"$-\alpha_i\,\delta_0^*$")
    top = max(float(np.nanmax(-d.alpha.imag)) for d in result.dispersion)
    ax_i.set_ylim(-0.5 * top, 1.2 * top)
    ax_i.legend(fontsize=8)
    return fig


def plot_verification(result: dict) -> dict[str, Figure]:
    """Figures of a :func:`dynobs.stability.verify.run_verification` result, by name."""
    figs = {}
    if "ts" in result:
        fig = _figure((7, 6))
        ax = fig.subplots(2, 1, sharex=True)
        for r in result["ts"]:
            x, tau = r["x"], r["tau"]
            ax[0].semilogy(x, abs(tau), label=f"LNS omega={r['omega']:g}")
            ph = -np.unwrap(np.angle(tau))
            ax[1].plot(x, np.gradient(ph, x), label=f"LNS omega={r['omega']:g}")
            ax[1].plot(r["x_os"], r["alpha_os_x"].real, "ko", ms=3)
        ax[0].set_ylabel("|tau_w| (wall shear)")
        ax[1].set_ylabel("alpha_r (dots: OS)")
        ax[1].set_ylim(0, 0.4)
        ax[1].set_xlabel("x")
        ax[0].legend()
        figs["ts_waves"] = fig
    if "packet" in result:
        p = result["packet"]
        fig = _figure((7, 3))
        ax = fig.subplots()
        ax.plot(p["t"], p["s"] / abs(p["s"]).max(), label="s (x=200)")
        ax.plot(p["t"], p["far"] / abs(p["far"]).max(), label=f"x={p['x_far']:g}")
        ax.set_xlabel("t")
        ax.set_title(f"impulse wave packet, v_g = {p['packet_group_velocity']:.3f}")
        ax.legend()
        figs["wave_packet"] = fig
    if "reflection" in result:
        r = result["reflection"]
        fig = _figure((7, 3))
        ax = fig.subplots()
        for k, v in r.items():
            if k.startswith("reflection_local_"):
                ax.semilogy(r["x"], v, label=k)
        ax.set_xlim(0, 1000)
        ax.set_xlabel("x")
        ax.set_ylabel("|tau - tau_long| / |tau_long|")
        ax.legend()
        figs["fringe_reflection"] = fig
    if "eigen" in result:
        e = result["eigen"]["eigenvalues"]
        fig = _figure((6, 4))
        ax = fig.subplots()
        ax.plot(e.imag, e.real, "k.")
        ax.axhline(0, color="r", lw=0.5)
        ax.set_xlabel("Im lambda")
        ax.set_ylabel("Re lambda")
        ax.set_title(f"eigenvalues near i*omega (max Re = {result['eigen']['max_growth_rate']:.2e})")
        figs["eigenvalues"] = fig
    return figs
