"""Local (parallel-flow) linear stability: Orr--Sommerfeld analysis of section 2.2 of [1].

Perturbations v(y) exp(i(alpha x - omega t)) of a parallel shear flow U(y) obey the
Orr--Sommerfeld equation

    i(alpha U - omega)(D^2 - alpha^2) v - i alpha U'' v - (D^2 - alpha^2)^2 v / Re = 0,

with v = Dv = 0 at the wall and in the far field (or at both channel walls).
Lengths are scaled by the local displacement thickness delta*(x) and velocities by
U_inf, Re = Re_{delta*}(x); conversion to the inlet units of [1] (delta_0*, U_inf)
uses delta*(x)/delta_0* = sqrt(1 + x/x0) from :mod:`dynobs.solver.baseflow`:
omega_inlet = omega_local / (delta*/delta_0*), alpha_inlet = alpha_local / (delta*/delta_0*).

Discretisation
--------------
Chebyshev collocation on the N-1 interior Gauss--Lobatto nodes with the clamped
interpolant v(xi) = (1 - xi^2) q(xi), q(+-1) = 0 (Trefethen 2000, ch. 14), so both
boundary conditions hold exactly and no spurious eigenvalues appear. The half line
is truncated at y_max and mapped with the algebraic map of Malik (1990),
y = a (1 + xi) / (b - xi), which puts half of the nodes below y_half.

Eigenvalue problems
-------------------
* Temporal (real or complex alpha, eigenvalue omega): the generalised eigenproblem
  A v = omega B v, B = D^2 - alpha^2, solved densely (``scipy.linalg.eig``).
* Spatial (real omega, eigenvalue alpha): the operator is a quartic matrix
  polynomial L(alpha) = sum_k alpha^k C_k; its global spectrum comes from the
  companion linearisation of size 4(N-1) (Bridges & Morris 1984); it seeds the
  Newton continuation of :mod:`dynobs.stability.branches`.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014), "A dynamic observer to
    capture and control perturbation energy in noise amplifiers".
[2] Orszag, J. Fluid Mech. 50 (1971) 689-703 (plane Poiseuille benchmark).
[3] Bridges & Morris, J. Comput. Phys. 55 (1984) 437-460 (spatial companion matrix).
[4] Malik, J. Comput. Phys. 86 (1990) 376-413 (algebraic mapping).
[5] Trefethen, Spectral Methods in MATLAB, SIAM (2000), programs 38-40.
[6] Gaster, J. Fluid Mech. 14 (1962) 222-224 (temporal/spatial transformation).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from dynobs.solver.baseflow import BlasiusSolution, blasius_similarity
from dynobs.solver.spectral import clamped_derivatives, malik_map, mapped_derivatives

from .config import check_n_cheb, check_positive

@dataclass(frozen=True)
class CollocationGrid:
    """Interior collocation nodes and clamped derivative matrices.

    Attributes
    ----------
    y : (m,) ndarray
        Interior nodes (m = n_cheb - 1), wall-normal coordinate.
    D1, D2, D4 : (m, m) ndarray
        First, second and fourth derivative of the interpolant that vanishes with
        its first derivative at both ends of the domain.
    """

    y: NDArray
    D1: NDArray
    D2: NDArray
    D4: NDArray


def _clamped_matrices(n: int) -> tuple[NDArray, list[NDArray]]:
    """Derivatives 1..4 of v = (1 - x^2) q, q(+-1) = 0, at the interior nodes
    (:func:`dynobs.solver.spectral.clamped_derivatives`)."""
    x, V = clamped_derivatives(n)
    return x[1:-1], [m[1:-1] for m in V[1:]]


def grid_channel(n_cheb: int) -> CollocationGrid:
    """Chebyshev grid on the channel y in [-1, 1] (walls at both ends).

    Parameters
    ----------
    n_cheb : int
        Polynomial degree N; the grid has N - 1 interior unknowns.
    """
    check_n_cheb(n_cheb)
    y, (E1, E2, _E3, E4) = _clamped_matrices(n_cheb)
    return CollocationGrid(y=y, D1=E1, D2=E2, D4=E4)


def grid_boundary_layer(n_cheb: int, y_max: float = 60.0, y_half: float = 3.0) -> CollocationGrid:
    """Mapped Chebyshev grid on [0, y_max] clustering nodes near the wall [4].

    Parameters
    ----------
    n_cheb : int
        Polynomial degree N (N - 1 interior unknowns).
    y_max : float
        Far-field truncation (in local displacement thicknesses).
    y_half : float
        Half of the nodes lie in [0, y_half]; requires 0 < y_half < y_max / 2.

    Raises
    ------
    ValueError
        For an invalid ``n_cheb``, ``y_max`` or ``y_half``.

    Notes
    -----
    The map and its chain rule are :func:`dynobs.solver.spectral.malik_map` and
    :func:`dynobs.solver.spectral.mapped_derivatives` (shared with the LNS solver).
    """
    check_n_cheb(n_cheb)
    if not (y_max > 0.0 and 0.0 < y_half < 0.5 * y_max):
        raise ValueError("need 0 < y_half < y_max/2 for the algebraic map; "
                         f"received y_max={y_max}, y_half={y_half}")
    xi, E = _clamped_matrices(n_cheb)
    y, s = malik_map(xi, y_max, y_half)
    D1, D2, _D3, D4 = mapped_derivatives([None, *E], s)
    return CollocationGrid(y=y, D1=D1, D2=D2, D4=D4)


@dataclass(frozen=True)
class OrrSommerfeld:
    """Discrete Orr--Sommerfeld operator for one profile and Reynolds number.

    Attributes
    ----------
    grid : CollocationGrid
    u, d2u : (m,) ndarray
        U and U'' at the interior nodes.
    re : float
        Reynolds number of the velocity and length scales of ``grid``.
    """

    grid: CollocationGrid
    u: NDArray
    d2u: NDArray
    re: float

    def with_re(self, re: float) -> "OrrSommerfeld":
        """The same profile at another Reynolds number."""
        check_positive("re", re)
        return dataclasses.replace(self, re=float(re))

    def matrix(self, alpha: complex, omega: complex) -> NDArray:
        """L(alpha, omega), whose null vectors are the Orr--Sommerfeld modes."""
        g = self.grid
        m = g.y.size
        L2 = g.D2 - alpha**2 * np.eye(m)
        L4 = g.D4 - 2.0 * alpha**2 * g.D2 + alpha**4 * np.eye(m)
        return (1j * (alpha * self.u - omega)[:, None] * L2
                - np.diag(1j * alpha * self.d2u) - L4 / self.re)

    def d_alpha(self, alpha: complex, omega: complex) -> NDArray:
        """Partial derivative dL/d alpha."""
        g = self.grid
        m = g.y.size
        L2 = g.D2 - alpha**2 * np.eye(m)
        return (1j * self.u[:, None] * L2 - np.diag(2j * alpha * (alpha * self.u - omega))
                - np.diag(1j * self.d2u) + 4.0 * alpha * L2 / self.re)

    def d_omega(self, alpha: complex) -> NDArray:
        """Partial derivative dL/d omega = -i (D^2 - alpha^2)."""
        return -1j * (self.grid.D2 - alpha**2 * np.eye(self.grid.y.size))


def _on_grid(name: str, profile: Callable[[NDArray], ArrayLike] | ArrayLike, y: NDArray) -> NDArray:
    values = np.asarray(profile(y) if callable(profile) else profile, dtype=float)
    if values.shape != y.shape:
        raise ValueError(f"{name} must be a callable of y or an array of the grid's shape "
                         f"{y.shape}; received shape {values.shape}")
    return values


def make_operator(grid: CollocationGrid, u: Callable[[NDArray], ArrayLike] | ArrayLike,
                  d2u: Callable[[NDArray], ArrayLike] | ArrayLike, re: float) -> OrrSommerfeld:
    """Orr--Sommerfeld operator of a generic profile.

    Parameters
    ----------
    grid : CollocationGrid
    u, d2u : callable or (m,) array_like
        U(y) and U''(y): callables evaluated at ``grid.y`` or values there.
    re : float
        Reynolds number in the units of ``grid`` (e.g. Re_{delta*}).

    Raises
    ------
    ValueError
        If ``re`` is not positive or a profile has the wrong shape.
    """
    check_positive("re", re)
    return OrrSommerfeld(grid=grid, u=_on_grid("u", u, grid.y), d2u=_on_grid("d2u", d2u, grid.y),
                         re=float(re))


def poiseuille_operator(re: float, n_cheb: int = 80) -> OrrSommerfeld:
    """Plane Poiseuille flow U = 1 - y^2 on [-1, 1], Re on centreline velocity and half width."""
    grid = grid_channel(n_cheb)
    return make_operator(grid, 1.0 - grid.y**2, np.full_like(grid.y, -2.0), re)


def blasius_operator(re: float, n_cheb: int = 80, y_max: float = 60.0, y_half: float = 3.0,
                     solution: BlasiusSolution | None = None) -> OrrSommerfeld:
    """Blasius profile in local displacement-thickness units.

    U(y) = f'(beta y), U''(y) = beta^2 f'''(beta y), beta = int (1 - f') d eta, so that
    the profile has unit displacement thickness and ``re`` is Re_{delta*}.
    """
    sol = blasius_similarity() if solution is None else solution
    beta = sol.displacement_constant
    grid = grid_boundary_layer(n_cheb, y_max, y_half)
    _f, fp, _fpp = sol(beta * grid.y)
    return make_operator(grid, fp, beta**2 * sol.fppp(beta * grid.y), re)


def temporal_eigenvalues(op: OrrSommerfeld, alpha: complex) -> NDArray:
    """All temporal eigenvalues omega at wavenumber ``alpha``, most unstable first.

    Solves A v = omega B v with A = alpha U B - alpha U'' + i (D^2 - alpha^2)^2 / Re,
    B = D^2 - alpha^2 (Orr--Sommerfeld divided by i). The phase speed is omega/alpha.
    """
    m = op.grid.y.size
    B = op.grid.D2 - alpha**2 * np.eye(m)
    L4 = op.grid.D4 - 2.0 * alpha**2 * op.grid.D2 + alpha**4 * np.eye(m)
    A = alpha * op.u[:, None] * B - np.diag(alpha * op.d2u) + 1j * L4 / op.re
    omega = sla.eigvals(A, B)
    omega = omega[np.isfinite(omega)]
    return omega[np.argsort(-omega.imag)]


def spatial_eigenvalues(op: OrrSommerfeld, omega: complex) -> NDArray:
    """All spatial eigenvalues alpha at frequency ``omega`` (companion matrix [3]).

    With w = (v, alpha v, alpha^2 v, alpha^3 v) the quartic L(alpha) v = 0,
    L = C0 + alpha C1 + alpha^2 C2 + alpha^3 C3 - alpha^4 I / Re, becomes the standard
    eigenproblem of the block companion matrix of size 4m.
    """
    g = op.grid
    m = g.y.size
    eye = np.eye(m)
    C0 = -1j * omega * g.D2 - g.D4 / op.re
    C1 = 1j * op.u[:, None] * g.D2 - np.diag(1j * op.d2u)
    C2 = 1j * omega * eye + 2.0 * g.D2 / op.re
    C3 = -1j * np.diag(op.u)
    comp = np.zeros((4 * m, 4 * m), dtype=complex)
    comp[: 3 * m, m:] = np.eye(3 * m)
    for k, Ck in enumerate((C0, C1, C2, C3)):  # alpha^4 v = Re (C0 + ... + alpha^3 C3) v
        comp[3 * m:, k * m:(k + 1) * m] = op.re * Ck
    alpha = sla.eigvals(comp)
    return alpha[np.isfinite(alpha)]
