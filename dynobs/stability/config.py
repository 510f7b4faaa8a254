"""Schemas of the stability and solver-verification tasks (``stability.*``, ``verify.*``).

Plain dataclasses, so that the run schema (:mod:`dynobs.config`) registers them
without importing the numerics.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

from dynobs.checks import require_finite


def check_positive(name: str, value: float) -> None:
    if not (isinstance(value, numbers.Real) and math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be positive and finite; received {name}={value}")


def check_n_cheb(n_cheb: int, key: str = "n_cheb") -> None:
    """Raise ``ValueError`` unless ``n_cheb`` is an integer in [8, 400]."""
    if not (isinstance(n_cheb, numbers.Integral) and 8 <= n_cheb <= 400):
        raise ValueError(f"{key} must be an integer in [8, 400]; received {key}={n_cheb!r}")


@dataclass
class StabilityConfig:
    """Parameters of the local stability analysis of section 2.2 of [1].

    Attributes
    ----------
    re_inlet : float
        Re_{delta_0*} at the inlet x = 0.
    x_max : float
        Outlet position (inlet units); the neutral curve is computed on [0, x_max].
    n_stations : int
        Number of equispaced x-stations of the neutral curve (figure 2).
    dispersion_x : tuple of float
        Stations of the dispersion relation (figure 3): inlet, middle, outlet.
    dispersion_omega_inlet : tuple of float
        (min, max) frequency range of the dispersion curves, inlet units.
    n_dispersion : int
        Frequencies per dispersion curve.
    band_average_x : tuple of float
        x-range over which the group velocity is averaged across the unstable band.
    n_cheb : int
        Chebyshev degree of the wall-normal discretisation.
    y_max, y_half : float
        Domain truncation and mapping parameter, local displacement thicknesses.
    f_scan : tuple of float
        (min, max) of F = omega_local / Re_{delta*} = omega_inlet / re_inlet scanned to
        bracket the neutral frequencies (F is the physical frequency).
    n_scan : int
        Points of that bracketing scan (the neutral points themselves come from Brent's
        method to 1e-12).
    re_crit_bracket : tuple of float
        Bracket of the critical Reynolds number.
    omega_crit_bounds : tuple of float
        Frequency interval (local units) searched for the maximum growth near Re_crit.
    """

    re_inlet: float = 1000.0
    x_max: float = 1000.0
    n_stations: int = 31
    dispersion_x: tuple[float, ...] = (0.0, 500.0, 1000.0)
    dispersion_omega_inlet: tuple[float, float] = (0.01, 0.16)
    n_dispersion: int = 61
    band_average_x: tuple[float, float] = (200.0, 800.0)
    n_cheb: int = 80
    y_max: float = 60.0
    y_half: float = 3.0
    f_scan: tuple[float, float] = (1.0e-5, 1.6e-4)
    n_scan: int = 24
    re_crit_bracket: tuple[float, float] = (400.0, 700.0)
    omega_crit_bounds: tuple[float, float] = (0.07, 0.15)

    def validate(self) -> None:
        """Raise ``ValueError`` naming the ``stability.*`` key of an invalid value."""
        require_finite(self, "stability")
        check_positive("stability.re_inlet", self.re_inlet)
        check_positive("stability.x_max", self.x_max)
        check_n_cheb(self.n_cheb, "stability.n_cheb")
        if self.n_stations < 2:
            raise ValueError(f"stability.n_stations must be >= 2; received {self.n_stations}")
        if self.n_scan < 6 or self.n_dispersion < 2:
            raise ValueError("stability.n_scan must be >= 6 and stability.n_dispersion >= 2; "
                             f"received n_scan={self.n_scan}, n_dispersion={self.n_dispersion}")
        for key in ("dispersion_omega_inlet", "band_average_x", "f_scan", "re_crit_bracket",
                    "omega_crit_bounds"):
            lo, hi = getattr(self, key)
            if not 0.0 <= lo < hi:
                raise ValueError(f"stability.{key} must be an increasing pair (lo, hi) with lo >= 0; "
                                 f"received {(lo, hi)}")
        for x in self.dispersion_x:
            if not 0.0 <= x <= self.x_max:
                raise ValueError(f"stability.dispersion_x entries must lie in [0, x_max={self.x_max}]; "
                                 f"received {x}")
        if not (self.y_max > 0.0 and 0.0 < self.y_half < 0.5 * self.y_max):
            raise ValueError("stability.y_half must lie in (0, y_max/2); "
                             f"received y_max={self.y_max}, y_half={self.y_half}")


VERIFY_PARTS = ("ts", "packet", "reflection", "grid", "eigen")


@dataclass
class VerifyConfig:
    """``verify.*``: the verification of the Blasius solver against stability theory.

    Attributes
    ----------
    grid : str
        Preset verified; its next finer preset is the grid-convergence reference.
    frequencies : list of float
        Forcing frequencies of the TS-wave comparison (inlet units).
    skip : list of str
        Parts left out, any of ``ts``, ``packet``, ``reflection``, ``grid``, ``eigen``.
    """

    grid: str = "quick"
    frequencies: list[float] = field(default_factory=lambda: [0.05, 0.04, 0.065])
    skip: list[str] = field(default_factory=list)

    def validate(self) -> None:
        """Raise ``ValueError`` naming the ``verify.*`` key of an invalid value."""
        require_finite(self, "verify")
        from dynobs.solver.blasius.config import GRID_PRESETS

        if self.grid not in GRID_PRESETS:
            raise ValueError(f"verify.grid={self.grid!r} is not one of {sorted(GRID_PRESETS)}")
        bad = [s for s in self.skip if s not in VERIFY_PARTS]
        if bad:
            raise ValueError(f"verify.skip={list(self.skip)} contains {bad}; allowed: {list(VERIFY_PARTS)}")
        for f in self.frequencies:
            if not (math.isfinite(f) and f > 0):
                raise ValueError(f"verify.frequencies={list(self.frequencies)} must be positive and finite")
