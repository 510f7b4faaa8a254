"""Subspace identification of the dynamic observer (§4.3–4.4 and Appendix A of [1]).

The paper identifies, with N4SID, a model of the form (4.1)/(A 1) from the
input s(n) (the wall sensor) to the outputs Y(n) (the POD coefficients,
Eq. 4.2a), of order k with D = 0, and writes it in POD coordinates as the
observer (4.3): A~_s = C A C^-1, L~ = C B.

Why the instruments matter here. s is a measurement of the flow, not an
exogenous input: the best causal estimate of Y(n) from s(0..n-1) is the
Kalman filter (3.3) of the true system, whose error is orthogonal to the
*past* of s but correlated with its *future*. With past outputs among the
instruments (N4SID, PO-MOESP), the identified A is the one-step predictor of
the joint (s, Y) process, excellent one step ahead and unstable when the
model is driven by s alone. With past *inputs* only (PI-MOESP, Verhaegen
1993) and a past horizon at least as long as the convective delay from the
sensor to the downstream end of the window, the state is the Kalman state
(A 8) written in past s, and A is the observer's. Both are available:
``instruments="past_inputs"`` (default) or ``"past_inputs_outputs"``.

Algorithm (:func:`identify`):

1. block-Hankel matrices U_p, U_f, Y_f (and Y_p) of past horizon p and
   future horizon f, Eqs. (A 7b), (A 10);
2. LQ factorisation of [U_f; Z; Y_f], Z the instruments; the block L_32 is
   Y_f Pi_{U_f}^perp Z^T (A 13)–(A 15) up to an invertible factor, computed as
   Y_f Q_Z from an economic QR of [U_f; Z]^T;
3. SVD of L_32, order n, extended observability matrix O_f = U_1 S_1^{1/2}
   (A 16)–(A 17);
4. C = first block row of O_f, A from its shift invariance (A 18);
5. optionally reflect unstable poles into the unit disc (``stabilize``);
6. B (, D, x0) by linear least squares on the *simulated* output (the
   output-error step; exact for noiseless data, consistent for the observer
   problem because the simulated output depends on past s only), computed in
   the modal basis of A so that its cost is O(N n^2).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
Van Overschee & De Moor, Subspace identification for linear systems (1996).
Verhaegen & Verdult, Filtering and system identification (2007), ch. 9.
"""

from __future__ import annotations

import logging
import math
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .checks import require_finite

log = logging.getLogger(__name__)

INSTRUMENTS = ("past_inputs", "past_inputs_outputs")
STABILIZE = ("none", "reflect", "clip")
#: identification methods by ``ident.method`` (filled below)
METHODS: dict = {}


@dataclass
class IdentConfig:
    """``ident.*``: the learning section and the subspace algorithm."""

    method: str = "subspace"
    instruments: str = "past_inputs"  #: past_inputs (PI-MOESP) | past_inputs_outputs (PO-MOESP/N4SID)
    order: int | None = None  #: model order; None = pod.k (the paper's choice)
    past_horizon: int | None = None  #: p, in samples; None = estimated delay, capped by max_past_horizon (>= order)
    future_horizon: int = 5  #: f, in samples; (f - 1) * n_outputs >= order
    instrument_energy: float | None = None  #: keep the principal components of U_p holding this energy fraction
    stabilize: str = "reflect"  #: none | reflect | clip unstable poles before refitting B
    n_snap: int = 2000  #: length of the learning section, in samples
    section: int = 0  #: learning section i starts at t0 + i * dt_section
    t0: float = 2500.0
    dt_section: float = 500.0
    estimate_x0: bool = True

    def validate(self) -> None:
        """Raise ``ValueError`` naming the ``ident.*`` key of an invalid value."""
        require_finite(self, "ident")
        if self.method not in METHODS:
            raise ValueError(f"ident.method={self.method!r} is not one of {sorted(METHODS)}")
        if self.instruments not in INSTRUMENTS:
            raise ValueError(f"ident.instruments={self.instruments!r} is not one of {list(INSTRUMENTS)}")
        if self.stabilize not in STABILIZE:
            raise ValueError(f"ident.stabilize={self.stabilize!r} is not one of {list(STABILIZE)}")
        if self.order is not None and self.order < 1:
            raise ValueError(f"ident.order={self.order} must be >= 1 (or null for pod.k)")
        if self.past_horizon is not None and self.past_horizon < 1:
            raise ValueError(f"ident.past_horizon={self.past_horizon} must be >= 1 (or null: chosen from the data)")
        if self.future_horizon < 2:
            raise ValueError(f"ident.future_horizon={self.future_horizon} must be >= 2")
        if self.instrument_energy is not None and not 0.0 < self.instrument_energy <= 1.0:
            raise ValueError(f"ident.instrument_energy={self.instrument_energy} must lie in (0, 1] (or null)")
        if self.n_snap < 10:
            raise ValueError(f"ident.n_snap={self.n_snap} must be >= 10 samples (the paper uses 2000)")
        if self.section < 0:
            raise ValueError(f"ident.section={self.section} must be >= 0")
        if not (math.isfinite(self.t0) and self.t0 >= 0):
            raise ValueError(f"ident.t0={self.t0} must be a finite time >= 0")
        if not (math.isfinite(self.dt_section) and self.dt_section >= 0):
            raise ValueError(f"ident.dt_section={self.dt_section} must be a finite interval >= 0")


@dataclass(frozen=True)
class StateSpace:
    """x(n+1) = A x(n) + B u(n), y(n) = C x(n) + D u(n).

    Attributes
    ----------
    A : (n, n), B : (n, n_u), C : (n_y, n), D : (n_y, n_u)
    x0 : (n,) initial state of the learning data (zeros if not estimated)
    singular_values : (f * n_y,) of the weighted projection, for order selection
    past_horizon, future_horizon : int
    rho_raw : float
        Spectral radius of A as identified, before ``stabilize``.
    n_stabilized : int
        Number of poles moved inside the unit circle.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    x0: np.ndarray
    singular_values: np.ndarray
    past_horizon: int
    future_horizon: int
    rho_raw: float = float("nan")
    n_stabilized: int = 0

    @property
    def order(self) -> int:
        return self.A.shape[0]

    def markov(self, n: int) -> np.ndarray:
        """Markov parameters D, CB, CAB, ..., (n, n_y, n_u)."""
        out = [self.D]
        v = self.B
        for _ in range(n - 1):
            out.append(self.C @ v)
            v = self.A @ v
        return np.stack(out)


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

    The default past horizon is the estimated delay capped by this and by N/3.
    """
    f = future_horizon
    p = int((n_samples - f + 1 - margin * f * n_u) / (1 + margin * n_u))
    return max(0, min(p, n_samples // 3))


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


def identify(
    u: np.ndarray,
    y: np.ndarray,
    order: int,
    *,
    past_horizon: int,
    future_horizon: int,
    instruments: str = "past_inputs",
    feedthrough: bool = False,
    stabilize: str = "reflect",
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


def _fit_input_matrices_direct(A, C, u, y, feedthrough, estimate_x0):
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


def spectral_radius(A: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(A))))


METHODS["subspace"] = identify
