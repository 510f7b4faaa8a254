"""§5 of [1]: the identified observer against its rivals, on the same data and POD basis.

``config``      ``compare.*``: the estimators (kind, sensor layout, delays) and the studies
``claims``      the statements of §5 checked against the numbers

The task (one comparison table, the Galerkin and q studies) is :mod:`dynobs.tasks.compare`;
its estimators (the identified observer from one or several sensors, the Galerkin-Kalman
observer, LSE, the true Kalman filter) are :mod:`dynobs.tasks.estimators`.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).

Only the configs are imported here (:mod:`dynobs.config` composes them).
"""

from .config import KINDS, CompareConfig, EstimatorConfig, QStudyConfig

__all__ = ["KINDS", "CompareConfig", "EstimatorConfig", "QStudyConfig"]
