"""Chebyshev collocation and quadrature shared by the solvers and the stability analysis.

One copy of each formula: the Gauss--Lobatto differentiation matrix, the clamped
(Huang--Sloan) basis, the algebraic wall-normal map of Malik (1990) with its chain
rule, and the trapezoidal and Clenshaw--Curtis weights.

References
----------
Trefethen, Spectral Methods in MATLAB (SIAM 2000), programs ``cheb`` and ``clencurt``.
Huang & Sloan, SIAM J. Sci. Comput. 15 (1994): clamped boundary conditions built
into the interpolant, which keeps the fourth-order collocation free of spurious
eigenvalues.
Malik, J. Comput. Phys. 86 (1990) 376-413 (algebraic mapping).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def chebyshev(n: int) -> tuple[NDArray, NDArray]:
    """Gauss–Lobatto nodes x_j = cos(pi j / n), j = 0..n (descending), and the
    first-derivative matrix; its diagonal is the negative row sum."""
    x = np.cos(np.pi * np.arange(n + 1) / n)
    c = np.ones(n + 1)
    c[0] = c[-1] = 2.0
    c *= (-1.0) ** np.arange(n + 1)
    dx = x[:, None] - x[None, :]
    D = np.outer(c, 1.0 / c) / (dx + np.eye(n + 1))
    D -= np.diag(D.sum(axis=1))
    return x, D


def clamped_derivatives(n: int) -> tuple[NDArray, list[NDArray]]:
    """Derivatives 0..4 of v = (1 - x^2) q with q(+-1) = 0, so v = v' = 0 at both ends.

    Returns the nodes ``x`` (descending, as :func:`chebyshev`) and five
    ``(n + 1, n - 1)`` matrices: row i gives d^k v / dx^k at node i from the
    values v_j at the interior nodes j = 1..n-1, using
    v^(k) = (1 - x^2) q^(k) - 2 k x q^(k-1) - k (k - 1) q^(k-2), q_j = v_j / (1 - x_j^2).
    """
    x, D = chebyshev(n)
    powers = [np.eye(n + 1)]
    for _ in range(4):
        powers.append(powers[-1] @ D)
    w = 1.0 - x**2
    out = []
    for k in range(5):
        M = w[:, None] * powers[k]
        if k >= 1:
            M = M - 2.0 * k * x[:, None] * powers[k - 1]
        if k >= 2:
            M = M - k * (k - 1) * powers[k - 2]
        out.append(M[:, 1:-1] / w[None, 1:-1])
    return x, out


def malik_map(xi: NDArray, y_max: float, y_half: float) -> tuple[NDArray, list[NDArray]]:
    """The algebraic map y = a (1 + xi) / (b - xi) of [-1, 1] onto [0, y_max].

    Half of the nodes lie below ``y_half``: a = y_half y_max / (y_max - 2 y_half),
    b = 1 + 2 a / y_max. Returns ``y`` (exactly 0 and ``y_max`` at xi = -1, 1) and the
    derivatives ``[s1, s2, s3, s4]``, s_k = d^k xi / dy^k of the inverse map
    xi(y) = (b y - a) / (y + a).
    """
    a = y_half * y_max / (y_max - 2.0 * y_half)
    b = 1.0 + 2.0 * a / y_max
    y = a * (1.0 + xi) / (b - xi)
    y = np.where(xi == -1.0, 0.0, np.where(xi == 1.0, y_max, y))
    k = a * (1.0 + b)
    s = [k / (y + a) ** 2, -2.0 * k / (y + a) ** 3, 6.0 * k / (y + a) ** 4, -24.0 * k / (y + a) ** 5]
    return y, s


def mapped_derivatives(V: list[NDArray], s: list[NDArray]) -> list[NDArray]:
    """d/dy, ..., d^4/dy^4 from d^k/dxi^k matrices ``V[1..4]`` by Faa di Bruno.

    ``s`` are the map derivatives of :func:`malik_map` at the rows of ``V``:
    D_y^4 = s1^4 D^4 + 6 s1^2 s2 D^3 + (3 s2^2 + 4 s1 s3) D^2 + s4 D.
    """
    s1, s2, s3, s4 = s
    c = lambda v: v[:, None]  # noqa: E731
    d1 = c(s1) * V[1]
    d2 = c(s1**2) * V[2] + c(s2) * V[1]
    d3 = c(s1**3) * V[3] + c(3.0 * s1 * s2) * V[2] + c(s3) * V[1]
    d4 = (c(s1**4) * V[4] + c(6.0 * s1**2 * s2) * V[3]
          + c(3.0 * s2**2 + 4.0 * s1 * s3) * V[2] + c(s4) * V[1])
    return [d1, d2, d3, d4]


def trapezoid_weights(z: NDArray) -> NDArray:
    """Trapezoidal quadrature weights on the (sorted) nodes ``z``: int f dz ~ w @ f(z)."""
    z = np.asarray(z, dtype=float)
    w = np.zeros(len(z))
    if len(z) > 1:
        d = np.diff(z)
        w[:-1] += d / 2
        w[1:] += d / 2
    return w


def clenshaw_curtis(n: int) -> NDArray:
    """Clenshaw--Curtis weights on the n+1 nodes cos(pi j/n) of [-1, 1] (Trefethen)."""
    theta = np.pi * np.arange(n + 1) / n
    w = np.zeros(n + 1)
    v = np.ones(n - 1)
    ii = np.arange(1, n)
    if n % 2 == 0:
        w[0] = w[n] = 1.0 / (n**2 - 1)
        for k in range(1, n // 2):
            v -= 2.0 * np.cos(2 * k * theta[ii]) / (4 * k**2 - 1)
        v -= np.cos(n * theta[ii]) / (n**2 - 1)
    else:
        w[0] = w[n] = 1.0 / n**2
        for k in range(1, (n - 1) // 2 + 1):
            v -= 2.0 * np.cos(2 * k * theta[ii]) / (4 * k**2 - 1)
    w[ii] = 2.0 * v / n
    return w
