"""Regularised Markov parameters: the prior on h_1..h_P and its hyperparameters from the data.

The least-squares FIR of :mod:`dynobs.ident.markov` estimates P n_u parameters per output
from M = N - P rows; its excess prediction error is ~ P n_u / M times the residual, which
under sensor noise (the residual of the Wiener filter grows) is what separates the observer
from the oracle. A Gaussian prior h_i ~ N(0, lambda_i K) on each output's taps, with the
noise variance sigma_i^2 of that output, gives the posterior mean

    h_i = (G + gamma K^-1)^-1 Phi y_i,     G = Phi Phi^T,  gamma = sigma_i^2 / lambda_i,

and its hyperparameters are chosen by the marginal likelihood of the data (empirical
Bayes; Pillonetto & De Nicolao 2010, Chen, Ohlsson & Ljung 2012). The outputs share K and
gamma; sigma_i^2 is profiled out per output, so the criterion pooled over the n_y outputs is

    -2 log L = sum_i M log q_i + n_y [log det(G + gamma K^-1) + log det K - P log gamma],
    q_i = ||y_i||^2 - b_i^T (G + gamma K^-1)^-1 b_i,   b_i = Phi y_i,

each evaluation one Cholesky factor of a P x P matrix. ``ident.regularization``:

``ridge``   K = I, gamma = ``ident.ridge`` mean(diag G) fixed (the former default);
``ml``      K = I, the past horizon P and gamma both by the marginal likelihood: with a
            diagonal prior the leading P x P block of the Cholesky factor of G + gamma I is that
            of the nested fit on P lags, so every P costs nothing once gamma is fixed (the
            final-prediction-error search of :func:`~dynobs.ident.markov.fpe_horizon` with a
            Bayesian penalty: log(1 + d_j / gamma) per direction instead of FPE's 2 / M, which
            stops adding lags that only fit noise);
``gcv``     K = I at the largest horizon, gamma by generalised cross-validation;
``tc``      the tuned/correlated kernel K_ab = alpha^max(a, b) at the largest horizon;
``dc``      the diagonal/correlated kernel K_ab = alpha^((a+b)/2) rho^|a-b|;
``delay``   the DC kernel with its decay starting at a delay d (K_ab = rho^|a-b| alpha^(max(a-d,0)+max(b-d,0))/2):
            flat up to the convective delay from the sensor to the end of the window, decaying after.

For TC and DC, K = D R D with D diagonal and R the AR(1) correlation rho^|a-b|, whose inverse
is tridiagonal, so G + gamma K^-1 costs no inversion.

References
----------
Pillonetto & De Nicolao, A new kernel-based approach for linear system identification,
Automatica 46 (2010).
Chen, Ohlsson & Ljung, On the estimation of transfer functions, regularizations and Gaussian
processes -- revisited, Automatica 48 (2012).
Golub, Heath & Wahba, Generalized cross-validation as a method for choosing a good ridge
parameter, Technometrics 21 (1979).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from .config import REGULARIZATIONS

#: relative gammas searched (times mean(diag G)), before the refinement around the best
GAMMA_GRID = np.logspace(-8.0, 1.0, 10)


@dataclass(frozen=True)
class Prior:
    """The chosen prior: what :func:`choose_prior` returns.

    Attributes
    ----------
    P : int
        Past horizon (lags per input).
    gamma : float
        sigma^2 / lambda, relative to mean(diag G).
    Kinv : (P n_u, P n_u) ndarray or None
        K^-1 (None: K = I).
    criterion : float
        The criterion's value at the choice (-2 log L / (M n_y), or GCV).
    hyper : dict
        The kernel's hyperparameters (alpha, rho, delay), for the metrics.
    """

    P: int
    gamma: float
    Kinv: np.ndarray | None
    criterion: float
    hyper: dict = field(default_factory=dict)


def dc_inverse(P: int, alpha: float, rho: float, delay: int = 0) -> tuple[np.ndarray, float]:
    """K^-1 and log det K of K_ab = rho^|a-b| w_a w_b, w_a = alpha^(max(a - delay, 0)/2), a = 1..P.

    TC is rho = sqrt(alpha), delay = 0. R^-1 of the AR(1) correlation is tridiagonal:
    (1 - rho^2) R^-1 = tridiag(-rho; 1, 1 + rho^2, ..., 1 + rho^2, 1; -rho).
    """
    a = np.arange(1, P + 1)
    logw = 0.5 * np.maximum(a - delay, 0) * np.log(alpha)
    winv = np.exp(-logw)
    c = 1.0 / (1.0 - rho**2)
    diag = np.full(P, (1.0 + rho**2) * c)
    diag[0] = diag[-1] = c
    if P == 1:
        diag[0] = 1.0
    Rinv = np.diag(diag) + np.diag(np.full(P - 1, -rho * c), 1) + np.diag(np.full(P - 1, -rho * c), -1)
    Kinv = winv[:, None] * Rinv * winv[None, :]
    logdet = 2.0 * float(np.sum(logw)) + (P - 1) * float(np.log(1.0 - rho**2))
    return Kinv, logdet


def _ml_kernel(G: np.ndarray, B: np.ndarray, yy: np.ndarray, M: int, gamma: float,
               Kinv: np.ndarray, logdetK: float) -> float:
    """Pooled -2 log L / (M n_y) of the prior (gamma, K) at the full horizon (module docstring)."""
    n_y = B.shape[1]
    P = G.shape[0]
    try:
        L = np.linalg.cholesky(G + gamma * Kinv)
    except np.linalg.LinAlgError:
        return np.inf
    Z = sla.solve_triangular(L, B, lower=True, check_finite=False)
    q = np.maximum(yy - np.sum(Z**2, axis=0), np.finfo(float).tiny * yy)
    logdet = 2.0 * float(np.sum(np.log(np.diag(L))))
    return float(np.sum(np.log(q / M)) / n_y + (logdet + logdetK - P * np.log(gamma)) / M)


def _ml_nested(G: np.ndarray, B: np.ndarray, yy: np.ndarray, M: int, gamma: float,
               P_min: int, n_u: int = 1) -> tuple[int, float]:
    """Best nested horizon P in [P_min, P_max] and its pooled -2 log L / (M n_y), K = I.

    With K = I the leading block of chol(G + gamma I) is the factor of the fit on the first
    P lags (the lags ordered lag-major, inputs within a lag), so one factor gives every P.
    """
    n_y = B.shape[1]
    try:
        L = np.linalg.cholesky(G + gamma * np.eye(G.shape[0]))
    except np.linalg.LinAlgError:
        return P_min, np.inf
    Z = sla.solve_triangular(L, B, lower=True, check_finite=False)
    q = yy[None, :] - np.cumsum(Z**2, axis=0)  # (P_max n_u, n_y): residual with the first j+1 regressors
    q = q[n_u - 1 :: n_u]  # whole lags only
    q = np.maximum(q, np.finfo(float).tiny * yy[None, :])
    logdet = np.cumsum(2.0 * np.log(np.diag(L)))[n_u - 1 :: n_u]
    P = np.arange(1, q.shape[0] + 1)
    crit = np.sum(np.log(q / M), axis=1) / n_y + (logdet - P * n_u * np.log(gamma)) / M
    crit[: P_min - 1] = np.inf
    j = int(np.argmin(crit))
    return j + 1, float(crit[j])


def _refine(f, grid: np.ndarray) -> tuple[float, float]:
    """Minimise f over log-spaced ``grid``, then by golden section within the bracket of the best."""
    vals = np.array([f(g) for g in grid])
    j = int(np.argmin(vals))
    lo = np.log(grid[max(j - 1, 0)])
    hi = np.log(grid[min(j + 1, grid.size - 1)])
    best = (float(grid[j]), float(vals[j]))
    phi = (np.sqrt(5.0) - 1.0) / 2.0
    a, b = lo, hi
    c, d = b - phi * (b - a), a + phi * (b - a)
    fc, fd = f(np.exp(c)), f(np.exp(d))
    for _ in range(8):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - phi * (b - a)
            fc = f(np.exp(c))
        else:
            a, c, fc = c, d, fd
            d = a + phi * (b - a)
            fd = f(np.exp(d))
    for x, fx in ((c, fc), (d, fd)):
        if fx < best[1]:
            best = (float(np.exp(x)), float(fx))
    return best


def _gcv(G: np.ndarray, B: np.ndarray, yy: np.ndarray, M: int) -> tuple[float, float]:
    """Ridge gamma by generalised cross-validation, pooled over outputs, K = I.

    GCV(gamma) = M sum_i RSS_i / (M - tr S)^2, tr S = sum_j d_j / (d_j + gamma) (d_j: eigenvalues of G).
    """
    d, V = np.linalg.eigh(G)
    d = np.maximum(d, 0.0)
    C = V.T @ B  # (P, n_y)
    c2 = np.sum(C**2, axis=1)
    total = float(np.sum(yy))
    scale = float(np.mean(d))

    def f(g: float) -> float:
        gam = g * scale
        rss = total - float(np.sum(c2 * (d + 2 * gam) / (d + gam) ** 2))
        dof = float(np.sum(d / (d + gam)))
        return M * rss / max(M - dof, 1.0) ** 2 / total

    return _refine(f, GAMMA_GRID)


def choose_prior(G: np.ndarray, B: np.ndarray, yy: np.ndarray, M: int, how: str, *, n_u: int = 1,
                 P_min: int = 1, ridge: float = 1e-6, delay: int | None = None) -> Prior:
    """The prior of ``how`` (``ident.regularization``) and its hyperparameters from the data.

    Parameters
    ----------
    G : (P_max n_u, P_max n_u) ndarray
        Gram matrix Phi Phi^T of the lagged inputs on the common rows (M of them), lag-major.
    B : (P_max n_u, n_y) ndarray
        Phi Y^T.
    yy : (n_y,) ndarray
        ||y_i||^2 on the same rows.
    M : int
        Rows.
    how : str
        One of :data:`REGULARIZATIONS`.
    n_u : int
        Inputs (the lags are lag-major: regressor a n_u + i is input i at lag a + 1).
    P_min : int
        Shortest horizon ``ml`` considers.
    ridge : float
        ``ridge``: the fixed relative gamma.
    delay : int, optional
        ``delay``: the lag where the decay starts (None: the largest horizon's half).

    Returns
    -------
    Prior
    """
    if how not in REGULARIZATIONS:
        raise ValueError(f"ident.regularization={how!r} is not one of {list(REGULARIZATIONS)}")
    n = G.shape[0]
    P_max = n // n_u
    scale = float(np.trace(G)) / n
    if how == "ridge":
        return Prior(P_max, ridge, None, float("nan"))
    if how == "ml":
        best: dict = {}

        def f(g: float) -> float:
            P, c = _ml_nested(G, B, yy, M, g * scale, P_min, n_u)
            best[g] = P
            return c

        g, c = _refine(f, GAMMA_GRID)
        return Prior(best[g], g, None, c)
    if how == "gcv":
        g, c = _gcv(G, B, yy, M)
        return Prior(P_max, g, None, c)
    # kernels: a coarse grid of the shape, gamma refined for each; one input's kernel per input
    if how == "tc":
        shapes = [dict(alpha=a, rho=np.sqrt(a), delay=0) for a in _alphas(P_max)]
    elif how == "dc":
        shapes = [dict(alpha=a, rho=r, delay=0) for a in _alphas(P_max) for r in (0.5, 0.9, 0.98)]
    else:
        d0 = P_max // 2 if delay is None else int(delay)
        shapes = [dict(alpha=a, rho=r, delay=d) for a in _alphas(max(P_max - d0, 2))
                  for r in (0.9, 0.98) for d in (d0,)]
    out = None
    for sh in shapes:
        Kinv1, logdet1 = dc_inverse(P_max, sh["alpha"], sh["rho"], sh["delay"])
        Kinv = np.kron(Kinv1, np.eye(n_u)) if n_u > 1 else Kinv1
        logdetK = n_u * logdet1
        ks = float(np.mean(np.diag(Kinv)))  # gamma relative to mean(diag G) / mean(diag K^-1)
        g, c = _refine(lambda g: _ml_kernel(G, B, yy, M, g * scale / ks, Kinv, logdetK), GAMMA_GRID)
        if out is None or c < out.criterion:
            out = Prior(P_max, g / ks, Kinv, c, sh)
    return out


def _alphas(P: int) -> list[float]:
    """Decay rates whose envelope falls by e^-1, e^-3, e^-10 over P lags (and a flat one)."""
    return [float(np.exp(-2.0 * r / P)) for r in (1.0, 3.0, 10.0)] + [1.0 - 1e-9]
