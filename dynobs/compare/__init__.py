"""§5 of [1]: the identified observer against its rivals, on the same data and POD basis.

``config``      ``compare.*``: the estimators (kind, sensor layout, delays) and the studies
``estimators``  the identified observer (one or several sensors), the Galerkin-Kalman
                observer (§3, :mod:`dynobs.galerkin`), LSE (§5.2, :mod:`dynobs.lse`)
``task``        :func:`run_compare_task`: one comparison table, the Galerkin and q studies
``claims``      the statements of §5 checked against the numbers

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).

Only the configs are imported here (:mod:`dynobs.config` composes them); the task is
``dynobs.compare.task.run_compare_task``.
"""

from .config import KINDS, CompareConfig, EstimatorConfig, QStudyConfig, available_signals, check_compare

__all__ = ["KINDS", "CompareConfig", "EstimatorConfig", "QStudyConfig", "available_signals", "check_compare"]
