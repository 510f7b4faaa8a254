"""Sweep figures: Figure 10 of [1] (validation FIT against N_snap or k, mean ± std)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from . import new_figure

LABELS = {"ident.n_snap": r"$N_{snap}$", "pod.k": "k (POD modes)", "solver.sensor_noise": "G / var(s)"}


#: the lowest FIT shown; a point below it is drawn as an arrow at the bottom edge, with its value
Y_FLOOR = -50.0


def plot_fig10(summary: pd.DataFrame, key: str, metric: str = "fit_energy", *, fixed: dict | None = None):
    """Figure 10: mean (black) and standard deviation (bars) of the validation FIT over sections.

    The y axis starts at most at :data:`Y_FLOOR`; a mean below it is drawn as a red arrow
    at the bottom edge with its value, a point whose every job failed as a cross there.
    ``fixed`` (config key -> value, e.g. ``{"pod.k": 90}``) is stated in the title.
    """
    fig = new_figure((5.5, 3.8))
    ax = fig.subplots()
    s = summary.sort_values(key)
    x = pd.to_numeric(s[key])
    mean, std = s[f"{metric}_mean"], s[f"{metric}_std"].fillna(0)
    ax.errorbar(x, mean, yerr=s[f"{metric}_std"], fmt="ko-", ecolor="tab:blue",
                elinewidth=2, capsize=4, label="observer")
    if f"{metric}_oracle_mean" in s and s[f"{metric}_oracle_mean"].notna().any():  # the Wiener oracle beside it
        role = "bound" if metric == "fit_mse" else "reference"  # it bounds the mean-square FIT, not FIT_E
        ax.errorbar(x, s[f"{metric}_oracle_mean"], yerr=s[f"{metric}_oracle_std"], fmt="s--", color="tab:orange",
                    capsize=3, label=f"Wiener predictor ({role})")
        ax.legend(loc="best")  # the noise panel falls to the right, Figure 10 rises
    lo = np.nanmin(mean - std) if mean.notna().any() else 0.0
    y0 = max(lo - 5, Y_FLOOR)
    ax.set_ylim(y0, 100)
    for xv, m in zip(x, mean):
        if np.isfinite(m) and m < y0:
            ax.annotate(f"{m:.3g}", xy=(xv, y0), xytext=(xv, y0 + 0.12 * (100 - y0)), color="tab:red", fontsize=8,
                        ha="center", arrowprops=dict(arrowstyle="->", color="tab:red"))
        elif not np.isfinite(m):
            ax.plot([xv], [y0], "x", color="tab:red", ms=9, clip_on=False)
    for _, r in s[(s["n_failed"] > 0) | (s["n_diverged"] > 0)].iterrows():
        note = ", ".join(f"{int(r[c])} {c[2:]}" for c in ("n_failed", "n_diverged") if r[c] > 0)
        ax.annotate(note, (float(r[key]), y0 + 0.3 * (100 - y0)), color="r", fontsize=8, rotation=90)
    ax.set_xlabel(LABELS.get(key, key))
    ax.set_ylabel("FIT of the energy (%)")
    at = ", ".join(f"{LABELS.get(k, k)} = {v:g}" if isinstance(v, (int, float)) else f"{LABELS.get(k, k)} = {v}"
                   for k, v in (fixed or {}).items())
    ax.set_title(f"mean ± std over {int(s['n_jobs'].max())} learning sections" + (f"; {at}" if at else ""),
                 fontsize=10)
    ax.grid(alpha=0.3)
    return fig
