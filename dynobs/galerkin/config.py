"""``galerkin.*``: the settings of the Galerkin-Kalman observer of §3 of [1] (a light module: no numerics).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

#: how the Riccati equation of the Kalman filter is solved: SciPy's DARE or python-control's dlqe
RICCATI = ("scipy", "control")


@dataclass
class GalerkinConfig:
    """``galerkin.*``: the Galerkin-Kalman observer of §3 (Figure 13).

    Attributes
    ----------
    k : int or None
        POD modes of the model; None = ``pod.k``.
    impulse_stride : int
        Interval between the impulse-response snapshots used by the POD, in samples
        of ``solver.dt`` (1 = every sample).
    impulse_length : float or None
        Time span of the impulse response used by the POD; None = all that is stored.
    G : float or None
        Sensor-noise variance assumed by the filter; None = the simulation's (``solver.sensor_noise`` times var(s))
        (0 is regularised, see :func:`dynobs.kalman.kalman_predictor`).
    riccati : str
        ``scipy`` (:func:`scipy.linalg.solve_discrete_are`) or ``control`` (``control.dlqe``).
    k_study : list of int
        Stability and FIT of the model for each k (§3.3).
    stride_study, length_study : list
        FIT against the sampling of the impulse response (interval, length), at ``k``.
    """

    k: int | None = None
    impulse_stride: int = 1
    impulse_length: float | None = None
    G: float | None = None
    riccati: str = "scipy"
    k_study: list[int] = field(default_factory=list)
    stride_study: list[int] = field(default_factory=list)
    length_study: list[float] = field(default_factory=list)

    def validate(self) -> None:
        """Raise ``ValueError`` naming the ``galerkin.*`` key of an invalid value."""
        if self.k is not None and self.k < 1:
            raise ValueError(f"galerkin.k={self.k} must be >= 1 (or null for pod.k)")
        if self.impulse_stride < 1:
            raise ValueError(f"galerkin.impulse_stride={self.impulse_stride} must be >= 1 sample")
        if self.impulse_length is not None and not (math.isfinite(self.impulse_length) and self.impulse_length > 0):
            raise ValueError(f"galerkin.impulse_length={self.impulse_length} must be > 0 (or null: all)")
        if self.G is not None and not (math.isfinite(self.G) and self.G >= 0):
            raise ValueError(f"galerkin.G={self.G} is a variance and must be >= 0 (or null: the simulation's)")
        if self.riccati not in RICCATI:
            raise ValueError(f"galerkin.riccati={self.riccati!r} is not one of {list(RICCATI)}")
        if any(k < 1 for k in self.k_study):
            raise ValueError(f"galerkin.k_study={list(self.k_study)} must hold integers >= 1")
        if any(s < 1 for s in self.stride_study):
            raise ValueError(f"galerkin.stride_study={list(self.stride_study)} must hold integers >= 1")
        if any(not (math.isfinite(t) and t > 0) for t in self.length_study):
            raise ValueError(f"galerkin.length_study={list(self.length_study)} must hold times > 0")
