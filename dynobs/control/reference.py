"""The best controller with the same sensor, actuator and weights: LQG of the true system.

Where the solver provides the exact sampled system (:class:`dynobs.solver.TrueSystem`,
the Ginzburg–Landau flow), the Kalman predictor of the full state from s (3.3)-(3.4)
with the actuator added,

    x_e(n+1) = A x_e(n) + B_u u(n) + L (s(n) - C_s x_e(n)),

and the LQR of the full state for the cost sum x^T Q x + l^2 u^2, with
Q = M^T diag(w) M (the energy in the control window, M the state -> window map) or
Q = C_cp^T C_cp, make the LQG controller u(n) = K x_e(n): by the separation principle
the optimal controller from this sensor. Any observer-based controller built from
data, the identified one of §6 of [1] included, can at best approach its reductions.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import numpy as np

from dynobs.kalman import kalman_predictor
from dynobs.sources.base import TrueSystem

from .closed_loop import Controller
from .lqr import LQR, lqr_gain


def reference_weight(sys: TrueSystem, objective: str, mask: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Q of the full state: energy in the window entries ``mask`` (weights ``weights``) or c_p^2."""
    if objective == "energy":
        M = sys.M_snap[mask]
        return M.T @ (weights[:, None] * M)
    C = sys.C_sensors["cp"]
    return C.T @ C


def lqg_reference(sys: TrueSystem, Q: np.ndarray, weight: float) -> tuple[Controller, LQR]:
    """The LQG controller of the true system (module docstring): Kalman predictor and LQR."""
    if sys.B_u is None:
        raise ValueError("the solver's true system has no actuator (TrueSystem.B_u); no LQG reference")
    L = kalman_predictor(sys.A, sys.B_w, sys.C_s, sys.W, sys.G)  # Eq. (3.4)
    lq = lqr_gain(sys.A, sys.B_u, Q, weight)
    A_s = sys.A - L @ sys.C_s  # x_e(n+1) = (A - L C) x_e + L s + B_u u
    return Controller(A_s, L, sys.B_u, lq.K), lq


def exact_loop_spectral_radius(sys: TrueSystem, ctrl: Controller) -> float:
    """Spectral radius of the true system in feedback with ``ctrl`` (plant and controller states)."""
    A_cl = np.block([[sys.A, sys.B_u @ ctrl.K],
                     [ctrl.L @ sys.C_s, ctrl.A_s + ctrl.B_u @ ctrl.K]])
    return float(np.abs(np.linalg.eigvals(A_cl)).max())
