"""The solver verification task (§2 of [1]): the Blasius solver against local stability theory.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import RunConfig
from ..stability.verify import metrics as verify_metrics
from ..stability.verify import run_verification
from . import metrics

log = logging.getLogger(__name__)

PLANNED = False
METRICS = metrics.VERIFY


def check(cfg: RunConfig, plan: None = None) -> None:
    """``verify.*`` in range."""
    cfg.verify.validate()


@dataclass(frozen=True)
class VerifyResult:
    """The solver verification (:func:`dynobs.stability.verify.run_verification`) and its metrics."""

    result: dict
    metrics: dict


def run(cfg: RunConfig, plan: None = None) -> VerifyResult:
    """§2: the Blasius solver against local stability theory on ``verify.grid``."""
    v = cfg.verify
    log.info("verifying the Blasius solver on the %s grid (skip: %s)", v.grid, list(v.skip))
    res = run_verification(v.grid, frequencies=tuple(v.frequencies), cache_dir=Path(cfg.data.cache_dir) / "impulse",
                           progress=cfg.progress, skip=tuple(v.skip))
    m = verify_metrics(res)
    m.update({f"seconds_{k}": float(t) for k, t in res.get("timing", {}).items()})
    m["unknowns"] = int(res["unknowns"])
    return VerifyResult(res, {k: float(x) if isinstance(x, (np.floating, float)) else x for k, x in m.items()})
