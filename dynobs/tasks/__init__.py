"""The tasks of [1], one module each, in one registry.

Every task module provides ``PLANNED`` (whether it runs on the observer's data and takes a
:class:`~dynobs.config.Plan`), ``METRICS`` (its :class:`~dynobs.tasks.metrics.MetricSpec`),
``check(cfg, plan)`` (the cross-checks of its configs, before any work; raises
``ValueError`` naming the key) and ``run(cfg, plan)`` (returns a frozen result with its
``metrics``). The entry (:mod:`dynobs.run`) dispatches once; the artefacts of each result
are written by :mod:`dynobs.tracking.artefacts`.

``observer``       §4: POD, identification, the observer on the testing run, the oracle
``stability``      §2.2: local Orr–Sommerfeld analysis (Figs 2-3)
``verify_solver``  §2: the Blasius solver against the theory
``compare``        §5: every estimator on one testing run
``control``        §6: the controlled observer, its LQR, the closed loop

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import importlib
from types import ModuleType

#: task name (``task=...``) -> module; imported on first use so that ``--help`` stays fast
TASKS: dict[str, str] = {
    "observer": "dynobs.tasks.observer",
    "stability": "dynobs.tasks.stability",
    "verify_solver": "dynobs.tasks.verify",
    "compare": "dynobs.tasks.compare",
    "control": "dynobs.tasks.control",
}


def get_task(name: str) -> ModuleType:
    """The task module ``name``; raises ``ValueError`` listing the valid names."""
    try:
        module = TASKS[name]
    except KeyError:
        raise ValueError(f"task={name!r} is not one of {list(TASKS)}") from None
    return importlib.import_module(module)


__all__ = ["TASKS", "get_task"]
