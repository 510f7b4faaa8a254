"""The stability task (§2.2 of [1]): neutral curve, critical Re, dispersion and group velocity.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import RunConfig
from ..paper import PAPER, STABILITY_KEYS
from ..stability.blasius import run_stability_analysis
from . import metrics

log = logging.getLogger(__name__)

PLANNED = False
METRICS = metrics.STABILITY


def check(cfg: RunConfig, plan: None = None) -> None:
    """``stability.*`` in range."""
    cfg.stability.validate()


@dataclass(frozen=True)
class StabilityResult:
    """The local stability analysis (:class:`dynobs.stability.blasius.StabilityAnalysis`) and its metrics."""

    analysis: Any
    metrics: dict


def run(cfg: RunConfig, plan: None = None) -> StabilityResult:
    """§2.2: neutral curve, critical Re, dispersion relation and group velocity (Figs 2-3)."""
    t0 = time.perf_counter()
    log.info("local Orr–Sommerfeld analysis at %d stations", cfg.stability.n_stations)
    res = run_stability_analysis(cfg.stability)
    m: dict[str, Any] = {
        "re_crit": res.re_crit,
        "alpha_crit": res.alpha_crit,
        "omega_crit_local": res.omega_crit,
        "omega_lo_inlet": res.omega_lo_inlet,
        "omega_hi_inlet": res.omega_hi_inlet,
        "omega_lo_outlet": res.omega_lo_outlet,
        "omega_hi_outlet": res.omega_hi_outlet,
        "group_velocity": res.group_velocity,
        "group_velocity_band_mean": res.group_velocity_band_mean,
        "omega_max_growth_middle": res.omega_max_growth_middle,
        "seconds_stability": time.perf_counter() - t0,
    }
    for k in STABILITY_KEYS:
        m[f"paper_{k}"] = PAPER[k].value
        m[f"rel_diff_{k}"] = (m[k] - PAPER[k].value) / PAPER[k].value
    log.info(
        "Re_crit = %.2f; inlet band %.4f-%.4f; outlet band %.4f-%.4f; v_g = %.3f",
        res.re_crit, res.omega_lo_inlet, res.omega_hi_inlet, res.omega_lo_outlet, res.omega_hi_outlet,
        res.group_velocity,
    )
    return StabilityResult(res, {k: float(v) if isinstance(v, (float, np.floating)) else v for k, v in m.items()})
