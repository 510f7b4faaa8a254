"""The figures of §5 of [1] (Figures 13, 14, 15) and of the studies past it; numerics never plot.

Each function takes arrays and returns a :class:`matplotlib.figure.Figure`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from dynobs.data import SnapshotGrid

from ..describe import field_label
from . import new_figure

TRUE = dict(color="k", lw=0.8, label="simulation")
#: line styles of the estimators, by kind (the identified observer red dashed, as in Figs 13-14)
STYLES = {"observer": dict(color="tab:red", ls="--", lw=0.9, zorder=3), "galerkin_kalman": dict(color="tab:blue", lw=0.9),
          "lse": dict(color="tab:blue", lw=0.9)}


#: an estimator whose |value| exceeds this many times the simulation's (and observer's) largest is clipped
CLIP_FACTOR = 3.0
KIND_WORDS = {"observer": "identified observer", "galerkin_kalman": "Galerkin–Kalman observer",
              "true_kalman": "Kalman filter of the true system", "lse": "LSE"}


def estimator_title(name: str, kind: str, layout: str, q: int | None = None) -> str:
    """An estimator in words: what it is, then its sensors (``layout``, already in words), then its name."""
    what = KIND_WORDS.get(kind, kind)
    if kind == "lse":
        what = "static LSE" if not q or q == 1 else f"time-delay LSE (q = {q})"
    return f"{what} from {layout} [{name}]"


def estimator_label(name: str, kind: str, layout: str, q: int | None = None) -> str:
    """A short legend entry for an estimator: what it is and, for an LSE, its layout."""
    if kind == "lse":
        what = "static LSE" if not q or q == 1 else f"time-delay LSE, q = {q}"
        return f"{what}, layout {layout}"
    return KIND_WORDS.get(kind, name)


def _clip_range(ax, truth: np.ndarray, series: list[tuple[str, np.ndarray]], ref: str | None) -> list[str]:
    """Fix the y range of ``ax`` to the simulation's (and ``ref``'s) if some series goes far beyond it;
    returns the names of the series clipped."""
    base = [np.asarray(truth, float)] + [np.asarray(v, float) for n, v in series if n == ref]
    big = max(float(np.nanmax(np.abs(b))) for b in base)
    wild = [n for n, v in series if np.nanmax(np.abs(np.asarray(v, float))) > CLIP_FACTOR * big]
    if wild:
        lo = min(float(np.nanmin(b)) for b in base)
        hi = max(float(np.nanmax(b)) for b in base)
        pad = 0.1 * (hi - lo)
        ax.set_ylim(lo - pad, hi + pad)
    return wild


def _series_rows(rows, t, estimates: Mapping[str, tuple[str, Mapping[str, np.ndarray]]], window, labels=None):
    fig = new_figure((8, 1.9 * len(rows)))
    axes = fig.subplots(len(rows), 1, sharex=True, squeeze=False)[:, 0]
    ref = next((n for n, (kind, _) in estimates.items() if kind == "observer"), None)
    notes = []
    for ax, (key, label, truth) in zip(axes, rows):
        ax.plot(t, truth, **TRUE)
        for name, (kind, series) in estimates.items():
            ax.plot(t, series[key], label=(labels or {}).get(name, name), **STYLES.get(kind, {}))
        wild = _clip_range(ax, truth, [(n, ser[key]) for n, (_, ser) in estimates.items()], ref)
        if wild:
            notes.append(f"{label}: {', '.join(wild)} clipped")
        ax.axvspan(window[0], window[1], color="0.93", zorder=-1)
        ax.set_ylabel(label)
    axes[0].legend(loc="upper right", fontsize=8)
    if notes:
        axes[0].set_title("y axes fixed to the simulation's range (start-up transients beyond it): "
                          + "; ".join(notes), fontsize=8)
    axes[-1].set_xlabel("t")
    return fig


def fig13_galerkin(t, truth: Mapping[str, np.ndarray], estimates, window, labels=None):
    """Fig. 13: y_e,1, y_e,10 and E from s, identified and Galerkin-Kalman observers (common basis);
    ``labels``: estimator -> legend entry."""
    rows = [("y1", "$y_1$", truth["y1"]), ("y10", "$y_{10}$", truth["y10"]), ("E", "E", truth["E"])]
    return _series_rows([r for r in rows if r[2] is not None], t, estimates, window, labels)


def fig13_impulse(n_lags_dt: float, responses: Mapping[str, tuple[str, np.ndarray]], labels=None):
    """Fig. 13 as in its caption: responses of y_e,1, y_e,10 and E = Y_e^T Y_e to a unit pulse of s."""
    fig = new_figure((8, 5.4))
    axes = fig.subplots(3, 1, sharex=True)
    for name, (kind, h) in responses.items():
        lag = n_lags_dt * np.arange(h.shape[1])
        st = STYLES.get(kind, {})
        axes[0].plot(lag, h[0], label=(labels or {}).get(name, name), **st)
        if h.shape[0] >= 10:
            axes[1].plot(lag, h[9], **st)
        axes[2].plot(lag, (h**2).sum(axis=0), **st)
    for ax, lab in zip(axes, ("$y_{e,1}$", "$y_{e,10}$", "E")):
        ax.set_ylabel(lab)
    obs = next((h for kind, h in responses.values() if kind == "observer"), None)
    clipped = []
    if obs is not None:  # fix each axis to the observer's range if another response dwarfs it
        rows = [obs[0], obs[9] if obs.shape[0] >= 10 else None, (obs**2).sum(axis=0)]
        for j, (ax, ref) in enumerate(zip(axes, rows)):
            if ref is None:
                continue
            others = [(n, h[0] if j == 0 else h[9] if j == 1 else (h**2).sum(axis=0)) for n, (_, h) in responses.items()
                      if j != 1 or h.shape[0] >= 10]
            clipped += _clip_range(ax, ref, others, None)
    axes[0].legend(fontsize=8)
    axes[0].set_title("response to a unit pulse of s at lag 0"
                      + (f"; y fixed to the observer's range ({', '.join(dict.fromkeys(clipped))} beyond it)"
                         if clipped else ""), fontsize=9)
    axes[-1].set_xlabel("lag (time units)")
    return fig


def fig14_lse(t, truth: Mapping[str, np.ndarray], estimates, window, labels=None):
    """Fig. 14: E, y_1, y_10, y_20 on the testing run: simulation, observer and LSE; ``labels`` as Fig. 13."""
    rows = [("E", "E", truth["E"]), ("y1", "$y_1$", truth["y1"]), ("y10", "$y_{10}$", truth["y10"]),
            ("y20", "$y_{20}$", truth["y20"])]
    return _series_rows([r for r in rows if r[2] is not None], t, estimates, window, labels)


def fig15_fields(grid: SnapshotGrid, t: float, fields: Mapping[str, np.ndarray], titles: Mapping[str, str]):
    """Fig. 15: the streamwise velocity at one instant from the simulation and each estimator, one colour scale."""
    u = {name: grid.to_fields(v)[0] for name, v in fields.items()}
    vmax = max(float(np.abs(f).max()) for f in u.values()) or 1.0
    label = field_label(grid.components[0])
    n = len(u)
    if len(grid.shape) == 1:
        fig = new_figure((8, 1.2 + 0.9 * n))
        axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
        sim = u.get("simulation")
        for ax, (name, f) in zip(axes, u.items()):
            if sim is not None and name != "simulation":
                ax.plot(grid.coords["x"], sim, color="0.7", lw=1.6, label="simulation")
            ax.plot(grid.coords["x"], f, "k" if name == "simulation" else "tab:red", lw=0.9,
                    label=None if name == "simulation" else "estimate")
            ax.set_ylim(-1.1 * vmax, 1.1 * vmax)
            ax.set_ylabel(label, fontsize=8)
            ax.set_title(titles.get(name, name), fontsize=8)
        if n > 1:
            axes[1].legend(loc="upper right", fontsize=7)
        axes[-1].set_xlabel("x")
        fig.suptitle(f"{label} at t = {t:g}, one axis range for all panels", fontsize=9)
        return fig
    x, y = grid.coords["x"], grid.coords["y"]
    cols = 2
    rows = -(-n // cols)
    fig = new_figure((12, 1.9 * rows + 0.6))
    axes = fig.subplots(rows, cols, squeeze=False)
    im = None
    for i, ax in enumerate(axes.ravel()):
        if i >= n:
            ax.set_visible(False)
            continue
        name, f = list(u.items())[i]
        im = ax.pcolormesh(x, y, f, cmap="RdBu_r", vmin=-vmax, vmax=vmax, shading="auto")
        ax.set_ylim(0, min(float(y.max()), 10.0))
        ax.set_title(titles.get(name, name), fontsize=8)
        ax.set_ylabel("y", fontsize=8)
        if i >= n - cols:
            ax.set_xlabel("x", fontsize=8)
    fig.colorbar(im, ax=axes, shrink=0.6, label=f"{label} at t = {t:g} (one scale: ±{vmax:.3g})")
    return fig


def fig_galerkin_study(rows: Sequence[Mapping]):
    """§3.3: the Galerkin model's stability and FIT_E against k, the snapshot interval and the length."""
    fig = new_figure((12, 3.6))
    axes = fig.subplots(1, 3)
    for ax, (study, key, label) in zip(axes, (("k", "k", "k (POD modes)"), ("stride", "impulse_dt", "Δt of the snapshots"),
                                              ("length", "impulse_length", "length of the impulse response"))):
        pts = [r for r in rows if r["study"] == study and "stability" in r]
        if not pts:
            ax.set_visible(False)
            continue
        xv = np.array([r[key] for r in pts], float)
        fit = np.clip(np.array([r.get("fit_energy", np.nan) for r in pts], float), -50, 100)
        stable = np.array([r["stability"] == "stable" for r in pts])
        ax.plot(xv, fit, "k.-")
        ax.plot(xv[~stable], np.nan_to_num(fit[~stable], nan=-50.0), "rx", ms=9, label="A'_w not stable")
        failed = np.isnan(fit)
        if failed.any():
            ax.plot(xv[failed], np.full(failed.sum(), -50.0), "ko", mfc="none", ms=9, label="no Kalman filter")
        ax.set_xlabel(label)
        ax.set_ylabel("FIT_E (%) (clipped at -50)")
        ax.set_ylim(-55, 102)
        if (~stable).any() or failed.any():
            ax.legend(fontsize=8)
    fig.suptitle("Galerkin-Kalman observer: FIT_E and stability of the model A'_w")
    return fig


def fig_q_study(rows: Sequence[Mapping], lines: Mapping[str, float]):
    """FIT_E of the time-delay LSE against q, per layout, with other estimators' FIT_E as horizontal lines.

    The first line (the identified observer) is drawn wide and solid under the others, so
    that an estimator with the same FIT (the true Kalman filter) does not hide it; a q whose
    fit failed is a red cross at the bottom edge, a FIT below -50 an arrow there with its value.
    """
    fig = new_figure((6.5, 4))
    ax = fig.subplots()
    for j, ((name, fit), color) in enumerate(zip(lines.items(), ("tab:red", "tab:green", "tab:purple", "tab:gray"))):
        if np.isfinite(fit):
            ax.axhline(fit, color=color, ls="-" if j == 0 else (0, (4, 3)), lw=3.0 if j == 0 else 1.2,
                       alpha=0.6 if j == 0 else 1.0, zorder=1 if j == 0 else 2, label=f"{name}: {fit:.2f}")
    for layout in dict.fromkeys(r["layout"] for r in rows):
        pts = [r for r in rows if r["layout"] == layout and np.isfinite(r.get("fit_energy", np.nan))]
        bad = [r for r in rows if r["layout"] == layout and not np.isfinite(r.get("fit_energy", np.nan))]
        if pts:
            qv = np.array([r["q"] for r in pts], float)
            fit = np.array([r["fit_energy"] for r in pts], float)
            line, = ax.semilogx(qv, np.clip(fit, -50, 100), "o-", zorder=3, label=f"time-delay LSE, layout {layout}")
            for qq, f in zip(qv, fit):
                if f < -50:
                    ax.annotate(f"{f:.0f}", xy=(qq, -52), xytext=(qq, -35), ha="center", fontsize=7,
                                color=line.get_color(), arrowprops=dict(arrowstyle="->", color=line.get_color()))
        if bad:
            ax.semilogx([r["q"] for r in bad], [-52] * len(bad), "x", color="tab:red", ms=9, zorder=4,
                        label=f"layout {layout}: fit failed")
    ax.set_xlabel("q (samples per sensor)")
    ax.set_ylabel("FIT_E (%) (axis from -55)")
    ax.set_ylim(-55, 102)
    ax.legend(fontsize=8)
    return fig


def fig_lse_sweep(summary, key_layout: str, key_q: str):
    """FIT_E (mean over the jobs of a point) of the LSE sweep against q, one line per layout."""
    fig = new_figure((6.5, 4))
    ax = fig.subplots()
    for layout, g in summary.groupby(key_layout, sort=False):
        g = g.sort_values(key_q)
        ax.semilogx(g[key_q], np.clip(g["fit_energy_mean"], -50, 100), "o-", label=f"layout {layout}")
    ax.set_xlabel("q (samples per sensor)")
    ax.set_ylabel("FIT_E (%) (clipped at -50)")
    ax.set_ylim(-55, 102)
    ax.legend(fontsize=8)
    return fig
