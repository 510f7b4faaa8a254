"""The dynamic observer with the control term, Eq. (6.1) of [1].

A model identified (:mod:`dynobs.ident`) with the inputs (s, u) and the outputs Y (the
POD coefficients) is written in POD coordinates as

    Y_e(n+1) = A~_s Y_e(n) + L~ s(n) + B~_u u(n),                   (6.1)

with A~_s = C A C^-1 and [L~, B~_u] = C B (§4.3, one column per input). With C~ of
s = C~ Y by least squares (4.6), the flow's own model is

    Y(n+1) = A~_w Y(n) + B~_u u(n) + B~_w w(n),  A~_w = A~_s + L~ C~  (4.7)-(4.8)

on which the LQR is designed; C~_p of the downstream sensor c_p = C~_p Y also comes
from (4.6) on the learning section.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dynobs import ident
from dynobs.observer import c_least_squares, observer_from_model, run_observer


@dataclass(frozen=True)
class ControlModel:
    """The identified observer (6.1) and the flow model (4.7) it implies.

    Attributes
    ----------
    A_s, L, B_u : (k, k), (k, 1), (k, 1) ndarray
        The observer (6.1) in POD coordinates.
    C : (1, k)
        C~ of s (Eq. 4.6).
    C_p : (1, k)
        C~_p of the downstream sensor (Eq. 4.6).
    A_w : (k, k)
        A~_s + L~ C~ (Eq. 4.8).
    """

    A_s: np.ndarray
    L: np.ndarray
    B_u: np.ndarray
    C: np.ndarray
    C_p: np.ndarray
    A_w: np.ndarray

    @property
    def k(self) -> int:
        return self.A_s.shape[0]

    @property
    def rho_A_s(self) -> float:
        return ident.spectral_radius(self.A_s)

    @property
    def rho_A_w(self) -> float:
        return ident.spectral_radius(self.A_w)

    def estimate(self, s: np.ndarray, u: np.ndarray, y0: np.ndarray | None = None) -> np.ndarray:
        """March (6.1) driven by s and u, (n_time,) each, from Y_e(0) = y0; returns (k, n_time)."""
        return run_observer(self.A_s, np.hstack([self.L, self.B_u]), np.vstack([s, u]), y0)  # Eq. (6.1)


def control_model(model: ident.StateSpace, s: np.ndarray, cp: np.ndarray, Y: np.ndarray) -> ControlModel:
    """Write a model identified from (s, u) to Y as the observer (6.1) and the flow model (4.7).

    Parameters
    ----------
    model : dynobs.ident.StateSpace
        Identified with inputs ``[s; u]`` (in that order) and outputs Y, order k = n_modes.
    s, cp : (m,) ndarray
        Input sensor and downstream sensor on the learning section.
    Y : (k, m) ndarray
        POD coefficients on the learning section.
    """
    if model.B.shape[1] != 2:
        raise ValueError(f"the model has {model.B.shape[1]} inputs; the controlled observer needs two (s, u)")
    A_s, LB = observer_from_model(model)  # A~_s = C A C^-1, [L~ B~_u] = C B (§4.3)
    C = c_least_squares(s, Y)  # Eq. (4.6)
    C_p = c_least_squares(cp, Y)  # C~_p, Eq. (4.6)
    L, B_u = LB[:, :1], LB[:, 1:]
    A_w = A_s + L @ C  # Eq. (4.8)
    return ControlModel(A_s, L, B_u, C, C_p, A_w)
