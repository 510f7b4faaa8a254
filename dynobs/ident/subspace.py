"""MOESP-type subspace identification (``ident.method=subspace``), Eqs. (A 7)-(A 18) of [1].

The paper's route: N4SID-type identification from s to Y. Kept for comparison with the
default :mod:`dynobs.ident.markov`; on the paper's flow it needs ``stabilize`` because its
A is unstable (see below).

Why the instruments matter here. s is a measurement of the flow, not an exogenous
input: the best causal estimate of Y(n) from s(0..n-1) is the Kalman filter (3.3) of
the true system, whose error is orthogonal to the *past* of s but correlated with its
*future*. With past outputs among the instruments (N4SID, PO-MOESP), the identified A
is the one-step predictor of the joint (s, Y) process, excellent one step ahead and
unstable when the model is driven by s alone. With past *inputs* only (PI-MOESP,
Verhaegen 1993) the bias is smaller but remains: the projection onto the orthogonal
complement of the *future* inputs U_f assumes the output error uncorrelated with U_f,
which the Wiener-filter error is not, and A comes out unstable on the paper's flow
(15 poles outside the unit circle, spectral radius 1.23 at k = 90, N_snap = 2000).

Algorithm (:func:`identify_subspace`):

1. block-Hankel matrices U_p, U_f, Y_f (and Y_p) of past horizon p and
   future horizon f, Eqs. (A 7b), (A 10);
2. LQ factorisation of [U_f; Z; Y_f], Z the instruments; the block L_32 is
   Y_f Pi_{U_f}^perp Z^T (A 13)-(A 15) up to an invertible factor, computed as
   Y_f Q_Z from an economic QR of [U_f; Z]^T;
3. SVD of L_32, order n, extended observability matrix O_f = U_1 S_1^{1/2}
   (A 16)-(A 17);
4. C = first block row of O_f, A from its shift invariance (A 18);
5. optionally reflect or clip unstable poles into the unit disc (``stabilize``);
6. B (, D, x0) by linear least squares on the *simulated* output
   (:func:`dynobs.ident.refit.fit_input_matrices`).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
Van Overschee & De Moor, Subspace identification for linear systems (1996).
Verhaegen & Verdult, Filtering and system identification (2007), ch. 9.
"""

from __future__ import annotations

import logging
import warnings

import numpy as np
import scipy.linalg as sla

from .model import StateSpace
from .refit import fit_input_matrices

__all__ = ["INSTRUMENTS", "STABILIZE", "block_hankel", "max_past_horizon", "estimate_delay", "identify_subspace",
           "stabilize_poles"]

log = logging.getLogger(__name__)

from .config import INSTRUMENTS, STABILIZE
from .horizons import subspace_max_past


def block_hankel(x: np.ndarray, start: int, rows: int, cols: int) -> np.ndarray:
    """Block-Hankel matrix of a signal (n_x, N): block (i, j) = x[:, start + i + j].

    Returns ``(rows * n_x, cols)``.
    """
    n_x = x.shape[0]
    idx = start + np.arange(rows)[:, None] + np.arange(cols)[None, :]
    return x[:, idx].transpose(1, 0, 2).reshape(rows * n_x, cols)


def max_past_horizon(n_samples: int, future_horizon: int, n_u: int, n_y: int, margin: float = 1.1) -> int:
    """Largest past horizon p (past-input instruments) whose Hankel matrices keep
    ``margin`` times more columns than [U_f; U_p] has rows: N - p - f + 1 >= margin (p + f) n_u,
    and at most N/3 (``n_y`` is accepted for symmetry; the outputs do not constrain p).

    The default past horizon is the estimated delay capped by this and by N/3
    (:func:`dynobs.ident.horizons.subspace_max_past`, where the rule lives).
    """
    return subspace_max_past(n_samples, future_horizon, n_u, margin)


def estimate_delay(u: np.ndarray, y: np.ndarray, max_lag: int, tol: float = 0.05) -> int:
    """Lag (samples) after which the cross-covariance of y(n) with u(n-j) has decayed.

    The norm over outputs of E[y(n) u(n-j)] is computed for j = 0..max_lag;
    the delay is the largest lag where it still exceeds ``tol`` times its peak.
    Used as the default past horizon: the sensor-to-downstream convective delay.
    """
    u0 = u[0] - u[0].mean()
    yc = y - y.mean(axis=1, keepdims=True)
    N = u0.size
    nfft = int(2 ** np.ceil(np.log2(2 * N)))
    U = np.fft.rfft(u0, nfft)
    Yf = np.fft.rfft(yc, nfft, axis=1)
    xc = np.fft.irfft(Yf * np.conj(U), nfft, axis=1)[:, : max_lag + 1]  # E[y(n) u(n-j)]
    env = np.sqrt((xc**2).sum(axis=0))
    above = np.flatnonzero(env > tol * env.max())
    return int(above[-1]) if above.size else 1


def identify_subspace(
    u: np.ndarray,
    y: np.ndarray,
    order: int,
    *,
    past_horizon: int,
    future_horizon: int,
    instruments: str = "past_inputs",
    feedthrough: bool = False,
    stabilize: str = "none",
    estimate_x0: bool = True,
    instrument_energy: float | None = None,
) -> StateSpace:
    """Subspace identification of a state-space model from input–output data.

    Parameters
    ----------
    u : ndarray, shape (n_u, N)
        Inputs (here the sensor s).
    y : ndarray, shape (n_y, N)
        Outputs (here the POD coefficients Y).
    order : int
        Model order n.
    past_horizon : int
        p, block rows of the past Hankel matrices; needs p * n_u >= n for
        ``instruments="past_inputs"``.
    future_horizon : int
        f, block rows of the future Hankel matrices; needs (f - 1) * n_y >= n.
    instruments : {"past_inputs", "past_inputs_outputs"}
    feedthrough : bool
        Estimate D; if False, D = 0 (the paper's choice).
    stabilize : {"none", "reflect", "clip"}
        What to do with poles outside the unit circle before B is fitted:
        keep them, reflect them to 1/conj(lambda), or clip their modulus to 0.999.
    estimate_x0 : bool
        Fit the initial state of the data together with B.
    instrument_energy : float in (0, 1], optional
        Replace the past-input instruments U_p by their leading principal
        components holding this fraction of their energy (a reduced-rank
        instrument: the sensor signal is narrow-band, so most directions of its
        past carry little but noise). None keeps all p n_u rows.

    Returns
    -------
    StateSpace

    Notes
    -----
    Implements Eqs. (A 7)–(A 18) of [1] with the LQ formulation of MOESP.
    """
    u = np.atleast_2d(np.asarray(u, dtype=float))
    y = np.atleast_2d(np.asarray(y, dtype=float))
    n_u, N = u.shape
    n_y = y.shape[0]
    p, f, n = int(past_horizon), int(future_horizon), int(order)
    if y.shape[1] != N:
        raise ValueError(f"u has {N} samples but y has {y.shape[1]}")
    if instruments not in INSTRUMENTS:
        raise ValueError(f"ident.instruments={instruments!r} is not one of {INSTRUMENTS}")
    if stabilize not in STABILIZE:
        raise ValueError(f"ident.stabilize={stabilize!r} is not one of {STABILIZE}")
    if n < 1:
        raise ValueError(f"ident.order={n} must be >= 1")
    if f < 2 or (f - 1) * n_y < n:
        raise ValueError(
            f"ident.future_horizon={f} too short: need (f-1)*n_outputs >= order "
            f"({n_y} outputs, order {n}); raise ident.future_horizon"
        )
    n_z = p * n_u + (p * n_y if instruments == "past_inputs_outputs" else 0)
    if n_z < n:
        raise ValueError(
            f"ident.past_horizon={p} too short: the instruments have {n_z} rows "
            f"< order {n}; raise ident.past_horizon to at least {int(np.ceil(n / n_u))}"
        )
    M = N - p - f + 1
    if M <= n_z + f * n_u:
        raise ValueError(
            f"ident.n_snap={N} samples are too few for past_horizon={p}, future_horizon={f}: "
            f"{M} Hankel columns <= {n_z + f * n_u} rows of [U_f; instruments]; "
            "use more samples or shorter horizons"
        )
    # step 1: Hankel matrices (A 7b), (A 10)
    Uf = block_hankel(u, p, f, M)
    Yf = block_hankel(y, p, f, M)
    Up = block_hankel(u, 0, p, M)
    if instrument_energy is not None:
        if not 0.0 < instrument_energy <= 1.0:
            raise ValueError(f"ident.instrument_energy={instrument_energy} must lie in (0, 1]")
        ev, P = np.linalg.eigh(Up @ Up.T)
        ev, P = ev[::-1], P[:, ::-1]
        r = int(np.searchsorted(np.cumsum(ev) / ev.sum(), instrument_energy) + 1)
        r = max(r, n)  # the instruments must keep at least the model order
        Up = P[:, :r].T @ Up
        n_z = r + (p * n_y if instruments == "past_inputs_outputs" else 0)
    Z = [Up]
    if instruments == "past_inputs_outputs":
        Z.append(block_hankel(y, 0, p, M))
    # step 2: LQ factorisation of [U_f; Z; Y_f]; only its block L_32 is needed, and
    # L_32 = Y_f Q_Z with Q = [Q_U, Q_Z] the orthonormal rows of [U_f; Z] (economic QR),
    # so Y_f never enters the factorisation (cheaper, and M may be smaller than its rows)
    W = np.vstack([Uf, *Z])
    Q = sla.qr(W.T, mode="economic", overwrite_a=True, check_finite=False)[0]
    L32 = (Yf @ Q[:, f * n_u :]) / np.sqrt(M)
    # step 3: SVD (A 16) and O_f (A 17)
    Us, sv, _ = np.linalg.svd(L32, full_matrices=False)
    if sv.size < n or sv[n - 1] <= sv[0] * 1e-12:
        raise ValueError(
            f"ident.order={n} exceeds the rank of the data projection "
            f"({int((sv > sv[0] * 1e-12).sum())}); lower ident.order"
        )
    Of = Us[:, :n] * np.sqrt(sv[:n])
    # step 4: C and A from the shift structure of O_f (A 18)
    C = Of[:n_y]
    A = np.linalg.lstsq(Of[:-n_y], Of[n_y:], rcond=None)[0]
    # step 5: stabilisation
    lam_raw = np.linalg.eigvals(A)
    rho_raw = float(np.abs(lam_raw).max())
    A = stabilize_poles(A, stabilize)
    n_stab = int(np.sum(np.abs(lam_raw) >= 1.0)) if stabilize != "none" else 0
    if n_stab:
        warnings.warn(
            f"the identified A had {n_stab} poles outside the unit circle (spectral radius "
            f"{rho_raw:.4f}); ident.stabilize={stabilize!r} moved them inside",
            RuntimeWarning,
            stacklevel=2,
        )
    # step 6: B, D, x0 by output-error least squares
    B, D, x0 = fit_input_matrices(A, C, u, y, feedthrough=feedthrough, estimate_x0=estimate_x0)
    return StateSpace(A, B, C, D, x0, sv, p, f, rho_raw, n_stab)


def stabilize_poles(A: np.ndarray, how: str, radius: float = 0.999) -> np.ndarray:
    """Move eigenvalues of A outside the unit circle inside it (real A kept real)."""
    if how == "none":
        return A
    lam, V = np.linalg.eig(A)
    bad = np.abs(lam) >= 1.0
    if not bad.any():
        return A
    if how == "reflect":
        lam[bad] = 1.0 / np.conj(lam[bad])
        lam[bad] *= np.minimum(1.0, radius / np.abs(lam[bad]))
    else:  # clip
        lam[bad] *= radius / np.abs(lam[bad])
    log.info("stabilised %d poles of the identified A (%s)", int(bad.sum()), how)
    return np.real(V @ np.diag(lam) @ np.linalg.inv(V))


