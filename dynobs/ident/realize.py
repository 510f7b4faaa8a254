"""A stable realization of order n from Markov parameters h_1..h_P.

Take the full block-Hankel matrix of the FIR, zero-padded below (block (i, a) = h_{i+a+1},
zero when i + a + 1 > P: the FIR has no Markov parameter beyond P), weight its columns
(the past inputs) by a square root W of the input covariance R = W W^T, and keep its n
leading left singular directions:

    H_full W = U Sigma V^T,   O = H_full W V_n Sigma_n^{-1/2}  (extended observability),
    A = O^+ S O,   C = first block row of O,   B = first block column of O^+ H_full,

S the block shift (S O drops the first block row of O and appends a zero block).

Why it is stable. A = (O^T O)^{-1} O^T S O; for A v = lambda v with O v = x,
lambda ||x||^2 = <x, S x>, so |lambda| <= ||S x|| / ||x|| <= 1, and |lambda| = 1 would need
S x = lambda x, impossible for the nilpotent shift unless x = 0. Hence rho(A) < 1 for any
data and any order, with no pole moved: this is the zero-block extension of the shift
equation (Maciejowski 1995), which here costs no accuracy because the zeros it appends are
the FIR's own (h_j = 0 for j > P), not a truncation of a longer observability matrix.

Why the weighting. With W = I the state would be the one that matters for white inputs;
the sensor signal is narrow-band (the Tollmien-Schlichting band), so the state must be the
one that matters for the actual input: weighting by the input covariance is the
Hankel-matrix form of PI-MOESP's weighting of the future outputs by the past inputs
(the right factor of L_32 in Eq. (A 15) of [1]). Without it the output matrix C of the
paper's flow has condition number ~1e10 and the observer in POD coordinates (C A C^-1) is
lost to round-off; with it ~1e7, of which ~1e5 is the spread of the POD amplitudes.

Cost. Everything is done on P x P matrices: H_full^T H_full = Q with
Q[a, b] = sum_{i>=0} <h_{a+i+1}, h_{b+i+1}> (cumulative sums along the diagonals of H^T H),
O^T S O from the same sums shifted by one column, and only the n leading eigenvectors of
W^T Q W are computed.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
Maciejowski, Guaranteed stability with subspace methods, Syst. Control Lett. 26 (1995).
Kung, A new identification and model reduction algorithm via singular value
decomposition, 12th Asilomar Conf. (1978).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla


@dataclass(frozen=True)
class Realization:
    """x(n+1) = A x(n) + B u(n), y(n) = C x(n).

    Attributes
    ----------
    A : (n, n), B : (n, n_u), C : (n_y, n)
    hankel_singular_values : (n,) ndarray
        Leading singular values of the weighted Hankel matrix, descending.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    hankel_singular_values: np.ndarray


def hankel_gram(H: np.ndarray, n_u: int = 1) -> np.ndarray:
    """Q ((P+1) n_u, (P+1) n_u), block [a, b] = sum_{i>=0} h_{a+i+1}^T h_{b+i+1} (zero beyond P);
    H (n_y, P n_u) with h_j = H[:, (j-1) n_u : j n_u].

    Q[a, b] = (H^T H)[a, b] + Q[a+1, b+1] (blocks): one block row per step, from the last.
    """
    if n_u == 1:
        P = H.shape[1]
        G = H.T @ H
        Q = np.zeros((P + 1, P + 1))
        for a in range(P - 1, -1, -1):
            Q[a, a:P] = G[a, a:] + Q[a + 1, a + 1 : P + 1]
        iu = np.triu_indices(P + 1, 1)
        Q[iu[1], iu[0]] = Q[iu]
        return Q
    m = n_u
    P = H.shape[1] // m
    G = H.T @ H
    Q = np.zeros(((P + 1) * m, (P + 1) * m))
    for a in range(P - 1, -1, -1):
        r = slice(a * m, (a + 1) * m)
        Q[r, a * m : P * m] = G[r, a * m :] + Q[(a + 1) * m : (a + 2) * m, (a + 1) * m : (P + 1) * m]
        Q[a * m : P * m, r] = Q[r, a * m : P * m].T
    return Q


def stable_realization(H: np.ndarray, n: int, W: np.ndarray | None = None, n_u: int = 1) -> Realization:
    """Order-n realization of the FIR H = [h_1 .. h_P] (n_y, P) with rho(A) < 1 (module docstring).

    Parameters
    ----------
    H : (n_y, P n_u) ndarray
        Markov parameters, h_j = H[:, (j-1) n_u : j n_u].
    n : int
        Order, 1 <= n <= P n_u.
    W : (P n_u, P n_u) ndarray, optional
        Square root of the input covariance (any W with W W^T = R); identity if None.
    n_u : int
        Inputs (the block shift moves by n_u columns; the stability argument is unchanged).

    Returns
    -------
    Realization
    """
    n_y, P = H.shape  # P: columns, P n_u
    if not 1 <= n <= P:
        raise ValueError(f"ident.order={n} must lie in [1, past_horizon * n_inputs={P}]; raise ident.past_horizon")
    W = np.eye(P) if W is None else W
    Q = hankel_gram(H, n_u)
    Q0, Qs = Q[:P, :P], Q[:P, n_u:]  # H_full^T H_full and H_full^T S H_full
    Mw = W.T @ Q0 @ W  # (H_full W)^T (H_full W)
    lam, V = sla.eigh(Mw, subset_by_index=[P - n, P - 1], check_finite=False)
    lam, V = lam[::-1], V[:, ::-1]
    if lam[-1] <= lam[0] * 1e-13:
        raise ValueError(f"ident.order={n} exceeds the rank of the weighted Hankel matrix; lower ident.order")
    sv = np.sqrt(lam)  # Hankel singular values Sigma
    T = (W @ V) / np.sqrt(sv)  # O = H_full T, O^T O = T^T Q0 T = Sigma up to round-off
    OtO = T.T @ Q0 @ T
    A = np.linalg.solve(OtO, T.T @ Qs @ T)  # (O^T O)^-1 O^T S O: rho < 1 for any full-rank T
    C = H @ T  # first block row of O
    B = np.linalg.solve(OtO, T.T @ Q0[:, :n_u])  # first block column of O^+ H_full
    return Realization(A, B, C, sv)


#: largest condition number of C (outputs in units of their standard deviation), see :func:`condition_output`
MAX_OUTPUT_COND = 1e6


def condition_output(C: np.ndarray, scale: np.ndarray, max_cond: float = MAX_OUTPUT_COND) -> tuple[np.ndarray, int]:
    """C with the singular values of diag(1/scale) C floored at 1/max_cond of the largest.

    The observer in POD coordinates needs C invertible (A~_s = C A C^-1, §4.3 of [1]), and
    A~_s is computed in floating point with a relative error ~ eps cond(C). When the
    learning record determines fewer than k output directions (short sections: N_snap = 750
    on the paper's flow gives cond 1e10 and rho(A~_s) = 1.04 for rho(A) = 0.997), the weak
    singular values are raised to the floor. This changes the model output only along
    directions whose predicted amplitude was below 1/max_cond of an output's standard
    deviation, and nothing when C is well conditioned (cond ~1e4 at N_snap >= 1500).

    Parameters
    ----------
    C : (n_y, n) ndarray, n_y = n
    scale : (n_y,) ndarray
        Standard deviations of the outputs (> 0).
    max_cond : float

    Returns
    -------
    C : ndarray
    n_floored : int
        Singular values raised.
    """
    Cn = C / scale[:, None]
    U, S, Vt = np.linalg.svd(Cn)
    floor = S[0] / max_cond
    n_floored = int(np.sum(S < floor * (1.0 - 1e-9)))  # at the floor within rounding: already floored
    if n_floored == 0:
        return C, 0
    return scale[:, None] * ((U * np.maximum(S, floor)) @ Vt), n_floored
