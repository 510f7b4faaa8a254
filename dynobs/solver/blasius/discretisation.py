"""The discrete ingredients of the Blasius LNS operators: stencils, the wall-normal grid,
the fringe, forces, wall integrals and the block-banded storage.

See :mod:`dynobs.solver.blasius.operators` for the formulation they serve.

References
----------
Nordström, Nordin & Henningson, SIAM J. Sci. Comput. 20 (1999) (fringe region).
Fornberg, Math. Comp. 51 (1988) (finite-difference weights).
Trefethen, Spectral Methods in MATLAB (2000), programs cheb, clencurt.
Huang & Sloan, SIAM J. Sci. Comput. 15 (1994) (clamped basis).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from dynobs.solver.spectral import chebyshev, clamped_derivatives, clenshaw_curtis, malik_map, mapped_derivatives

from .config import GaussianForceConfig

X_HALF_WIDTH = 4  # block offsets -4..4


def fd_weights(z: float, x: NDArray, m: int) -> NDArray:
    """Fornberg weights of derivatives 0..m at ``z`` on nodes ``x``; shape (m+1, len(x))."""
    x = np.asarray(x, float)
    n = len(x)
    c = np.zeros((m + 1, n))
    c1, c4 = 1.0, x[0] - z
    c[0, 0] = 1.0
    for i in range(1, n):
        mn = min(i, m)
        c2, c5, c4 = 1.0, c4, x[i] - z
        for j in range(i):
            c3 = x[i] - x[j]
            c2 *= c3
            if j == i - 1:
                for k in range(mn, 0, -1):
                    c[k, i] = c1 * (k * c[k - 1, i - 1] - c5 * c[k, i - 1]) / c2
                c[0, i] = -c1 * c5 * c[0, i - 1] / c2
            for k in range(mn, 0, -1):
                c[k, j] = (c4 * c[k, j] - k * c[k - 1, j]) / c3
            c[0, j] = c4 * c[0, j] / c3
        c1 = c2
    return c


def central_stencils() -> dict[str, NDArray]:
    """Offset weights (index o <-> offset o-4) of the sixth-order central differences.

    Returns a dict with ``d1..d4`` (unit spacing) and the compact ``delta2``,
    ``delta6``, ``delta8`` (delta8 = delta6 * delta2) used by the hyperviscosity
    (computed once; the arrays are read-only).
    """
    return dict(_central_stencils())


@functools.lru_cache(maxsize=1)
def _central_stencils() -> dict[str, NDArray]:
    out = {}
    for k, p in ((1, 3), (2, 3), (3, 4), (4, 4)):
        w = fd_weights(0.0, np.arange(-p, p + 1), k)[k]
        full = np.zeros(2 * X_HALF_WIDTH + 1)
        full[X_HALF_WIDTH - p:X_HALF_WIDTH + p + 1] = w
        out[f"d{k}"] = full
    d2c = np.zeros(9)
    d2c[3:6] = [1.0, -2.0, 1.0]
    d6 = np.zeros(9)
    d6[1:8] = [1.0, -6.0, 15.0, -20.0, 15.0, -6.0, 1.0]
    out["delta2"], out["delta6"] = d2c, d6
    out["delta8"] = np.convolve(d6[1:8], [1.0, -2.0, 1.0])
    for a in out.values():
        a.setflags(write=False)
    return out


@dataclass(frozen=True)
class WallNormalGrid:
    """Mapped Chebyshev discretisation of y in [0, y_max] with the boundary conditions.

    Attributes
    ----------
    y : (ny,) ndarray
        All Gauss--Lobatto points, ascending (y[0] = 0 wall, y[-1] = y_max).
    Dy : (ny, ny) ndarray
        Mapped first-derivative matrix on all points (differentiates the
        polynomial interpolant of nodal values; used for du/dy of snapshots).
    quad : (ny,) ndarray
        Clenshaw--Curtis weights of int_0^{y_max} . dy.
    free : (n_y,) int ndarray
        Indices of the unknowns (interior collocation points), ``1 .. ny-2``.
    E : (ny, n_y) ndarray
        Values of psi at all points from the unknowns (zero at the wall and the top).
    U1 : (ny, n_y) ndarray
        psi_y (the streamwise velocity u) at all points from the unknowns.
    D : list of (n_y, n_y) ndarray
        ``D[k]`` = k-th derivative at the collocation points, k = 0..4 (D[0] = I).

    Notes
    -----
    psi = psi_y = 0 at the wall (no slip) and at y_max (a lid far above the
    boundary layer) are built into the basis: psi = (1 - xi^2) q(xi) with q
    interpolating psi_j / (1 - xi_j^2) at the interior points and vanishing at
    xi = +-1 (Huang & Sloan, SIAM J. Sci. Comput. 1994). Imposing these four
    conditions by eliminating the unknowns next to the boundaries instead (the
    earlier version) left a spurious eigenvalue of the viscous operator,
    Re^{-1} max eig(-D4, -D2) ~ +0.046 at ny = 60 and growing with ny: a
    free-stream wave growing in time at that rate on every grid.
    """

    y: NDArray
    Dy: NDArray
    quad: NDArray
    free: NDArray
    E: NDArray
    U1: NDArray
    D: list


def _clamped_basis(n: int) -> tuple[NDArray, NDArray, list[NDArray]]:
    """Nodes xi (ascending), D_xi, and d^k/dxi^k of v = (1 - xi^2) q, k = 0..4, at ALL
    nodes acting on the interior nodal values (:func:`dynobs.spectral.clamped_derivatives`,
    reordered ascending)."""
    xi, Dxi = chebyshev(n)
    _, V = clamped_derivatives(n)
    return xi[::-1].copy(), Dxi[::-1, ::-1].copy(), [m[::-1, ::-1].copy() for m in V]


def wall_normal_grid(ny: int, y_max: float, y_half: float) -> WallNormalGrid:
    """Build :class:`WallNormalGrid` with the algebraic map of Malik (1990)."""
    n = ny - 1
    xi, Dxi, V = _clamped_basis(n)
    y, smap = malik_map(xi, y_max, y_half)
    a = y_half * y_max / (y_max - 2.0 * y_half)
    b = 1.0 + 2.0 * a / y_max
    dydxi = a * (b + 1.0) / (b - xi) ** 2
    Dy = Dxi / dydxi[:, None]
    quad = clenshaw_curtis(n)[::-1] * dydxi
    d1, d2, d3, d4 = mapped_derivatives(V, smap)
    free = np.arange(1, ny - 1)
    D = [np.eye(len(free))] + [m[free] for m in (d1, d2, d3, d4)]
    return WallNormalGrid(y=y, Dy=Dy, quad=quad, free=free, E=V[0], U1=d1, D=D)


def wall_shear_row(wn: WallNormalGrid) -> NDArray:
    """du/dy at the wall of one x-column from its unknowns, (n_y,): u = psi_y at every
    node (``U1``) differentiated by the nodal ``Dy`` -- the same operation as on a
    snapshot's u column, so sensors and snapshot functionals agree (Eq. 2.3)."""
    return (wn.Dy @ wn.U1)[0]


def fringe_rate(x: NDArray, start: float, rise: float, strength: float) -> NDArray:
    """Nordström smooth step: strength * S((x - start)/rise), S(a) = 1/(1+exp(1/(a-1)+1/a))."""
    a = (np.asarray(x, float) - start) / rise
    s = np.zeros_like(a)
    s[a >= 1.0] = 1.0
    m = (a > 0.0) & (a < 1.0)
    with np.errstate(over="ignore"):
        s[m] = 1.0 / (1.0 + np.exp(1.0 / (a[m] - 1.0) + 1.0 / a[m]))
    return strength * s


def gaussian_force(fc: GaussianForceConfig, x: NDArray, y: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Force field (f_u, f_v) and its curl d_x f_v - d_y f_u at points (x, y) (broadcast).

    ``solenoidal``: f = (phi_y, -phi_x) with phi = (sigma_y/2) g, i.e.
    f = A (-(y-y0)/sigma_y, (x-x0) sigma_y/sigma_x^2) exp(-X^2 - Y^2) (divergence-free;
    curl f = -lap phi). ``normal``: f = (0, g); ``streamwise``: f = (g, 0).
    """
    X = (x - fc.x) / fc.sigma_x
    Y = (y - fc.y) / fc.sigma_y
    g = fc.amplitude * np.exp(-X**2 - Y**2)
    zero = np.zeros_like(g)
    if fc.kind == "solenoidal":
        fu = -Y * g
        fv = X * (fc.sigma_y / fc.sigma_x) * g
        phi_xx = (fc.sigma_y / 2) * g * (4 * X**2 - 2) / fc.sigma_x**2
        phi_yy = (fc.sigma_y / 2) * g * (4 * Y**2 - 2) / fc.sigma_y**2
        return fu, fv, -(phi_xx + phi_yy)
    if fc.kind == "normal":
        return zero, g, -2.0 * X / fc.sigma_x * g
    if fc.kind == "streamwise":
        return g, zero, 2.0 * Y / fc.sigma_y * g
    raise ValueError(f"force kind {fc.kind!r} is unknown")  # validate() catches this first


def wall_integral_weights(nodes: NDArray, x0: float, width: float, n_nodes: int = 6) -> tuple[NDArray, NDArray]:
    """Weights q of int_{x0}^{x0+width} f dx = sum q_k f(nodes[idx_k]) (local Lagrange interpolant).

    Returns ``(idx, q)``: the ``n_nodes`` nodes nearest to the interval midpoint and
    the exact integrals of their Lagrange polynomials (6-point Gauss--Legendre).
    """
    mid = x0 + 0.5 * width
    order = np.argsort(np.abs(nodes - mid), kind="stable")[:n_nodes]
    idx = np.sort(order)
    xn = nodes[idx]
    g, wg = np.polynomial.legendre.leggauss(6)
    xg = x0 + 0.5 * width * (g + 1.0)
    q = np.zeros(len(idx))
    for xx, ww in zip(xg, wg):
        q += 0.5 * width * ww * fd_weights(xx, xn, 0)[0]
    return idx, q


def _apply_kron(psi: NDArray, nx: int, ny: int, wx: NDArray, Dy: NDArray, scale: float) -> NDArray:
    """scale * (Dx (x) I + I (x) Dy) psi with Dx the banded Toeplitz stencil ``wx``."""
    shape = psi.shape
    P = psi.reshape(nx, ny, -1)
    if P.shape[2] == 1:  # one vector: a single matrix product (einsum would loop over x)
        out = np.dot(P[:, :, 0], Dy.T)[:, :, None]
    else:
        out = np.einsum("ij,xjk->xik", Dy, P)
    for o in range(9):
        w = wx[o]
        if w == 0:
            continue
        s = o - X_HALF_WIDTH
        if s >= 0:
            out[: nx - s] += w * P[s:]
        else:
            out[-s:] += w * P[: nx + s]
    return (scale * out).reshape(shape)


def blocks_to_sparse(blocks: NDArray) -> sp.csr_matrix:
    """CSR matrix of the block-banded operator with block rows ``blocks`` (n_x, 9, b, b)."""
    nx, nb, b, _ = blocks.shape
    i, o = np.meshgrid(np.arange(nx), np.arange(nb), indexing="ij")
    c = i + o - X_HALF_WIDTH
    ok = (c >= 0) & (c < nx)
    data = blocks[ok]
    indices = c[ok]
    indptr = np.concatenate([[0], np.cumsum(ok.sum(axis=1))])
    A = sp.bsr_matrix((data, indices, indptr), shape=(nx * b, nx * b)).tocsr()
    A.eliminate_zeros()
    return A


def blocks_to_band(blocks: NDArray, kl: int, ku: int, out: NDArray | None = None) -> NDArray:
    """LAPACK ``gbtrf`` storage (2 kl + ku + 1, n) of the block-banded matrix."""
    nx, nb, b, _ = blocks.shape
    n = nx * b
    ab = np.zeros((2 * kl + ku + 1, n), dtype=blocks.dtype) if out is None else out
    a = np.arange(b)[:, None]
    bb = np.arange(b)[None, :]
    for o in range(nb):
        off = o - X_HALF_WIDTH
        i = np.arange(max(0, -off), min(nx, nx - off))
        if len(i) == 0 or not np.any(blocks[i, o]):
            continue
        r = i[:, None, None] * b + a[None]
        c = (i + off)[:, None, None] * b + bb[None]
        rr = np.broadcast_to(kl + ku + r - c, (len(i), b, b))
        cc = np.broadcast_to(c, (len(i), b, b))
        vals = blocks[i, o]
        mask = vals != 0
        if np.any(np.abs(rr[mask] - (kl + ku)) > max(kl, ku)):
            raise RuntimeError("operator exceeds the band; increase kl/ku")
        ab[rr[mask], cc[mask]] = vals[mask]
    return ab
