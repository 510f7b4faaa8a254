"""Validation of an estimator on the testing run (§4.5–4.6 of [1]).

The energy E(t) = <u_snap, u_snap> ~ Y^T Y, the FIT (4.9) of the energy and of
single outputs over a window, the length of the observer's transient, and the
observability diagnostics of Figures 11 and 12.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .checks import require_finite
from .observer import Observer, c_least_squares


@dataclass
class ValidationConfig:
    """``validation.*``: the testing run (§4.5)."""

    t_start: float = 2000.0  #: the observer starts from Y_e = 0 here
    window: list[float] = field(default_factory=lambda: [4000.0, 10000.0])  #: FIT (Eq. 4.9) window
    fields_at: list[float] = field(default_factory=lambda: [3000.0, 4000.0])  #: reconstructed fields
    transient_window: float = 250.0  #: moving-average length for the transient estimate

    def validate(self, t_end: float) -> None:
        """Raise ``ValueError`` naming the ``validation.*`` key; ``t_end`` ends the testing run."""
        require_finite(self, "validation")
        if not math.isfinite(self.t_start) or self.t_start < 0:
            raise ValueError(f"validation.t_start={self.t_start} must be a finite time >= 0")
        lo, hi = (list(self.window) + [None, None])[:2]
        if len(self.window) != 2 or not all(math.isfinite(v) for v in self.window) or \
                not (self.t_start <= lo < hi <= t_end):
            raise ValueError(
                f"validation.window={list(self.window)} must satisfy validation.t_start={self.t_start:g} "
                f"<= lo < hi <= {t_end:g} (end of the testing run; raise data.test_duration)"
            )
        for tf in self.fields_at:
            if not (math.isfinite(tf) and 0 <= tf <= t_end):
                raise ValueError(f"validation.fields_at contains {tf:g}, outside the testing run [0, {t_end:g}]")
        if not (math.isfinite(self.transient_window) and self.transient_window > 0):
            raise ValueError(f"validation.transient_window={self.transient_window} must be > 0")


def energy(Y: np.ndarray) -> np.ndarray:
    """E(n) = Y(n)^T Y(n) (§4.5: E = <u_snap, u_snap> in a W-orthonormal basis); Y (k, n_time)."""
    return (Y**2).sum(axis=0)


def fit_percent(true: np.ndarray, est: np.ndarray) -> float:
    """FIT (%) = 100 (1 - ||x - x_e|| / ||x - mean(x)||) (Eq. 4.9)."""
    true = np.asarray(true, float)
    est = np.asarray(est, float)
    return float(100.0 * (1.0 - np.linalg.norm(true - est) / np.linalg.norm(true - true.mean())))


def fit_mse(Y_true: np.ndarray, Y_est: np.ndarray) -> float:
    """Mean-square FIT (%) of the coefficients, 100 (1 - sum ||Y - Y_e||^2 / sum ||Y||^2) over the columns given.

    The causal Wiener predictor (:mod:`dynobs.oracle`) minimises the mean-square error of Y, so
    on this FIT (unlike FIT_E of Eq. 4.9, a FIT of the energy E = ||Y||^2) it bounds every
    causal estimate from the same sensors, up to the sampling of the window.

    Parameters
    ----------
    Y_true, Y_est : (k, n) ndarray
    """
    Y_true = np.asarray(Y_true, float)
    Y_est = np.asarray(Y_est, float)
    return float(100.0 * (1.0 - np.sum((Y_true - Y_est) ** 2) / np.sum(Y_true**2)))


def transient_length(
    t: np.ndarray, E: np.ndarray, E_est: np.ndarray, t_start: float, window: float
) -> float:
    """Length of the observer's transient after ``t_start`` (T_trans of §4.5).

    The local relative error r(t) = MA(|E - E~|) / MA(E), MA a moving average
    over ``window``, settles to a floor once the observer has forgotten its
    initial condition; the transient ends when r last exceeds
    max(3 * floor, 0.1), the floor being the median of r over the second half
    of the record.
    """
    dt = t[1] - t[0]
    m = max(1, int(round(window / dt)))
    ker = np.ones(m) / m
    r = np.convolve(np.abs(E - E_est), ker, mode="same") / np.convolve(E, ker, mode="same")
    floor = np.median(r[r.size // 2 :])
    above = np.flatnonzero(r > max(3 * floor, 0.1))
    if above.size == 0:
        return 0.0
    return float(t[min(above[-1] + 1, t.size - 1)] - t_start)


@dataclass(frozen=True)
class SensorError:
    """Fig. 11: relative error ||s - C~ Y_j|| / ||s|| with the first j modes.

    Attributes
    ----------
    modes : (n,) int ndarray
        Numbers of modes j.
    lstsq : (n,) ndarray
        With C~ by least squares (4.6) on j modes.
    exact : (n,) ndarray or None
        With the first j entries of C~_exact (4.5).
    """

    modes: np.ndarray
    lstsq: np.ndarray
    exact: np.ndarray | None

    @property
    def drop_modes(self) -> int | None:
        """First j at which the least-squares error falls below 0.5."""
        below = np.flatnonzero(self.lstsq < 0.5)
        return int(self.modes[below[0]]) if below.size else None


def sensor_error_curve(s: np.ndarray, Y: np.ndarray, C_exact: np.ndarray | None = None,
                       n_points: int = 30) -> SensorError:
    """How well the first j POD modes represent the sensor s (Fig. 11); s (m,), Y (k, m)."""
    k = Y.shape[0]
    js = np.unique(np.linspace(1, k, min(k, n_points)).astype(int))
    err_ls, err_ex = [], []
    for j in js:
        Cj = c_least_squares(s, Y[:j])
        err_ls.append(np.linalg.norm(s - (Cj @ Y[:j])[0]) / np.linalg.norm(s))
        if C_exact is not None:
            err_ex.append(np.linalg.norm(s - C_exact[0, :j] @ Y[:j]) / np.linalg.norm(s))
    return SensorError(js, np.array(err_ls), np.array(err_ex) if err_ex else None)


@dataclass(frozen=True)
class Validation:
    """An estimate of the testing run's POD coefficients against the truth (§4.5).

    Attributes
    ----------
    t : (n_time,) ndarray
    Y_true, Y_est : (k, n_time) ndarray
        True coefficients and the estimate (NaN before the estimator starts).
    E, E_est : (n_time,) ndarray
        Energies (NaN before the start for the estimate).
    cp_true, cp_est : (n_time,) ndarray
        Downstream sensor and its estimate C~_p Y_e.
    n0 : int
        Index at which the estimator starts (Y_e = 0 there).
    window : (int, int)
        Index range [a, b) of the FIT window.
    metrics : dict
        ``fit_energy`` (4.9), ``fit_y1``, ``fit_y10``, ``fit_cp``, ``t_trans``.
    """

    t: np.ndarray
    Y_true: np.ndarray
    Y_est: np.ndarray
    E: np.ndarray
    E_est: np.ndarray
    cp_true: np.ndarray
    cp_est: np.ndarray
    n0: int
    window: tuple[int, int]
    metrics: dict


def validate_estimate(t: np.ndarray, Y_true: np.ndarray, Y_est: np.ndarray, cp_true: np.ndarray,
                      C_p: np.ndarray, n0: int, window: tuple[int, int],
                      transient_window: float) -> Validation:
    """FITs (4.9) of E, y_1, y_10 and c_p over ``window`` and the transient length.

    Parameters
    ----------
    t : (n_time,) ndarray
    Y_true, Y_est : (k, n_time) ndarray
        ``Y_est`` is NaN before ``n0``.
    cp_true : (n_time,) ndarray
    C_p : (1, k) ndarray
        C~_p of the downstream sensor, by (4.6) on the learning section.
    n0 : int
    window : (a, b)
    transient_window : float
    """
    k = Y_true.shape[0]
    a, b = window
    E = energy(Y_true)
    E_est = energy(Y_est)
    cp_est = (C_p @ Y_est)[0]
    m = {
        "fit_energy": fit_percent(E[a:b], E_est[a:b]),  # Eq. (4.9)
        "fit_y1": fit_percent(Y_true[0, a:b], Y_est[0, a:b]),
        "fit_y10": fit_percent(Y_true[9, a:b], Y_est[9, a:b]) if k >= 10 else float("nan"),
        "fit_cp": fit_percent(cp_true[a:b], cp_est[a:b]),
        "t_trans": transient_length(t[n0:], E[n0:], E_est[n0:], float(t[n0]), transient_window),
    }
    return Validation(t, Y_true, Y_est, E, E_est, cp_true, cp_est, n0, (a, b), m)


def validate_observer(observer: Observer, t: np.ndarray, s: np.ndarray, Y_true: np.ndarray,
                      cp_true: np.ndarray, C_p: np.ndarray, n0: int, window: tuple[int, int],
                      transient_window: float) -> Validation:
    """Run the observer (4.3) on the testing sensor from Y_e(n0) = 0 and validate it (§4.5)."""
    Y_est = np.full_like(Y_true, np.nan)
    Y_est[:, n0:] = observer.estimate(s[n0:])  # Eq. (4.3) from Y_e = 0
    return validate_estimate(t, Y_true, Y_est, cp_true, C_p, n0, window, transient_window)
