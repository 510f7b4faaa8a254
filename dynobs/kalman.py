"""Riccati gains and filters of §3.2 of [1], shared by the Galerkin observer and control.

The steady-state Kalman predictor of x(n+1) = A x(n) + B_w w(n), s(n) = C x(n) + g(n)
with E[w w^T] = W, E[g^2] = G:

    P = A P A^T - A P C^T (C P C^T + G)^-1 C P A^T + B_w W B_w^T      (3.4a)
    L = A P C^T (C P C^T + G)^-1                                      (3.4b)
    x_e(n+1) = A x_e(n) + L (s(n) - C x_e(n)) = A_s x_e(n) + L s(n)    (3.3)

The discrete algebraic Riccati equation is solved by SciPy's
``solve_discrete_are`` (the same solver python-control's ``dlqe`` calls).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from .observer import run_observer


def kalman_predictor(
    A: np.ndarray, B_w: np.ndarray, C: np.ndarray, W: float, G: float
) -> np.ndarray:
    """Steady-state Kalman predictor gain L = A P C^T (C P C^T + G)^-1 (Eq. 3.4b).

    P solves the discrete algebraic Riccati equation (3.4a). With G = 0 a
    regularisation 1e-12 tr(C Q C^T) stands for the sensor noise.
    """
    Q = W * (B_w @ B_w.T)
    R = np.atleast_2d(G) if G > 0 else np.atleast_2d(1e-12 * np.trace(C @ Q @ C.T))
    P = sla.solve_discrete_are(A.T, C.T, Q, R)  # Eq. (3.4a)
    return A @ P @ C.T @ np.linalg.inv(C @ P @ C.T + R)  # Eq. (3.4b)


def run_kalman_predictor(
    A: np.ndarray, C: np.ndarray, L: np.ndarray, s: np.ndarray, x0: np.ndarray | None = None
) -> np.ndarray:
    """March x_e(n+1) = A x_e(n) + L (s(n) - C x_e(n)) (Eq. 3.3); returns (n, n_time)."""
    A_s = A - L @ C  # the observer's evolution matrix A_s = A_w - L C
    return run_observer(A_s, L, s, x0)
