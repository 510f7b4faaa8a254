"""Output-error least squares for B (, D, x0) given A and C.

y_sim(n) = C A^n x0 + sum_{j<n} C A^{n-1-j} B u(j) + D u(n) is linear in (x0, B, D); in the
eigenbasis of A each parameter multiplies a scalar filtered signal, so the normal
equations cost O(N n^2) instead of O(N n^3). Used by the ``subspace`` method (step 6).
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg as sla


def fit_input_matrices(
    A: np.ndarray,
    C: np.ndarray,
    u: np.ndarray,
    y: np.ndarray,
    *,
    feedthrough: bool = False,
    estimate_x0: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """B, D and x0 minimising sum_n |y(n) - y_sim(n)|^2 for given A, C.

    y_sim(n) = C A^n x0 + sum_{j<n} C A^{n-1-j} B u(j) + D u(n) is linear in
    (x0, B, D). In the eigenbasis A = V diag(lambda) V^-1 each parameter
    multiplies a scalar filtered signal, g_il(n+1) = lambda_i g_il(n) + u_l(n),
    so the normal equations cost O(N n^2 n_u^2) instead of O(N n^3).

    Returns
    -------
    B : (n, n_u), D : (n_y, n_u), x0 : (n,)
    """
    n = A.shape[0]
    lam, V = np.linalg.eig(A)
    rho = float(np.abs(lam).max())
    if rho > 1.0 + 1e-9:
        # an unstable model: powers of A overflow over the record, so fit on the
        # first samples only (|lambda|^N < 1e12); the model is flagged by the caller
        n_fit = int(min(u.shape[1], max(2 * n + 2, np.log(1e12) / np.log(rho))))
        u, y = u[:, :n_fit], y[:, :n_fit]
    n_u, N = u.shape
    n_y = y.shape[0]
    if np.linalg.cond(V) > 1e10:
        return _fit_input_matrices_direct(A, C, u, y, feedthrough, estimate_x0)
    Cm = C @ V  # (n_y, n)
    # basis signals phi_a(t) (complex) and their output directions c_a
    G = np.empty((n * n_u, N), dtype=complex)  # g_il(t), row i*n_u + l
    g = np.zeros((n, n_u), dtype=complex)
    for t in range(N):
        G[:, t] = g.ravel()
        g = lam[:, None] * g + u[:, t][None, :]
    blocks_phi = [G]
    dirs = [np.repeat(np.arange(n), n_u)]  # mode index of each basis signal
    if estimate_x0:
        P = np.empty((n, N), dtype=complex)  # lambda_i^t by cumulative products
        P[:, 0] = 1.0
        if N > 1:
            P[:, 1:] = lam[:, None]
            np.cumprod(P, axis=1, out=P)
        blocks_phi.insert(0, P)
        dirs.insert(0, np.arange(n))
    Phi = np.vstack(blocks_phi)
    mode = np.concatenate(dirs)
    CmH = Cm.conj().T
    Wdir = CmH @ Cm  # (n, n) Gram of output directions
    Gram = Wdir[np.ix_(mode, mode)] * (Phi.conj() @ Phi.T)
    Yc = CmH @ y  # (n, N)
    rhs = np.einsum("at,at->a", Phi.conj(), Yc[mode])
    if feedthrough:
        # D u(t): basis u_l(t), direction e_r (real parameters, complex solve is fine)
        cross = np.einsum("at,lt->al", Phi.conj(), u)  # (n_a, n_u)
        # Gram blocks: [phi-phi, phi-D; D-phi, D-D]
        n_a = Phi.shape[0]
        GD = np.zeros((n_a, n_y * n_u), dtype=complex)
        for r in range(n_y):
            for l in range(n_u):
                GD[:, r * n_u + l] = CmH[mode, r] * cross[:, l]
        DD = np.kron(np.eye(n_y), u @ u.T)
        Gram = np.block([[Gram, GD], [GD.conj().T, DD]])
        rhs = np.concatenate([rhs, (y @ u.T).ravel()])
    sol = _solve_psd(Gram, rhs)
    k0 = n if estimate_x0 else 0
    x0 = np.real(V @ sol[:k0]) if estimate_x0 else np.zeros(n)
    beta = sol[k0 : k0 + n * n_u].reshape(n, n_u)
    B = np.real(V @ beta)
    D = np.real(sol[k0 + n * n_u :]).reshape(n_y, n_u) if feedthrough else np.zeros((n_y, n_u))
    return B, D, x0


def _solve_psd(Gram: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    try:
        c = sla.cho_factor(Gram + 1e-14 * np.trace(Gram).real / Gram.shape[0] * np.eye(Gram.shape[0]))
        return sla.cho_solve(c, rhs)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(Gram, rhs, rcond=None)[0]


def _fit_input_matrices_direct(A, C, u, y, feedthrough, estimate_x0):  # noqa: PLR0913
    """Fallback with explicit regressors, O(N n_y n (n + n_u)) memory; small systems."""
    n = A.shape[0]
    n_u, N = u.shape
    n_y = y.shape[0]
    if N * n_y * n * (n_u + 1) > 5e7:
        warnings.warn(
            "identified A is unstable or defective; fitting B on explicit regressors",
            RuntimeWarning,
            stacklevel=3,
        )
    cols = []
    if estimate_x0:
        Xi = np.empty((N, n_y, n))
        T = np.eye(n)
        for t in range(N):
            Xi[t] = C @ T
            T = A @ T
        cols.append(Xi)
    # response of y to B[:, l] e_r: filter state S(t) = sum_j A^{t-1-j} u(j), n x n per input
    Rb = np.zeros((N, n_y, n, n_u))
    S = np.zeros((n, n, n_u))
    for t in range(N):
        Rb[t] = np.einsum("yi,ijl->yjl", C, S)
        S = np.einsum("ij,jkl->ikl", A, S)
        for l in range(n_u):
            S[:, :, l] += np.eye(n) * u[l, t]
    cols.append(Rb.reshape(N, n_y, n * n_u))
    if feedthrough:
        Dd = np.einsum("ry,lt->tryl", np.eye(n_y), u).reshape(N, n_y, n_y * n_u)
        cols.append(Dd)
    Phi = np.concatenate(cols, axis=2).reshape(N * n_y, -1)
    sol = np.linalg.lstsq(Phi, y.T.reshape(-1), rcond=None)[0]
    k0 = n if estimate_x0 else 0
    x0 = sol[:k0] if estimate_x0 else np.zeros(n)
    B = sol[k0 : k0 + n * n_u].reshape(n, n_u)
    D = sol[k0 + n * n_u :].reshape(n_y, n_u) if feedthrough else np.zeros((n_y, n_u))
    return B, D, x0


