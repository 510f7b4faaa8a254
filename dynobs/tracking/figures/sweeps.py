"""Sweep figures: Figure 10 of [1] (validation FIT against N_snap or k, mean ± std)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from . import new_figure

LABELS = {"ident.n_snap": r"$N_{snap}$", "pod.k": "k (POD modes)", "solver.sensor_noise": "G / var(s)"}


def plot_fig10(summary: pd.DataFrame, key: str, metric: str = "fit_energy"):
    """Figure 10: mean (black) and standard deviation (bars) of the validation FIT over sections."""
    fig = new_figure((5.5, 3.8))
    ax = fig.subplots()
    s = summary.sort_values(key)
    x = pd.to_numeric(s[key])
    ax.errorbar(x, s[f"{metric}_mean"], yerr=s[f"{metric}_std"], fmt="ko-", ecolor="tab:blue",
                elinewidth=2, capsize=4, label="observer")
    if f"{metric}_oracle_mean" in s and s[f"{metric}_oracle_mean"].notna().any():  # the Wiener oracle beside it
        ax.errorbar(x, s[f"{metric}_oracle_mean"], yerr=s[f"{metric}_oracle_std"], fmt="s--", color="tab:orange",
                    capsize=3, label="Wiener oracle")
        ax.legend(loc="lower right")
    lo = np.nanmin(s[f"{metric}_mean"] - s[f"{metric}_std"].fillna(0))
    ax.set_ylim(max(lo - 5, -50), 100)
    for _, r in s[(s["n_failed"] > 0) | (s["n_diverged"] > 0)].iterrows():
        note = ", ".join(f"{int(r[c])} {c[2:]}" for c in ("n_failed", "n_diverged") if r[c] > 0)
        ax.annotate(note, (float(r[key]), ax.get_ylim()[0]), color="r", fontsize=8, rotation=90)
    ax.set_xlabel(LABELS.get(key, key))
    ax.set_ylabel("FIT of the energy (%)")
    ax.set_title(f"mean ± std over {int(s['n_jobs'].max())} learning sections")
    ax.grid(alpha=0.3)
    return fig
