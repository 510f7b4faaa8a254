"""``compare.*``: which estimators run on the same data and POD basis (§5 of [1]).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..lse import LAYOUTS, layout_signals

#: estimator kinds: the identified observer (§4), the Galerkin-Kalman observer (§3, §5.1), LSE (§5.2),
#: and the Kalman filter of the true system where the solver provides it (an oracle)
KINDS = ("observer", "galerkin_kalman", "lse", "true_kalman")
LEARN = ("section", "run")


@dataclass
class EstimatorConfig:
    """One estimator of the comparison (``compare.estimators.<name>.*``).

    Attributes
    ----------
    kind : str
        ``observer`` (identified, §4; several sensors give a multi-input identification),
        ``galerkin_kalman`` (§3, settings in ``galerkin.*``) or ``lse`` (§5.2).
    layout : str
        The sensors: a name of :data:`dynobs.lse.LAYOUTS` (Figure 15: ``c``, ``d``, ``e``,
        ``f_caption``, ``f_text``; ``s``; ``three``) or ``custom``. ``galerkin_kalman`` and
        ``true_kalman`` use s.
    sensors : list of str
        Signal names for ``layout=custom``.
    q : int
        LSE: samples per sensor (1 = the static LSE of Eq. 5.1).
    first_lag : int
        LSE: 0 = S(n) estimates Y(n) (Eq. 5.1); 1 = strictly causal, as the observer.
    n_modes : int or None
        LSE: POD modes estimated (20 in [1]); None = ``pod.k``.
    learn : str
        LSE: ``section`` (the observer's learning section) or ``run`` (the learning run from ``ident.t0``).
    ridge : float
        LSE: relative Tikhonov regularisation (0 = least squares).
    """

    kind: str = "lse"
    layout: str = "s"
    sensors: list[str] = field(default_factory=list)
    q: int = 1
    first_lag: int = 0
    n_modes: int | None = 20
    learn: str = "section"
    ridge: float = 0.0

    def validate(self, key: str, k: int) -> None:
        """Raise ``ValueError`` naming ``key`` (``compare.estimators.<name>``); ``k`` = pod.k."""
        if self.kind not in KINDS:
            raise ValueError(f"{key}.kind={self.kind!r} is not one of {list(KINDS)}")
        layout_signals(self.layout, self.sensors, key=f"{key}.layout")
        if self.kind in ("galerkin_kalman", "true_kalman") and self.layout != "s":
            raise ValueError(f"{key}.layout={self.layout!r}: kind={self.kind} uses the sensor s; set layout=s")
        if self.q < 1:
            raise ValueError(f"{key}.q={self.q} must be >= 1 (samples per sensor)")
        if self.first_lag not in (0, 1):
            raise ValueError(f"{key}.first_lag={self.first_lag} must be 0 (Eq. 5.1) or 1 (strictly causal)")
        if self.kind == "lse" and self.n_modes is not None and not 1 <= self.n_modes <= k:
            raise ValueError(f"{key}.n_modes={self.n_modes} must lie in [1, pod.k={k}] (or null: pod.k)")
        if self.learn not in LEARN:
            raise ValueError(f"{key}.learn={self.learn!r} is not one of {list(LEARN)}")
        if not (math.isfinite(self.ridge) and self.ridge >= 0):
            raise ValueError(f"{key}.ridge={self.ridge} must be >= 0")


@dataclass
class QStudyConfig:
    """``compare.q_study.*``: FIT of the time-delay LSE against the number of delays q.

    Each layout is fitted for each q (``first_lag``, ``n_modes``, ``learn`` as in
    :class:`EstimatorConfig`); empty lists switch the study off.
    """

    layouts: list[str] = field(default_factory=list)
    q: list[int] = field(default_factory=list)
    first_lag: int = 1
    n_modes: int | None = None
    learn: str = "run"
    ridge: float = 0.0

    def estimator(self, layout: str, q: int) -> EstimatorConfig:
        return EstimatorConfig(kind="lse", layout=layout, q=int(q), first_lag=self.first_lag,
                               n_modes=self.n_modes, learn=self.learn, ridge=self.ridge)


@dataclass
class CompareConfig:
    """``compare.*``: the estimators of §5 on one testing run and one POD basis.

    Attributes
    ----------
    estimators : dict name -> EstimatorConfig
        Filled from ``conf/estimator/<name>.yaml``, chosen by an experiment
        (``experiment=compare_estimators``) or on the command line
        (``task=compare +estimator=[observer,lse_d]``); a new estimator is a new file there
        (OmegaConf cannot add a typed dict entry from a command-line override).
    primary : str or None
        Estimator whose FITs are also reported as the run's ``fit_energy``, ``fit_y1``, ...;
        None = the first one.
    field_at : list of float
        Times of the testing run where the estimated fields are compared (Fig. 15: t = 8000).
    q_study : QStudyConfig
    """

    estimators: dict[str, EstimatorConfig] = field(default_factory=dict)
    primary: str | None = None
    field_at: list[float] = field(default_factory=lambda: [8000.0])
    q_study: QStudyConfig = field(default_factory=QStudyConfig)


__all__ = ["KINDS", "LAYOUTS", "EstimatorConfig", "QStudyConfig", "CompareConfig"]
