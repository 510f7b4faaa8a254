"""The paper's figures of §4 (Figures 5-9, 11, 12); numerics never plot.

Each function takes arrays and returns a :class:`matplotlib.figure.Figure`.
"""

from __future__ import annotations

import numpy as np

from dynobs.data import SnapshotGrid
from dynobs.pod import local_energy

from ..describe import field_label
from . import new_figure


def fig5_pod_eigenvalues(eigenvalues: np.ndarray, energy_10: float, n: int = 100):
    """Fig. 5(a): the first POD eigenvalues, normalised by the first."""
    lam = np.clip(eigenvalues[:n], 1e-300, None)
    fig = new_figure((5, 3.5))
    ax = fig.subplots()
    ax.semilogy(np.arange(1, lam.size + 1), lam / lam[0], "k.-")
    ax.set_xlabel("mode i")
    ax.set_ylabel(r"$\lambda_i/\lambda_1$")
    ax.set_title(f"POD eigenvalues; first 10 modes: {100 * energy_10:.2f}% of the energy")
    return fig


def fig6_spectrum(s: np.ndarray, dt: float):
    """Fig. 6: power spectrum of the input sensor s and the Nyquist frequency of dt."""
    from scipy.signal import welch

    f, P = welch(s - s.mean(), fs=1.0 / dt, nperseg=min(1024, s.size))
    fig = new_figure((5, 3.5))
    ax = fig.subplots()
    ax.loglog(f[1:], P[1:], "k")
    ax.axvline(0.5 / dt, color="r", ls="--", label=f"Nyquist 1/(2Δt) = {0.5 / dt:.3g}")
    ax.set_xlabel("f")
    ax.set_ylabel("S(f)")
    ax.legend()
    return fig


def fig7_learning(t: np.ndarray, s: np.ndarray, Y: np.ndarray):
    """Fig. 7: learning data, s and the POD coefficients y_1, y_10."""
    rows = [("s", s), ("y_1", Y[0])] + ([("y_10", Y[9])] if Y.shape[0] >= 10 else [])
    fig = new_figure((8, 1.8 * len(rows)))
    axes = fig.subplots(len(rows), 1, sharex=True)
    for ax, (name, v) in zip(axes, rows):
        ax.plot(t, v, "k", lw=0.6)
        ax.set_ylabel(name)
    axes[-1].set_xlabel("t")
    return fig


def fig8_validation(t, s, E, E_est, Y, Y_est, cp, cp_est, window):
    """Fig. 8: validation; s, E and E~, y_1, y_10, the downstream sensor, true and estimated."""
    rows = [("s", s, None), ("E", E, E_est), ("y_1", Y[0], Y_est[0])]
    if Y.shape[0] >= 10:
        rows.append(("y_10", Y[9], Y_est[9]))
    rows.append(("c_p", cp, cp_est))
    fig = new_figure((8, 1.8 * len(rows)))
    axes = fig.subplots(len(rows), 1, sharex=True)
    for ax, (name, a, b) in zip(axes, rows):
        ax.plot(t, a, "k", lw=0.7, label="simulation")
        if b is not None:
            ax.plot(t, b, "r", lw=0.7, label="observer")
        ax.axvspan(window[0], window[1], color="0.92", zorder=-1)
        ax.set_ylabel(name)
    axes[1].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("t")
    return fig


def _as_field(grid: SnapshotGrid, v: np.ndarray, comp: int = 0) -> np.ndarray:
    return grid.to_fields(v)[comp]


def fig9_fields(grid: SnapshotGrid, times, true_fields, est_fields, y_max: float = 10.0):
    """Fig. 9: streamwise velocity (first component), simulated vs recovered from s (Eq. 4.2b).

    2-D fields: every panel on one colour scale, ±max|u| of the simulated fields
    over all instants, shown by one colour bar, so a weak estimate looks weak; the
    wall-normal direction is cut at ``y_max`` (where the TS waves are). 1-D fields:
    curves against x, simulation (black) and observer (red) on one axis per instant.
    """
    n = len(times)
    if len(grid.shape) == 1:
        fig = new_figure((8, 2.2 * n))
        axes = fig.subplots(n, 1, squeeze=False)
        x = grid.coords["x"]
        for i, tt in enumerate(times):
            ax = axes[i, 0]
            for c, name in enumerate(grid.components):
                ls, lw, lab = ("-", 1.0, field_label(name)) if c == 0 else (":", 0.6, field_label(name))
                ax.plot(x, grid.to_fields(true_fields[i])[c], "k", lw=lw, ls=ls, label=f"{lab}, simulation")
                ax.plot(x, grid.to_fields(est_fields[i])[c], "r", lw=lw, ls=ls, label=f"{lab}, observer")
            ax.set_title(f"t = {tt:g}: simulation (black), observer (red)", fontsize=10)
        axes[0, 0].legend(fontsize=7, ncol=2, loc="upper right")
        axes[-1, 0].set_xlabel("x")
        return fig
    fig = new_figure((11, 2.0 * n + 0.8))
    axes = fig.subplots(n, 2, squeeze=False, sharex=True, sharey=True)
    ycoord, xcoord = grid.coords["y"], grid.coords["x"]
    comp = grid.components[0]
    trues = [_as_field(grid, f) for f in true_fields]
    vmax = max(float(np.nanmax(np.abs(a))) for a in trues) or 1.0
    mesh = None
    for i, tt in enumerate(times):
        for j, (f, lab) in enumerate(((trues[i], "simulation"), (_as_field(grid, est_fields[i]), "observer"))):
            ax = axes[i, j]
            mesh = ax.pcolormesh(xcoord, ycoord, f, cmap="RdBu_r", vmin=-vmax, vmax=vmax, shading="auto")
            ax.set_ylim(0, min(ycoord.max(), y_max))
            ax.set_title(f"{comp} at t = {tt:g} ({lab})", fontsize=9)
        axes[i, 0].set_ylabel("y")
    for ax in axes[-1]:
        ax.set_xlabel("x")
    fig.colorbar(mesh, ax=axes, orientation="horizontal", fraction=0.06, pad=0.12 / n, aspect=50,
                 label=f"{comp} (one scale for all panels: ±{vmax:.3g})")
    return fig


def fig11_sensor_error(modes, err_lstsq, err_exact):
    """Fig. 11: relative error of s against C~ Y and C~_exact Y versus the number of modes."""
    fig = new_figure((5, 3.5))
    ax = fig.subplots()
    ax.semilogy(modes, err_lstsq, "k-", label=r"$\tilde C$ (least squares, 4.6)")
    if err_exact is not None:
        ax.semilogy(modes, err_exact, "k--", label=r"$\tilde C_{exact}$ (4.5)")
    ax.set_xlabel("number of POD modes")
    ax.set_ylabel(r"$\|s - \tilde C Y\| / \|s\|$")
    ax.legend()
    return fig


def fig12_mode_energy(grid, weights, modes, which, x_sensor, sensor: str = "sensor s"):
    """Fig. 12: local kinetic energy E_y(x) of selected modes with the sensor position marked (``sensor``: its words)."""
    which = [j for j in which if j <= modes.shape[1]]
    fig = new_figure((7, 1.8 * len(which)))
    axes = fig.subplots(len(which), 1, sharex=True, squeeze=False)
    x = grid.coords["x"]
    for ax, j in zip(axes[:, 0], which):
        ax.plot(x, local_energy(grid, weights, modes[:, j - 1]), "k")
        if x_sensor is not None:
            ax.axvline(x_sensor, color="r", ls="--", label=sensor)
        ax.set_ylabel(f"mode {j}", fontsize=9)
    if x_sensor is not None:
        axes[0, 0].legend(fontsize=8, loc="upper right")
    axes[0, 0].set_title("local energy of POD modes along x (energy integrated over the other directions)",
                         fontsize=9)
    axes[-1, 0].set_xlabel("x")
    return fig
