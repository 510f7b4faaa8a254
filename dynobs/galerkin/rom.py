"""The Galerkin reduced-order model and its Kalman filter (§3 of [1]).

From the full linear system dx/dt = A x + f w(t), s = C x + g (Eq. 2.2 discretised):

1. POD of the impulse response of w over the whole computational domain in the
   energy inner product <a, b> = (Q a)^T diag(q) (Q b), Q the map from the state to
   the velocity and q the quadrature weights: the snapshots approximate the
   controllability Gramian (Barbagallo, Sipp & Schmid 2009), :func:`impulse_pod`;
2. projection onto the first k modes (Eq. 3.1), :func:`project`:
   A'_w,ij = <Phi_i, A Phi_j>, B'_w,i = <Phi_i, f>, C'_i = C Phi_i;
3. exact zero-order-hold discretisation over the sampling interval (Eq. 3.2),
   :func:`discretise`: A_w = exp(A'_w dt), B_w = int_0^dt exp(A'_w (dt - tau)) B'_w dtau;
4. the Kalman predictor (3.3)-(3.4) with the noise covariance of the simulation,
   :func:`kalman_gain`, by SciPy's DARE (:func:`dynobs.kalman.kalman_predictor`) or by
   python-control's ``dlqe``.

The POD is written here rather than with :func:`dynobs.pod.compute_pod` because its
inner product is not diagonal in the state (streamfunction) variables and the modes
are needed as states, not as velocity fields. If the noise of one sampling interval is
drawn on ``n_sub`` sub-intervals (the Ginzburg–Landau solver), B_w has one column per
sub-interval.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
Barbagallo, Sipp & Schmid, J. Fluid Mech. 641 (2009).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..ident import spectral_radius
from ..kalman import kalman_predictor
from ..observer import run_observer
from ..sources.base import FullSystem

from .config import RICCATI

#: POD eigenvalues below this fraction of the first are numerically zero
RANK_TOL = 1e-12


@dataclass(frozen=True)
class ImpulsePOD:
    """POD modes of the impulse response, orthonormal in the energy inner product.

    Attributes
    ----------
    modes : (n, k) ndarray
        Phi as states; <Phi_i, Phi_j> = delta_ij.
    eigenvalues : (m,) ndarray
        Eigenvalues of the snapshot correlation matrix, decreasing.
    n_snap : int
        Snapshots used.
    """

    modes: np.ndarray
    eigenvalues: np.ndarray
    n_snap: int

    @property
    def rank(self) -> int:
        """Number of numerically non-zero eigenvalues (the largest usable k)."""
        return int(np.sum(self.eigenvalues > RANK_TOL * self.eigenvalues[0]))


def impulse_pod(full: FullSystem, X: np.ndarray, k: int, *, gram: np.ndarray | None = None,
                rank_tol: float = RANK_TOL) -> ImpulsePOD:
    """POD of state snapshots X (n, m) in the energy inner product (method of snapshots).

    1. K = X^T H X / m with H the Gram operator (:meth:`FullSystem.energy_apply`),
       or ``gram / m`` if the m x m matrix X^T H X is given;
    2. K v_i = lambda_i v_i, decreasing;
    3. Phi_i = X v_i / sqrt(m lambda_i), so <Phi_i, Phi_j> = delta_ij;
    4. each mode's entry of largest magnitude made positive (repeatable signs).

    Raises ``ValueError`` naming ``galerkin.k`` if k exceeds the numerical rank.
    """
    X = np.asarray(X, dtype=float)
    m = X.shape[1]
    K = (X.T @ full.energy_apply(X) if gram is None else np.asarray(gram)) / m
    lam, V = np.linalg.eigh(0.5 * (K + K.T))
    lam, V = lam[::-1], V[:, ::-1]
    rank = int(np.sum(lam > rank_tol * lam[0]))
    if not 1 <= k <= rank:
        raise ValueError(
            f"galerkin.k={k} exceeds the numerical rank {rank} of the {m} impulse-response snapshots; "
            "lower galerkin.k or use more snapshots (galerkin.impulse_stride, galerkin.impulse_length)"
        )
    Phi = X @ (V[:, :k] / np.sqrt(m * lam[:k]))
    Phi *= np.sign(Phi[np.argmax(np.abs(Phi), axis=0), np.arange(k)])
    return ImpulsePOD(Phi, lam, m)


@dataclass(frozen=True)
class ContinuousROM:
    """dX/dt = A' X + B' w, s = C' X (Eq. 3.1): A (k, k), B (k,), C (1, k)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray

    def truncate(self, k: int) -> ContinuousROM:
        """The model on the first k modes (a Galerkin projection on nested modes is nested)."""
        return ContinuousROM(self.A[:k, :k], self.B[:k], self.C[:, :k])

    @property
    def max_real_eigenvalue(self) -> float:
        """Largest growth rate of A' (< 0: the continuous model is stable)."""
        return float(np.linalg.eigvals(self.A).real.max())

    @property
    def stability(self) -> str:
        """``stable``, ``marginal`` (growth rate within 1e-8 of the spectrum's scale of zero) or ``unstable``.

        Marginal models are the rule on the leading modes of an impulse response that has
        decayed: with B' ~ 0 there, the Lyapunov equation of the snapshots makes
        Lambda A' + A'^T Lambda ~ 0, so the eigenvalues of A' lie on the imaginary axis.
        """
        lam = np.linalg.eigvals(self.A)
        g, tol = lam.real.max(), 1e-8 * np.abs(lam).max()
        return "stable" if g < -tol else ("marginal" if g <= tol else "unstable")


def project(full: FullSystem, Phi: np.ndarray) -> ContinuousROM:
    """Galerkin projection onto W-orthonormal modes Phi (n, k) (Eq. 3.1).

    A'_ij = <Phi_i, A Phi_j>, B'_i = <Phi_i, f>, C'_i = C Phi_i.
    """
    HPhi = full.energy_apply(Phi)
    A = HPhi.T @ full.apply_A(Phi)  # A'_w,ij = <Phi_i, A Phi_j>  (3.1)
    B = HPhi.T @ full.f  # B'_w,i = <Phi_i, F_w>
    C = np.atleast_2d(full.C_s @ Phi)  # C'_i = C Phi_i
    return ContinuousROM(A, B, C)


@dataclass(frozen=True)
class DiscreteROM:
    """X(n+1) = A_w X(n) + B_w w(n), s(n) = C X(n) + g(n) (Eq. 3.2).

    A_w (k, k); B_w (k, n_sub), column j for the noise held on sub-interval j.
    """

    A_w: np.ndarray
    B_w: np.ndarray
    C: np.ndarray

    @property
    def rho(self) -> float:
        """Spectral radius of A_w (< 1: the model is stable)."""
        return spectral_radius(self.A_w)


def discretise(rom: ContinuousROM, dt: float, n_sub: int = 1) -> DiscreteROM:
    """Exact zero-order hold over ``dt`` with the input held on ``n_sub`` sub-intervals (Eq. 3.2).

    exp([[A' h, B' h], [0, 0]]) = [[exp(A' h), int_0^h exp(A' tau) dtau B'], [0, 1]], h = dt/n_sub;
    A_w = exp(A' h)^n_sub and column j of B_w is exp(A' h)^(n_sub-1-j) int_0^h exp(A' tau) B' dtau.
    """
    k = rom.A.shape[0]
    h = dt / n_sub
    aug = np.zeros((k + 1, k + 1))
    aug[:k, :k], aug[:k, k] = rom.A * h, rom.B * h
    E = sla.expm(aug)
    A_h, gamma = E[:k, :k], E[:k, k]
    B_w = np.empty((k, n_sub))
    for j in range(n_sub - 1, -1, -1):  # the last sub-interval's input is not propagated further
        B_w[:, j] = gamma
        gamma = A_h @ gamma
    return DiscreteROM(np.linalg.matrix_power(A_h, n_sub), B_w, rom.C)  # A_w = exp(A' dt)


def kalman_gain(A: np.ndarray, B_w: np.ndarray, C: np.ndarray, W: float, G: float,
                method: str = "scipy") -> np.ndarray:
    """Predictor gain L of (3.4) for noise covariance W I and sensor noise G.

    ``scipy``: :func:`dynobs.kalman.kalman_predictor`; ``control``: ``control.dlqe``, whose
    estimator x_e(n+1) = A x_e(n) + L (y(n) - C x_e(n)) is the same predictor (3.3).
    """
    if method == "scipy":
        return kalman_predictor(A, B_w, C, W, G)
    if method == "control":
        import control

        Q = W * (B_w @ B_w.T)
        Q = 0.5 * (Q + Q.T)  # dlqe checks the symmetry of G QN G^T to machine epsilon: pass G = I, QN = Q
        R = G if G > 0 else 1e-12 * float(np.trace(C @ Q @ C.T))
        L, _, _ = control.dlqe(A, np.eye(A.shape[0]), C, Q, np.atleast_2d(R))
        return np.asarray(L)
    raise ValueError(f"galerkin.riccati={method!r} is not one of {list(RICCATI)}")


@dataclass(frozen=True)
class GalerkinObserver:
    """The Galerkin-Kalman observer X_e(n+1) = A_s X_e(n) + L s(n), A_s = A_w - L C (Eq. 3.3).

    Attributes
    ----------
    Phi : (n, k)
        Modes (states).
    rom : DiscreteROM
    L : (k, 1)
    A_s : (k, k)
    eigenvalues : (m,)
        POD eigenvalues of the impulse response.
    growth_rate : float
        Largest real part of the eigenvalues of A'_w (< 0: the Galerkin model is stable, §3.3).
    """

    Phi: np.ndarray
    rom: DiscreteROM
    L: np.ndarray
    A_s: np.ndarray
    eigenvalues: np.ndarray
    growth_rate: float

    @property
    def rho_A_s(self) -> float:
        """Spectral radius of the observer's A_s (< 1 whenever the Riccati equation has its stabilising solution)."""
        return spectral_radius(self.A_s)

    def estimate(self, s: np.ndarray) -> np.ndarray:
        """X_e (k, n_time) driven by ``s`` from X_e = 0 (Eq. 3.3)."""
        return run_observer(self.A_s, self.L, s)


def galerkin_observer(full: FullSystem, Phi: np.ndarray, *, G: float | None = None, method: str = "scipy",
                      eigenvalues: np.ndarray | None = None, projected: ContinuousROM | None = None
                      ) -> GalerkinObserver:
    """Project (3.1), discretise (3.2) and filter (3.3)-(3.4) on the modes Phi (n, k).

    ``G`` defaults to the simulation's sensor-noise variance ``full.G``; ``projected`` is
    the projection (3.1) on Phi if already computed.
    """
    cont = project(full, Phi) if projected is None else projected
    rom = discretise(cont, full.dt, full.n_sub)
    L = kalman_gain(rom.A_w, rom.B_w, rom.C, full.noise_var, full.G if G is None else G, method)
    A_s = rom.A_w - L @ rom.C  # the observer's evolution matrix (3.3)
    lam = np.array([]) if eigenvalues is None else eigenvalues
    return GalerkinObserver(Phi, rom, L, A_s, lam, cont.max_real_eigenvalue)
