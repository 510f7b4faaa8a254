"""The Markov parameters of the causal Wiener filter from s to Y, and the past horizon.

The observer (4.3) estimates Y(n) from s(0..n-1) only. The best linear estimate of that
kind is the causal Wiener filter (the steady-state Kalman predictor (3.3) written as a
filter), whose impulse response h_1, h_2, ... (its Markov parameters, (k, n_u) each) is
what the observer must reproduce. Its error Y(n) - sum_j h_j s(n-j) is orthogonal to the
past of s, so the least-squares FIR fit

    Y(n) ~ sum_{j=1}^{P} h_j s(n - j),   n = P .. N-1                     (M = N - P rows)

estimates it without bias (up to the truncation at P lags), however strongly s and Y are
correlated in the other direction (the future of s, which MOESP's projection onto U_f
uses, is what biases the subspace method; see :mod:`dynobs.ident.subspace`). Least
squares with past inputs only is Verhaegen's PI-MOESP regression written row by row with
the causality enforced (Qin, Lin & Ljung 2005, PARSIM).

The past horizon P must cover the convective delay from the sensor to the downstream
end of the window (plus the length of a wave packet) and no more. It is chosen by
Akaike's final prediction error of the nested fits, FPE(P) = RSS(P)/M (M + P)/(M - P) on
the rows n >= P_max: the estimated error on new data. On a convective amplifier RSS falls
by orders of magnitude until P reaches the delay and is flat after it, so the minimum sits
at the delay (P = 461 on the paper's flow at N_snap = 2000, where the cross-covariance
envelope never falls below 5 % of its peak). P_max = N/3 keeps P <= M/2 on the selection
rows, where the FPE is reliable.

Normal equations: the Gram matrix of the lagged inputs is Toeplitz up to the ends of the
record; it is built from its first row and a rank-two update per diagonal step, O(P^2)
instead of the O(M P^2) product.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
Akaike, Fitting autoregressive models for prediction, Ann. Inst. Stat. Math. 21 (1969).
Qin, Lin & Ljung, A novel subspace identification approach with enforced causal models,
Automatica 41 (2005).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from numpy.lib.stride_tricks import as_strided, sliding_window_view

from .config import HORIZON_CRITERIA


@dataclass(frozen=True)
class MarkovFit:
    """The least-squares FIR h_1..h_P of Y on the past of the inputs.

    Attributes
    ----------
    H : (n_y, P n_u) ndarray
        H[:, (j-1) n_u : j n_u] = h_j.
    chol : (P n_u, P n_u) ndarray
        Lower Cholesky factor of the regularised input covariance R + ridge, R = Phi Phi^T / M:
        the input weighting of the realization (:mod:`dynobs.ident.realize`).
    n_rows : int
        M, the rows of the regression.
    """

    H: np.ndarray
    chol: np.ndarray
    n_rows: int

    @property
    def horizon(self) -> int:
        """P n_u, the Markov parameters' columns."""
        return self.H.shape[1]


def lagged(s: np.ndarray, P: int, n0: int) -> np.ndarray:
    """Phi (P, N - n0): Phi[j-1, m] = s[n0 + m - j], the P past samples of rows n = n0..N-1 (a view)."""
    N = s.size
    return sliding_window_view(s[n0 - P : N - 1], P)[:, ::-1].T


def lagged_gram(s: np.ndarray, P: int, n0: int) -> np.ndarray:
    """Phi Phi^T for :func:`lagged` (s, P, n0), in O(P^2 + P (N - n0)).

    G[a, b] = sum_{n=n0}^{N-1} s(n-1-a) s(n-1-b); moving one step down a diagonal drops the
    product at n = N-1 and adds the one at n = n0 - 1: G[a+1, b+1] = G[a, b] + e_a e_b - x_a x_b
    with e_a = s(n0 - 2 - a), x_a = s(N - 2 - a).
    """
    N = s.size
    if not 1 <= P <= n0 < N:
        raise ValueError(f"lagged_gram needs 1 <= P={P} <= n0={n0} < N={N}")
    first = lagged(s, P, n0) @ s[n0 - 1 : N - 1]  # G[0, d]
    e = np.zeros(P)
    e[: P - 1] = s[n0 - 2 - np.arange(P - 1)]
    x = s[N - 2 - np.arange(P)]
    x[P - 1] = 0.0
    # D[i, d] = e_i e_{i+d} - x_i x_{i+d} (zero past the end); G[a, a+d] = G[0, d] + sum_{i<a} D[i, d]
    ep, xp = np.zeros(2 * P - 1), np.zeros(2 * P - 1)
    ep[:P], xp[:P] = e, x
    D = e[:, None] * sliding_window_view(ep, P) - x[:, None] * sliding_window_view(xp, P)
    G2 = np.zeros((P, 2 * P))
    skew = as_strided(G2, shape=(P, P), strides=((2 * P + 1) * G2.itemsize, G2.itemsize))  # skew[a, d] = G2[a, a+d]
    skew[0] = first
    np.cumsum(D[:-1], axis=0, out=skew[1:])
    skew[1:] += first
    G = np.triu(G2[:, :P])
    return G + np.triu(G, 1).T


def lagged_inputs(u: np.ndarray, P: int, n0: int) -> np.ndarray:
    """Phi (P n_u, N - n0) of several inputs u (n_u, N), lag-major: Phi[(j-1) n_u + i, m] = u_i[n0 + m - j]."""
    n_u = u.shape[0]
    if n_u == 1:
        return lagged(u[0], P, n0)
    blocks = np.stack([lagged(u[i], P, n0) for i in range(n_u)], axis=1)  # (P, n_u, M)
    return blocks.reshape(P * n_u, -1)


def inputs_gram(u: np.ndarray, P: int, n0: int) -> np.ndarray:
    """Phi Phi^T of :func:`lagged_inputs` (the fast Toeplitz update of :func:`lagged_gram` for one input)."""
    if u.shape[0] == 1:
        return lagged_gram(u[0], P, n0)
    Phi = lagged_inputs(u, P, n0)
    return Phi @ Phi.T


def _regularised_cholesky(G: np.ndarray, ridge: float, Kinv: np.ndarray | None = None) -> np.ndarray:
    P = G.shape[0]
    return np.linalg.cholesky(G + ridge * (np.trace(G) / P) * (np.eye(P) if Kinv is None else Kinv))


def add_input_noise(G: np.ndarray, variance: np.ndarray | None, M: int) -> np.ndarray:
    """G + M kron(I_P, diag(variance)): the Gram matrix of the lagged inputs with white noise of
    ``variance`` (n_u,) on each input at its expected value (:mod:`dynobs.ident.noise`); G if None."""
    if variance is None:
        return G
    n_u = np.size(variance)
    return G + M * np.diag(np.tile(np.asarray(variance, float), G.shape[0] // n_u))



def fpe_horizon(u: np.ndarray, y: np.ndarray, P_min: int, P_max: int, ridge: float,
                criterion: str = "fpe") -> tuple[int, np.ndarray]:
    """Past horizon minimising the final prediction error (or BIC) of the nested FIR fits.

    Parameters
    ----------
    u : (1, N) ndarray
    y : (n_y, N) ndarray
    P_min, P_max : int
        Range searched; the fits use the rows n = P_max .. N-1 (M = N - P_max) for every P.
    ridge : float
        Relative Tikhonov regularisation of the input Gram matrix.
    criterion : {"fpe", "bic"}
        ``fpe``: Akaike's FPE(P) = RSS/M (M + P)/(M - P). ``bic``: Schwarz's criterion in the
        same units, RSS/M exp(P log(M) / M): a penalty of log M instead of ~2 per lag. Under
        sensor noise the pooled RSS keeps falling slowly past the convective delay (the
        Wiener filter of a noisy sensor is long), and FPE's minimum on that nearly flat tail
        lands far past the delay (P = 552-666 against 460 on the paper's flow at
        G/var(s) = 0.01); BIC stops at the delay.
    Returns
    -------
    P : int
    fpe : (P_max,) ndarray
        The criterion for P = 1..P_max (inf below P_min), relative to the variance of y.

    Notes
    -----
    With the Cholesky factor L of the Gram matrix and z = L^-1 Phi Y^T, the residual of the
    fit on the first P lags is ||Y||^2 - sum_{i<P} ||z_i||^2: all P at the cost of one fit.
    """
    u = np.atleast_2d(u)
    n_u, N = u.shape
    if not 1 <= P_min <= P_max < N:
        raise ValueError(f"fpe_horizon needs 1 <= P_min={P_min} <= P_max={P_max} < N={N}")
    Yr = y[:, P_max:]
    M = Yr.shape[1]
    L = _regularised_cholesky(inputs_gram(u, P_max, P_max), ridge)
    z = sla.solve_triangular(L, lagged_inputs(u, P_max, P_max) @ Yr.T, lower=True, check_finite=False)
    total = float(np.sum(Yr**2))
    rss = np.maximum(total - np.cumsum(np.sum(z**2, axis=1)), 0.0)[n_u - 1 :: n_u]  # whole lags
    P = np.arange(1, P_max + 1) * n_u  # parameters per output
    if criterion == "fpe":
        fpe = rss / M * (M + P) / np.maximum(M - P, 1) / max(total / M, np.finfo(float).tiny)
    elif criterion == "hq":
        fpe = rss / M * np.exp(2.0 * P * np.log(np.log(M)) / M) / max(total / M, np.finfo(float).tiny)
    elif criterion == "bic":
        fpe = rss / M * np.exp(P * np.log(M) / M) / max(total / M, np.finfo(float).tiny)
    else:
        raise ValueError(f"ident.horizon_criterion={criterion!r} is not one of {list(HORIZON_CRITERIA)}")
    fpe[: P_min - 1] = np.inf
    return int(np.argmin(fpe)) + 1, fpe


def cv_horizon(u: np.ndarray, u_clean: np.ndarray, y: np.ndarray, noise_variance: np.ndarray, P_min: int,
               P_max: int, ridge: float, folds: int = 2) -> tuple[int, np.ndarray]:
    """Past horizon of the noise-modelled fit by cross-validation on the measured inputs.

    The fit with the noise at its expected value (:mod:`dynobs.ident.noise`) has little
    variance from the noise, so a criterion whose penalty assumes an estimate as noisy as its
    residual (:func:`fpe_horizon`) stops short of the flow's delay; what limits its horizon
    is the sampling of the clean inputs' covariances over the record. The record's rows
    n >= P_max are split into ``folds`` contiguous parts; each part is predicted from the
    *measured* (noisy) inputs by the fit on the others, and the squared errors are summed.

    With L the Cholesky factor of the training Gram matrix, z = L^-1 Phi_t Y_t^T and
    V = L^-1 Phi_f (the held-out regressors), the prediction of the fit on the first P lags
    is z_P^T V_P (L lower triangular: the leading blocks of L^-1 are the inverses of the
    leading blocks of L), so the held-out error of every P comes from one factorisation:
    ||Y_f||^2 - 2 sum_{i<P} z_i . (V Y_f^T)_i + sum_{i,j<P} (z z^T)_ij (V V^T)_ij.

    Parameters
    ----------
    u, u_clean : (n_u, N) ndarray
        The inputs as measured and with their noise taken out.
    y : (n_y, N) ndarray
    noise_variance : (n_u,) ndarray
    P_min, P_max : int
        Range of lags searched.
    ridge : float
        Relative Tikhonov regularisation, as in :func:`markov_parameters`.
    folds : int

    Returns
    -------
    P : int
    err : (P_max,) ndarray
        Held-out squared error for P = 1..P_max relative to ||Y||^2 on the rows (inf below P_min).
    """
    u, u_clean = np.atleast_2d(u), np.atleast_2d(u_clean)
    n_u, N = u.shape
    if not 1 <= P_min <= P_max < N:
        raise ValueError(f"cv_horizon needs 1 <= P_min={P_min} <= P_max={P_max} < N={N}")
    rows = np.arange(P_max, N)
    if rows.size < 2 * folds:
        raise ValueError(f"cv_horizon: {rows.size} rows cannot be split in {folds} folds")
    Phi_c, Phi_m = lagged_inputs(u_clean, P_max, P_max), lagged_inputs(u, P_max, P_max)
    Yr = y[:, P_max:]
    err = np.zeros(P_max * n_u)
    for part in np.array_split(np.arange(rows.size), folds):
        train = np.ones(rows.size, bool)
        train[part] = False
        Pc, Yt = Phi_c[:, train], Yr[:, train]
        G = add_input_noise(Pc @ Pc.T, noise_variance, Yt.shape[1])
        L = _regularised_cholesky(G, ridge)
        z = sla.solve_triangular(L, Pc @ Yt.T, lower=True, check_finite=False)  # (P_max n_u, n_y)
        V = sla.solve_triangular(L, Phi_m[:, part], lower=True, check_finite=False)
        Yf = Yr[:, part]
        cross = np.cumsum(np.sum(z * (V @ Yf.T), axis=1))
        T = (z @ z.T) * (V @ V.T)
        quad = np.cumsum(2.0 * np.sum(np.tril(T, -1), axis=1) + np.diag(T))  # sum over the leading blocks
        err += float(np.sum(Yf**2)) - 2.0 * cross + quad
    err = err[n_u - 1 :: n_u] / max(float(np.sum(Yr**2)), np.finfo(float).tiny)  # whole lags
    err[: P_min - 1] = np.inf
    return int(np.argmin(err)) + 1, err


def markov_parameters(u: np.ndarray, y: np.ndarray, P: int, ridge: float,
                      Kinv: np.ndarray | None = None, noise_variance: np.ndarray | None = None) -> MarkovFit:
    """Least-squares FIR h_1..h_P of y on the past of the scalar input u (rows n = P..N-1).

    Parameters
    ----------
    u : (n_u, N) ndarray
        The inputs (the sensor s; several sensors; (s, u) for the control model (6.1)).
    y : (n_y, N) ndarray
    P : int
        Number of Markov parameters (the past horizon), each (n_y, n_u).
    ridge : float
        Relative Tikhonov regularisation: ridge * mean(diag(G)) is added to the Gram matrix G
        (equivalently, white noise of variance ridge * var(s) on the regressors).
    Kinv : (P, P) ndarray, optional
        The inverse prior covariance of the taps (:mod:`dynobs.ident.regularization`): then
        ridge * mean(diag(G)) * Kinv is added instead.
    noise_variance : (n_u,) ndarray, optional
        White noise of each input at its expected value (:func:`add_input_noise`), ``u`` being
        the clean inputs: the fit of the noisy inputs averaged over the noise, and ``chol`` the
        noisy inputs' covariance (:mod:`dynobs.ident.noise`).

    Returns
    -------
    MarkovFit
    """
    u = np.atleast_2d(u)
    N = u.shape[1]
    M = N - P
    if not 1 <= P < N:
        raise ValueError(f"ident.past_horizon={P} must lie in [1, n_snap={N})")
    L = _regularised_cholesky(add_input_noise(inputs_gram(u, P, P), noise_variance, M), ridge, Kinv)
    rhs = lagged_inputs(u, P, P) @ y[:, P:].T  # (P n_u, n_y)
    H = sla.cho_solve((L, True), rhs, check_finite=False).T
    return MarkovFit(H, L / np.sqrt(M), M)
