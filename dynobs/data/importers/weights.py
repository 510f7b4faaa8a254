"""Quadrature weights of the energy inner product from a grid: trapezoid and Gauss–Lobatto–Legendre."""

from __future__ import annotations

import numpy as np
from numpy.polynomial import legendre


def trapezoid_1d(x: np.ndarray) -> np.ndarray:
    """Trapezoid weights of a monotone, possibly non-uniform 1-D grid: sum(w f) = trapz(f, x)."""
    x = np.asarray(x, float)
    if x.size == 1:
        return np.ones(1)
    d = np.diff(x)
    if not (np.all(d > 0) or np.all(d < 0)):
        raise ValueError("the coordinate is not strictly monotone")
    d = np.abs(d)
    w = np.zeros_like(x)
    w[:-1] += d / 2
    w[1:] += d / 2
    return w


def trapezoid(coords: list[np.ndarray]) -> np.ndarray:
    """Tensor-product trapezoid weights on a rectilinear grid, shape ``tuple(len(c) for c in coords)``."""
    w = np.ones(())
    for c in coords:
        w = np.multiply.outer(w, trapezoid_1d(c))
    return w


def gll_nodes_weights(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``n`` Gauss–Lobatto–Legendre nodes on [-1, 1] and their weights (exact for degree 2n-3)."""
    if n < 2:
        raise ValueError(f"a GLL rule needs at least 2 points, got {n}")
    N = n - 1
    P = legendre.Legendre.basis(N)
    x = np.concatenate([[-1.0], np.sort(P.deriv().roots().real), [1.0]])
    w = 2.0 / (N * (N + 1) * P(x) ** 2)
    return x, w


def gll_derivative(x: np.ndarray) -> np.ndarray:
    """Differentiation matrix of the Lagrange interpolant on the nodes ``x``: (D f)_i = f'(x_i)."""
    n = x.size
    c = np.array([np.prod([x[i] - x[j] for j in range(n) if j != i]) for i in range(n)])
    D = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            if i != j:
                D[i, j] = c[i] / (c[j] * (x[i] - x[j]))
        D[i, i] = -D[i].sum()
    return D


def gll_element_weights(pos: np.ndarray) -> np.ndarray:
    """GLL mass-matrix diagonal of one spectral element (the Nek5000 "B" matrix).

    Parameters
    ----------
    pos : ndarray (dim, [lz,] ly, lx)
        Physical coordinates of the element's GLL points (as pymech stores them: x, y[, z]
        first, then the point indices z, y, x).

    Returns
    -------
    ndarray ([lz,] ly, lx)
        w_i w_j [w_k] |det J| at each point, so sum(B f) integrates f over the element.
    """
    dim = pos.shape[0]
    shape = pos.shape[1:]
    w = np.ones(())
    ders = []
    for n in shape:
        xg, wg = gll_nodes_weights(n)
        w = np.multiply.outer(w, wg)
        ders.append(gll_derivative(xg))
    J = np.empty((*shape, dim, dim))
    for a in range(dim):  # physical coordinate
        for b, D in enumerate(ders):  # reference axis b (of the array axes)
            J[..., a, b] = np.moveaxis(np.tensordot(D, pos[a], axes=(1, b)), 0, b)
    return w * np.abs(np.linalg.det(J))
