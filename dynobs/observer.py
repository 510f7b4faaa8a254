"""The dynamic observer of §4.3 of [1], in POD coordinates.

The identified model (A, B, C) of :mod:`dynobs.ident` (state x, input s, output Y)
becomes the observer

    Y_e(n+1) = A~_s Y_e(n) + L~ s(n),   A~_s = C A C^-1,  L~ = C B       (4.3)

whose state is the POD coefficients themselves. The measurement matrix C~ of
s(n) = C~ Y(n) (4.4) comes from its definition, C~_exact,i = the sensor functional
applied to the POD mode Phi_i (4.5), or by least squares on the learning section,
C~ = [s(1) ... s(m)] [Y(1) ... Y(m)]^+ (4.6); the flow's own evolution matrix is
A~_w = A~_s + L~ C~ (4.8).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from .ident import StateSpace, spectral_radius


@dataclass(frozen=True)
class Observer:
    """Y_e(n+1) = A_s Y_e(n) + L s(n) (Eq. 4.3), s(n) = C Y(n) (4.4), A_w = A_s + L C (4.8).

    Attributes
    ----------
    A_s : (k, k)
        Observer evolution matrix A~_s.
    L : (k, 1)
        Observer gain L~.
    C : (1, k)
        C~ by least squares (Eq. 4.6).
    A_w : (k, k)
        Evolution matrix of the flow, A~_s + L~ C~ (Eq. 4.8).
    C_exact : (1, k) or None
        C~_exact from the sensor functional (Eq. 4.5), where it is known.
    """

    A_s: np.ndarray
    L: np.ndarray
    C: np.ndarray
    A_w: np.ndarray
    C_exact: np.ndarray | None = None

    @property
    def k(self) -> int:
        return self.A_s.shape[0]

    @property
    def rho_A_s(self) -> float:
        return spectral_radius(self.A_s)

    @property
    def rho_A_w(self) -> float:
        return spectral_radius(self.A_w)

    def estimate(self, s: np.ndarray, y0: np.ndarray | None = None) -> np.ndarray:
        """March the observer (4.3) driven by ``s`` (n_time,) from Y_e(0) = y0; (k, n_time)."""
        return run_observer(self.A_s, self.L, s, y0)


def observer_from_model(model: StateSpace) -> tuple[np.ndarray, np.ndarray]:
    """A~_s = C A C^-1 and L~ = C B: the identified model in POD coordinates (§4.3).

    Requires a square, invertible output matrix (order = number of POD modes).
    """
    C = model.C
    if C.shape[0] != C.shape[1]:
        raise ValueError(
            f"ident.order={model.order} must equal pod.k={C.shape[0]} to write the model "
            "in POD coordinates (A~_s = C A C^-1); set ident.order=null"
        )
    A_s = np.linalg.solve(C.T, (C @ model.A).T).T  # C A C^-1
    L = C @ model.B
    return A_s, L


def c_least_squares(s: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """C~ = [s(1)...s(m)] [Y(1)...Y(m)]^+ (Eq. 4.6); s (m,) or (n_s, m), Y (k, m) -> (n_s, k)."""
    s = np.atleast_2d(s)
    return np.linalg.lstsq(Y.T, s.T, rcond=None)[0].T


def c_exact(sensor_op: np.ndarray, modes: np.ndarray) -> np.ndarray:
    """C~_exact,i = sensor functional of Phi_i (Eq. 4.5); sensor_op (n_space,), modes (n_space, k) -> (1, k)."""
    return (np.asarray(sensor_op) @ modes)[None, :]


def build_observer(model: StateSpace, s: np.ndarray, Y: np.ndarray,
                   C_exact: np.ndarray | None = None) -> Observer:
    """The observer of an identified model, with C~ (4.6) from the learning data and A~_w (4.8).

    Parameters
    ----------
    model : StateSpace
        Identified from s to Y, order k = number of POD modes.
    s : (m,) ndarray
        Input sensor on the learning section.
    Y : (k, m) ndarray
        POD coefficients on the learning section.
    C_exact : (1, k) ndarray, optional
        C~_exact (4.5), kept for diagnostics.
    """
    A_s, L = observer_from_model(model)  # A~_s = C A C^-1, L~ = C B  (§4.3)
    C = c_least_squares(s, Y)  # Eq. (4.6)
    A_w = A_s + L @ C  # Eq. (4.8)
    return Observer(A_s, L, C, A_w, C_exact)


def flag_unstable(name: str, rho: float) -> float:
    """Warn (``RuntimeWarning``) if an identified matrix has spectral radius >= 1; return rho."""
    if rho >= 1.0:
        warnings.warn(
            f"the identified {name} is unstable (spectral radius {rho:.6f} >= 1)",
            RuntimeWarning,
            stacklevel=2,
        )
    return rho


def run_observer(
    A_s: np.ndarray, L: np.ndarray, s: np.ndarray, y0: np.ndarray | None = None
) -> np.ndarray:
    """March Y_e(n+1) = A_s Y_e(n) + L s(n) (Eq. 4.3) from Y_e(0) = y0 (default 0).

    Returns Y_e, shape (k, n_time), with Y_e[:, 0] = y0.
    """
    k = A_s.shape[0]
    s = np.atleast_2d(s)
    n_time = s.shape[1]
    Ye = np.empty((k, n_time))
    y = np.zeros(k) if y0 is None else np.asarray(y0, float).copy()
    forcing = L @ s
    for n in range(n_time):
        Ye[:, n] = y
        y = A_s @ y + forcing[:, n]
    return Ye
