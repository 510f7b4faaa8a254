"""What a run will cost, checked before any work: the largest arrays and the length of the runs.

:func:`check_cost` estimates, from the config alone (no system is built), the memory of
the largest arrays a run makes and the number of samples the solver must produce, and
refuses in one line naming the key and the size when they exceed ``limits.*``
(:class:`LimitsConfig`; by default a share of this machine's memory):

* the POD's snapshot Gram matrix X^T W X, ``pod.n_snap_pod``^2 doubles (method of snapshots, §4.1);
* the LSE's regressors of §5.2, ``q`` x (sensors) x (learning samples) doubles, per LSE estimator;
* the samples of the learning and testing runs, ``data.*_duration / solver.dt``, each a
  solver step and a snapshot (finite and at most ``limits.max_samples``);
* the stability task's local problems, ``stability.n_stations`` (at most ``limits.max_stations``);
* the control weight ``control.weight`` (l), whose square enters the Riccati equation of
  §6, at most :data:`MAX_CONTROL_WEIGHT`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

from .lse import layout_signals

GIB = 2.0**30
#: largest l (control.weight): l**2 must be far from overflow in the Riccati equation of §6
MAX_CONTROL_WEIGHT = 1e12


def machine_memory_gib() -> float | None:
    """This machine's physical memory (GiB), or None if unknown."""
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") / GIB
    except (ValueError, OSError, AttributeError):
        return None


@dataclass
class LimitsConfig:
    """``limits.*``: what a run may ask for; refused before any work beyond it.

    Attributes
    ----------
    memory_gib : float or None
        Largest single array (GiB); None: half of this machine's physical memory.
    max_samples : int
        Samples of one learning or testing run (data.*_duration / solver.dt).
    max_stations : int
        Local stability problems (stability.n_stations).
    """

    memory_gib: float | None = None  #: largest single array (GiB); null: half the machine's memory
    max_samples: int = 20_000_000  #: samples of one run (data.*_duration / solver.dt)
    max_stations: int = 5000  #: local stability problems (stability.n_stations)

    def memory_limit_gib(self) -> float:
        if self.memory_gib is not None:
            if not (math.isfinite(self.memory_gib) and self.memory_gib > 0):
                raise ValueError(f"limits.memory_gib={self.memory_gib} must be a positive size in GiB (or null)")
            return float(self.memory_gib)
        mem = machine_memory_gib()
        return 0.5 * mem if mem else 64.0


def _samples(duration: float, dt: float, key: str, limits: LimitsConfig) -> int:
    n = duration / dt if dt > 0 else math.inf
    if not math.isfinite(n) or n > limits.max_samples:
        raise ValueError(f"{key}={duration:g} with solver.dt={dt:g} is {n:.3g} samples, more than "
                         f"limits.max_samples={limits.max_samples}; shorten {key}, raise solver.dt or "
                         "raise limits.max_samples")
    return int(n)


def _array(name: str, n_bytes: float, key: str, limit_gib: float) -> None:
    if n_bytes / GIB > limit_gib:
        raise ValueError(f"{key}: {name} would take {n_bytes / GIB:.1f} GiB, more than the {limit_gib:.1f} GiB "
                         f"allowed (limits.memory_gib); lower {key} or raise limits.memory_gib")


def check_cost(cfg: Any) -> None:
    """Raise ``ValueError`` naming the key and the size of the first thing a run cannot afford."""
    limits: LimitsConfig = getattr(cfg, "limits", None) or LimitsConfig()
    limit = limits.memory_limit_gib()
    task = cfg.task
    if task == "stability":
        if cfg.stability.n_stations > limits.max_stations:
            raise ValueError(f"stability.n_stations={cfg.stability.n_stations} exceeds limits.max_stations="
                             f"{limits.max_stations}; lower it or raise limits.max_stations")
        return
    if task not in ("observer", "control", "compare"):
        return
    dt = float(cfg.solver.dt)
    n_learn = _samples(cfg.data.learn_duration, dt, "data.learn_duration", limits)
    _samples(cfg.data.test_duration, dt, "data.test_duration", limits)
    _array("the POD Gram matrix (pod.n_snap_pod^2 doubles)", 8.0 * cfg.pod.n_snap_pod ** 2, "pod.n_snap_pod",
           limit)
    if task == "control" and cfg.control.weight > MAX_CONTROL_WEIGHT:
        raise ValueError(f"control.weight={cfg.control.weight:g} (l) exceeds {MAX_CONTROL_WEIGHT:g}: l^2 enters "
                         "the Riccati equation of §6; choose l in (0, 1e12]")
    if task == "compare":
        for name, est in cfg.compare.estimators.items():
            if est.kind != "lse":
                continue
            n_sensors = len(layout_signals(est.layout, est.sensors, key=f"compare.estimators.{name}.layout"))
            _array(f"the LSE regressors of {name} (q x sensors x learning samples doubles)",
                   8.0 * est.q * n_sensors * n_learn, f"compare.estimators.{name}.q", limit)
