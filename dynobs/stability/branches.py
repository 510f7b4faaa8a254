"""Spatial eigenmodes followed along a branch: Newton refinement, TS selection, continuation.

The global spatial solve (:func:`dynobs.stability.orr_sommerfeld.spatial_eigenvalues`)
costs ~50 ms and carries spurious modes of the truncated domain, so it only *seeds*
the Tollmien--Schlichting (TS) mode, which is then refined and continued by Newton's
method on the bordered system [L(alpha) v = 0, v_ref^H v = 1] (quadratic convergence
to ~1e-12, ~1 ms per solve). The same bordered Jacobian gives the exact derivative
d alpha / d omega (hence the real-axis group velocity v_g = 1 / Re(d alpha / d omega))
and a tangent predictor for continuation. Mode identity along a continuation is
checked by eigenfunction overlap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .orr_sommerfeld import OrrSommerfeld, spatial_eigenvalues

@dataclass(frozen=True)
class SpatialMode:
    """One spatial eigenmode at real frequency omega (local units).

    Attributes
    ----------
    omega : float
        Real frequency (complex only if a complex one was passed to
        :func:`refine_spatial_mode`, e.g. for consistency checks).
    alpha : complex
        Wavenumber; -alpha.imag > 0 is spatial growth.
    dalpha_domega : complex
        Exact derivative along the branch; real-axis group velocity 1/Re(dalpha_domega).
    v : (m,) complex ndarray
        Eigenfunction, normalised to unit maximum modulus.
    n_iter : int
        Newton iterations used.
    """

    omega: float | complex
    alpha: complex
    dalpha_domega: complex
    v: NDArray
    n_iter: int

    @property
    def group_velocity(self) -> float:
        """Real-axis approximation v_g = 1 / (d alpha_r / d omega)."""
        return 1.0 / self.dalpha_domega.real


def refine_spatial_mode(op: OrrSommerfeld, omega: complex, alpha_guess: complex,
                        v_guess: NDArray | None = None, tol: float = 1e-11,
                        max_iter: int = 30) -> SpatialMode:
    """Newton's method on the bordered system [L(alpha) v = 0, r^H v = 1].

    Parameters
    ----------
    op : OrrSommerfeld
    omega : float or complex
        Frequency (real for the spatial problem proper).
    alpha_guess : complex
        Starting wavenumber.
    v_guess : (m,) ndarray, optional
        Starting eigenfunction (default: one step of inverse iteration).
    tol : float
        Stop when |delta alpha| <= tol * max(1, |alpha|).
    max_iter : int

    Returns
    -------
    SpatialMode

    Raises
    ------
    RuntimeError
        If Newton's method does not converge in ``max_iter`` iterations.
    """
    m = op.grid.y.size
    alpha = complex(alpha_guess)
    if v_guess is None:
        v = np.linalg.solve(op.matrix(alpha, omega), np.ones(m, dtype=complex))
    else:
        v = np.asarray(v_guess, dtype=complex).copy()
    v = v / v[np.argmax(np.abs(v))]
    ref = v / np.vdot(v, v)  # normalisation r^H v = 1
    J = np.zeros((m + 1, m + 1), dtype=complex)
    J[m, :m] = ref.conj()
    for it in range(1, max_iter + 1):
        L = op.matrix(alpha, omega)
        J[:m, :m] = L
        J[:m, m] = op.d_alpha(alpha, omega) @ v
        rhs = -np.concatenate([L @ v, [np.vdot(ref, v) - 1.0]])
        step = np.linalg.solve(J, rhs)
        v = v + step[:m]
        alpha = alpha + step[m]
        if abs(step[m]) <= tol * max(1.0, abs(alpha)):
            break
    else:
        raise RuntimeError(f"spatial Newton did not converge at omega={omega:.6g}, "
                           f"re={op.re:.6g} from alpha={alpha_guess}; last step {abs(step[m]):.2e}")
    # d/d omega of [L v = 0, r^H v = 1]:  J [dv; dalpha] = -[L_omega v; 0]
    L = op.matrix(alpha, omega)
    J[:m, :m] = L
    J[:m, m] = op.d_alpha(alpha, omega) @ v
    dz = np.linalg.solve(J, -np.concatenate([op.d_omega(alpha) @ v, [0.0]]))
    omega_out = complex(omega) if np.iscomplexobj(omega) else float(omega)
    return SpatialMode(omega=omega_out, alpha=complex(alpha), dalpha_domega=complex(dz[m]),
                       v=v / v[np.argmax(np.abs(v))], n_iter=it)


def select_ts_mode(alphas: NDArray, omega: float, c_range: tuple[float, float] = (0.2, 0.65)) -> complex:
    """Pick the Tollmien--Schlichting wavenumber from a global spatial spectrum.

    Downstream modes (alpha_r > 0) with phase speed omega/alpha_r in ``c_range`` and
    |alpha_i| < alpha_r / 2 are candidates (this removes the upstream modes, which have
    alpha_r ~ 0 and large -alpha_i, and the free-stream continuum, c ~ 1); the least
    damped candidate is the TS mode.

    Raises
    ------
    RuntimeError
        If no eigenvalue qualifies.
    """
    ok = alphas.real > 0.0
    c = np.full(alphas.shape, np.inf)
    c[ok] = omega / alphas.real[ok]
    cand = alphas[ok & (c > c_range[0]) & (c < c_range[1]) & (np.abs(alphas.imag) < 0.5 * alphas.real)]
    if cand.size == 0:
        raise RuntimeError(f"no Tollmien-Schlichting candidate at omega={omega:.6g} "
                           f"(phase speed in {c_range}); check the frequency range")
    return complex(cand[np.argmin(cand.imag)])


def ts_spatial_mode(op: OrrSommerfeld, omega: float) -> SpatialMode:
    """The TS spatial mode at ``omega``: global companion solve, selection, Newton polish."""
    return refine_spatial_mode(op, omega, select_ts_mode(spatial_eigenvalues(op, omega), omega))


def _overlap(a: NDArray, b: NDArray) -> float:
    return float(abs(np.vdot(a, b)) / (np.linalg.norm(a) * np.linalg.norm(b)))


def continue_spatial_mode(op: OrrSommerfeld, start: SpatialMode, omega: float,
                          min_overlap: float = 0.95, max_halvings: int = 30) -> SpatialMode:
    """Follow a spatial branch from ``start`` to ``omega`` (tangent predictor, adaptive steps).

    A step is accepted when the new eigenfunction overlaps the previous one by at least
    ``min_overlap`` (|<v1, v2>| / (|v1| |v2|)); otherwise it is halved, and after a
    success following a halving the step is doubled again.

    Raises
    ------
    RuntimeError
        If the step had to be halved more than ``max_halvings`` times.
    """
    mode = start
    remaining = omega - mode.omega
    h = remaining
    halvings = 0
    while abs(remaining) > 1e-15 * max(1.0, abs(omega)):
        target = omega if abs(h) >= abs(remaining) else mode.omega + h
        guess = mode.alpha + mode.dalpha_domega * (target - mode.omega)
        try:
            new = refine_spatial_mode(op, target, guess, mode.v)
            good = _overlap(new.v, mode.v) >= min_overlap
        except (RuntimeError, np.linalg.LinAlgError):
            good = False
        if good:
            mode, remaining = new, omega - new.omega
            h = np.sign(remaining) * min(abs(2.0 * h), abs(remaining)) if halvings else remaining
        else:
            halvings += 1
            if halvings > max_halvings:
                raise RuntimeError(f"lost the spatial branch between omega={mode.omega:.6g} and "
                                   f"{omega:.6g} at re={op.re:.6g}")
            h = 0.5 * (target - mode.omega)
    return mode


def track_spatial_branch(op: OrrSommerfeld, omegas: ArrayLike, seed: SpatialMode) -> list[SpatialMode]:
    """Modes of the branch through ``seed`` at each of ``omegas`` (any order).

    Continuation runs outward from the frequency nearest to the seed.
    """
    omegas = np.asarray(omegas, dtype=float)
    modes: list[SpatialMode | None] = [None] * omegas.size
    i0 = int(np.argmin(np.abs(omegas - seed.omega)))
    order = np.argsort(omegas)
    pos = int(np.where(order == i0)[0][0])
    modes[i0] = continue_spatial_mode(op, seed, omegas[i0])
    for direction in (1, -1):
        mode = modes[i0]
        j = pos + direction
        while 0 <= j < omegas.size:
            mode = continue_spatial_mode(op, mode, omegas[order[j]])
            modes[order[j]] = mode
            j += direction
    return modes  # type: ignore[return-value]
