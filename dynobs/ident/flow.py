"""The flow model A~_w = A~_s + L~ C~ (Eq. 4.8 of [1]) made stable by a correction of C.

In model coordinates A~_w is similar to A + B K with K = C~ C (C~ of Eq. 4.6): the observer
fed with its own estimate of the sensor, s_e = C~ Y_e. Its poles are the zeros of 1 - T(z),
T = K (zI - A)^{-1} B the observer's one-step prediction of s. For the exact Wiener filter
1 - T = 1/M (M the minimum-phase innovations model of s) and they are stable; but in the
Tollmien-Schlichting band s is predicted almost perfectly (|1 - T| ~ 1e-4 on the paper's
flow), so an error of C~ (4.6) of 1e-4 (the least-squares fit of s on k POD modes) is
enough to push them out: even the exact Wiener filter with the paper's C~ gives an
unstable A~_w (the autoregression of s it implies has spectral radius 1.003).

The correction. Changing C by dC = C~^T dK / ||C~||^2 changes K by dK and the estimate by
dY_e = C~^T (dK x) / ||C~||^2: along C~, i.e. mostly along the high POD modes that carry the
sensor signal and almost no energy. dK is the minimum-energy feedback that stabilises
A_0 = A + B K (Kalman 1964: the LQR gain with zero state weight, which mirrors the poles of
A_0 outside the circle, lambda -> r^2 / conj(lambda), and leaves the others in place), for
the radius r: the eigenvalues of A_0 / r outside the unit circle are separated by an
ordered real Schur form, and on that m-dimensional block the Riccati equation with zero
state weight reduces to the Stein equation X = F^-1 X F^-T + F^-1 b b^T F^-T, P = X^-1.
A is not touched, so the observer keeps its poles (rho(A~_s) = rho(A) < 1); on the paper's
flow the correction changes FIT_E by less than 0.01 and mirrors a handful of poles at
k = 90, more at small k, where C~ represents s poorly.

The radius defaults to exp(-1/N_snap): a flow mode that decays more slowly than e-fold
over the learning record cannot be told from a neutral one by that record.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
Kalman, When is a linear control system optimal?, J. Basic Eng. 86 (1964).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla


@dataclass(frozen=True)
class FlowCorrection:
    """C + dC with rho(A + B C~ (C + dC)) <= radius.

    Attributes
    ----------
    C : (n_y, n) ndarray
        The corrected output matrix.
    rho_before, rho_after : float
        Spectral radius of A + B C~ C before and after.
    n_mirrored : int
        Poles of A + B C~ C that were outside the radius and have been mirrored inside.
    radius : float
    """

    C: np.ndarray
    rho_before: float
    rho_after: float
    n_mirrored: int
    radius: float


def stabilize_flow(A: np.ndarray, B: np.ndarray, C: np.ndarray, C_w: np.ndarray,
                   radius: float) -> FlowCorrection:
    """Correct C along C~ so that A + B C~ C has spectral radius <= radius (module docstring).

    Parameters
    ----------
    A : (n, n), B : (n, n_u), C : (n_y, n)
        The identified model; rho(A) < radius is assumed (the observer itself is stable).
    C_w : (n_u, n_y) ndarray
        C~ of Eq. (4.6): s ~ C~ Y (one row per sensor).
    radius : float in (0, 1)

    Returns
    -------
    FlowCorrection

    Raises
    ------
    ValueError
        If C~ vanishes or radius is not in (0, 1). If the input does not reach an unstable pole
        (a numerically uncontrollable block), C is returned unchanged with a ``RuntimeWarning``.
    """
    if not 0.0 < radius < 1.0:
        raise ValueError(f"ident.max_rho_w={radius} must lie in (0, 1)")
    C_w = np.atleast_2d(C_w)
    nw = float(np.sum(C_w**2))
    if nw <= 0:
        raise ValueError("C~ (Eq. 4.6) is zero: the sensor is not represented by the POD modes")
    K = C_w @ C  # (1, n)
    A0 = (A + B @ K) / radius
    lam = np.linalg.eigvals(A0)
    rho0 = float(np.abs(lam).max()) * radius
    if rho0 <= radius:
        return FlowCorrection(C, rho0, rho0, 0, radius)
    # order the real Schur form with the poles inside first: the last block is the unstable part
    T, Z, n_in = sla.schur(A0, output="real", sort="iuc")
    m = A.shape[0] - n_in
    F = T[n_in:, n_in:]
    Zu = Z[:, n_in:]
    b = Zu.T @ (B / radius)  # the input seen by the unstable block
    Fi = np.linalg.inv(F)
    X = sla.solve_discrete_lyapunov(Fi, Fi @ b @ b.T @ Fi.T)
    if not np.all(np.isfinite(X)) or np.linalg.cond(X) > 1e14:
        warnings.warn(f"A~_w has {m} poles outside radius {radius:.6f} that the sensor input does not reach; "
                      "they are left in place", RuntimeWarning, stacklevel=2)
        return FlowCorrection(C, rho0, rho0, 0, radius)
    P = np.linalg.inv(X)
    P = 0.5 * (P + P.T)
    if b.shape[1] == 1:
        dK_u = -np.linalg.solve(1.0 + b.T @ P @ b, b.T @ P @ F)  # LQR gain, zero state weight (m states)
        dK = dK_u @ Zu.T
        C_new = C + C_w.T @ dK / nw
    else:  # several inputs: R = I, and dC = C~^+ dK so that C~ dC = dK
        dK_u = -np.linalg.solve(np.eye(b.shape[1]) + b.T @ P @ b, b.T @ P @ F)
        dK = dK_u @ Zu.T
        C_new = C + np.linalg.pinv(C_w) @ dK
    rho1 = float(np.abs(np.linalg.eigvals(A + B @ (C_w @ C_new))).max())
    return FlowCorrection(C_new, rho0, rho1, m, radius)
