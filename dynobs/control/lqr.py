"""The LQR of §6 of [1] on the identified flow model (A~_w, B~_u).

The gain minimises sum_{n>=0} Y(n)^T Q Y(n) + l^2 |u(n)|^2 subject to
Y(n+1) = A~_w Y(n) + B~_u u(n); python-control's ``dlqr`` (SciPy's DARE solver when
slycot is absent) returns K_pc with the convention u = -K_pc Y. This module returns
the paper's K = -K_pc, so that **u(n) = K Y(n)** everywhere in dynobs. The weights:
Q = I (the energy in the window, Y^T Y = <u_snap, u_snap>) or Q = C~_p^T C~_p (the
square of the downstream sensor c_p = C~_p Y).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
Burl, Linear optimal control (1999).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import OBJECTIVES


@dataclass(frozen=True)
class LQR:
    """A state-feedback gain u = K x and its Riccati solution.

    Attributes
    ----------
    K : (1, k)
        u(n) = K x(n) (the paper's sign; python-control's gain is -K).
    P : (k, k)
        Stabilising solution of the DARE.
    eigenvalues : (k,) complex
        Of A + B K.
    """

    K: np.ndarray
    P: np.ndarray
    eigenvalues: np.ndarray

    @property
    def rho(self) -> float:
        return float(np.abs(self.eigenvalues).max())


def lqr_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray, weight: float) -> LQR:
    """LQR gain of x(n+1) = A x + B u for the cost sum x^T Q x + weight^2 u^2 (§6 of [1]).

    Raises ``ValueError`` naming ``control.weight`` if the Riccati equation has no
    stabilising solution (an unstable mode of A that u cannot reach, or Q not detectable).
    """
    import control as ct

    R = np.atleast_2d(float(weight) ** 2)
    Qs = 0.5 * (Q + Q.T)
    try:
        K_pc, P, E = ct.dlqr(A, B, Qs, R, method="scipy")
    except (ValueError, np.linalg.LinAlgError, ct.ControlArgument) as exc:
        rho = float(np.abs(np.linalg.eigvals(A)).max())
        raise ValueError(
            f"no stabilising LQR for control.weight={weight:g}: {str(exc).splitlines()[0]} "
            f"(spectral radius of A~_w {rho:.6f}; an unstable mode the actuator cannot reach has no "
            "stabilising solution)") from exc
    return LQR(K=-np.asarray(K_pc), P=np.asarray(P), eigenvalues=np.asarray(E))


def dare_residual(A: np.ndarray, B: np.ndarray, Q: np.ndarray, weight: float, P: np.ndarray) -> float:
    """||A^T P A - P - A^T P B (R + B^T P B)^-1 B^T P A + Q||_F / ||P||_F, R = weight^2."""
    R = np.atleast_2d(float(weight) ** 2)
    G = A.T @ P @ B
    res = A.T @ P @ A - P - G @ np.linalg.solve(R + B.T @ P @ B, G.T) + Q
    return float(np.linalg.norm(res) / np.linalg.norm(P))


def weight_matrix(objective: str, k: int, C_p: np.ndarray | None = None) -> np.ndarray:
    """Q of the objective: ``energy`` -> I_k, ``cp`` -> C~_p^T C~_p ((1, k) ``C_p``)."""
    if objective not in OBJECTIVES:
        raise ValueError(f"control.objective={objective!r} is not one of {list(OBJECTIVES)}")
    if objective == "energy":
        return np.eye(k)
    if C_p is None:
        raise ValueError("control.objective='cp' needs C~_p of the downstream sensor")
    return C_p.T @ C_p
