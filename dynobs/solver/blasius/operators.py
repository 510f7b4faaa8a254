"""What to solve: the discrete linearised Navier--Stokes operators of Eq. (2.2) of [1].

Formulation
-----------
Two-dimensional perturbations are written with a streamfunction psi,
u = psi_y, v = -psi_x, so that continuity (2.2b) holds identically and the
pressure disappears. The curl of (2.2a) is the vorticity equation for
zeta = v_x - u_y = -lap(psi), linearised about the base flow (U, V) with
vorticity Z = V_x - U_y:

    M dpsi/dt = L psi + F_w w(t) + B_u u(t),                          (*)

    M psi = -lap psi,
    L psi = U d_x lap psi + V d_y lap psi - Z_x psi_y + Z_y psi_x
            - Re^{-1} lap^2 psi - lambda(x) M psi - nu_h d6_x zeta~,

    F_w = curl f_w = d_x f_v - d_y f_u,  B_u likewise for the actuator force,

with the fringe (sponge) rate lambda(x) >= 0 and an optional x-hyperviscosity.

Discretisation
--------------
The discrete ingredients (stencils, grid, fringe, forces, block storage) are in
:mod:`dynobs.solver.blasius.discretisation`.

* x: nodes x_i = i dx on [0, x_length + fringe.length]; unknowns at i = 1..nx-1;
  sixth-order central differences (stencils of +-3 points for d_x, d_xx and +-4 for
  d_xxx, d_xxxx) with psi = 0 at every node outside: the inflow condition u = v = 0
  of [1] (psi = psi_x = 0 at x = 0) and the same at the end of the fringe, where
  the perturbation has been damped to zero.
* y: Chebyshev--Gauss--Lobatto points mapped by y = a (1 + xi) / (b - xi)
  (half of the points below ``y_half``); derivative matrices are powers of the
  mapped first-derivative matrix Dy, so that d/dy of a snapshot's u equals the
  solver's wall shear exactly. Boundary conditions: no slip at the wall,
  psi = psi_y = 0, and psi = psi_y = 0 at the top y = 40 (a lid 20 local
  displacement thicknesses above the boundary layer at the outlet, where the TS
  eigenfunctions have decayed), built into the basis psi = (1 - xi^2) q (Huang &
  Sloan 1994; see :class:`WallNormalGrid` for why), leaving ``ny - 2`` unknowns
  per column.
* Ordering x-major: index = column * n_y + j, so every operator is block-banded
  with 9 blocks (x-offsets -4..4) and LAPACK bandwidth kl = ku = 4 n_y.
* Fringe: Nordström smooth step from ``fringe.start`` over ``fringe.rise``.
* Hyperviscosity: nu_h = eps dx^5 acting on zeta~ = -(delta2_x + D_yy) psi with
  the undivided sixth difference (symbol -s^6, s = 2 sin(k dx/2)/dx): damps grid
  waves near the Nyquist wavenumber, changes TS waves (k dx ~ 0.3) by ~1e-5 of
  their growth rate. Needed only for dx >= 2 (spurious grid wave), 0 for dx = 1.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014), "A dynamic observer to
    capture and control perturbation energy in noise amplifiers".
[2] Nordström, Nordin & Henningson, SIAM J. Sci. Comput. 20 (1999) (fringe region).
[3] Fornberg, Math. Comp. 51 (1988) (finite-difference weights).
[4] Trefethen, Spectral Methods in MATLAB (2000), programs cheb, clencurt.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from dynobs.data import SnapshotGrid
from dynobs.solver.baseflow import blasius_base_flow, blasius_similarity, virtual_origin
from dynobs.solver.spectral import trapezoid_weights

from .config import Config, GridParams, resolve_grid, validate
from .discretisation import (X_HALF_WIDTH, WallNormalGrid, _apply_kron, blocks_to_band, blocks_to_sparse,
                             central_stencils, fd_weights, fringe_rate, gaussian_force, wall_integral_weights,
                             wall_normal_grid, wall_shear_row)

__all__ = ["BlasiusSystem", "build_system", "X_HALF_WIDTH", "WallNormalGrid", "blocks_to_band",
           "blocks_to_sparse", "central_stencils", "fd_weights", "fringe_rate", "gaussian_force",
           "wall_integral_weights", "wall_normal_grid", "wall_shear_row"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class BlasiusSystem:
    """Discrete LNS system (*) of the Blasius boundary layer and its observation maps.

    State: psi, ``(n,)`` with n = n_x * n_y, x-major (``psi.reshape(n_x, n_y)``).

    Attributes
    ----------
    cfg : Config
    grid : GridParams
    x : (n_x,) ndarray
        Streamwise coordinates of the unknown columns.
    wn : WallNormalGrid
    blocks_M, blocks_L : (n_x, 9, n_y, n_y) ndarray
        Block rows of M and L (block offset o - 4 in x).
    F_w : (n,) ndarray
        Noise-source vector (curl of the Gaussian force, Eq. 2.2a).
    B_u : (n,) ndarray
        Actuator vector.
    sensor_names : tuple of str
        ``s``, ``cp``, then the LSE array sensors.
    C : (n_sensors, n) scipy.sparse.csr_matrix
        Sensor rows: wall shear integrated over the sensor (Eq. 2.3).
    snap_grid : SnapshotGrid
        Components (u, v), shape (ny_w, nx_w), coords {"y", "x"}.
    snap_weights : (n_space,) ndarray
        Quadrature weights of int (u^2 + v^2) dx dy on the window.
    snap_ops : dict name -> (n_space,) ndarray
        Sensors as functionals of the snapshot vector (Eq. 4.5), for sensors inside
        the window.
    fringe : (n_x,) ndarray
        lambda(x) at the columns.
    """

    cfg: Config
    grid: GridParams
    x: NDArray
    wn: WallNormalGrid
    blocks_M: NDArray
    blocks_L: NDArray
    F_w: NDArray
    B_u: NDArray
    sensor_names: tuple
    C: sp.csr_matrix
    snap_grid: SnapshotGrid
    snap_weights: NDArray
    snap_ops: dict
    fringe: NDArray
    _snap_cols: NDArray = field(repr=False)
    _snap_rows_y: NDArray = field(repr=False)

    @property
    def n_x(self) -> int:
        return len(self.x)

    @property
    def n_y(self) -> int:
        return len(self.wn.free)

    @property
    def n(self) -> int:
        return self.n_x * self.n_y

    @property
    def bandwidth(self) -> int:
        """LAPACK kl = ku of M, L and their combinations."""
        return X_HALF_WIDTH * self.n_y

    @cached_property
    def M(self) -> sp.csr_matrix:
        """Mass matrix -lap, sparse (n, n)."""
        return blocks_to_sparse(self.blocks_M)

    @cached_property
    def L(self) -> sp.csr_matrix:
        """Linear operator of (*), sparse (n, n)."""
        return blocks_to_sparse(self.blocks_L)

    @cached_property
    def M_snap(self) -> sp.csr_matrix:
        """Map from the state psi to the snapshot vector, sparse (n_space, n)."""
        return self.velocity_map(self._snap_cols, self._snap_rows_y)

    def velocity_map(self, cols: NDArray, rows_y: NDArray) -> sp.csr_matrix:
        """Map from psi to (u, v) at the unknown columns ``cols`` and the Chebyshev points ``rows_y``.

        The vector is laid out as a snapshot: u then v, each (len(rows_y), len(cols)) in C
        order; u = psi_y, v = -psi_x (6th-order differences in x). Sparse
        (2 len(rows_y) len(cols), n). ``M_snap`` is this map on the snapshot window.
        """
        ny_w, nx_w = len(rows_y), len(cols)
        ny = self.n_y
        Uy = self.wn.U1[rows_y]  # (ny_w, ny)
        Ey = self.wn.E[rows_y]
        d1 = central_stencils()["d1"] / self.grid.dx
        rows, colsi, vals = [], [], []
        jj, kk = np.meshgrid(np.arange(ny_w), np.arange(ny), indexing="ij")
        for ix, c in enumerate(cols):
            r = jj * nx_w + ix
            rows.append(r.ravel()); colsi.append((c * ny + kk).ravel()); vals.append(Uy.ravel())
            for o in range(9):
                cc = c + o - X_HALF_WIDTH
                if d1[o] == 0 or not 0 <= cc < self.n_x:
                    continue
                rows.append((ny_w * nx_w + r).ravel()); colsi.append((cc * ny + kk).ravel())
                vals.append((-d1[o] * Ey).ravel())
        return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(colsi))),
                             shape=(2 * ny_w * nx_w, self.n))

    def apply_M(self, psi: NDArray) -> NDArray:
        """M @ psi for ``psi`` of shape (n,) or (n, k), by the Kronecker structure."""
        return _apply_kron(psi, self.n_x, self.n_y, central_stencils()["d2"] / self.grid.dx**2,
                           self.wn.D[2], scale=-1.0)

    def snapshot(self, psi: NDArray) -> NDArray:
        """Snapshot vector(s) (u then v on the window), shape (n_space,) or (n_space, k)."""
        psi = np.asarray(psi)
        k = None if psi.ndim == 1 else psi.shape[1]
        P = psi.reshape(self.n_x, self.n_y, -1)
        Uy = self.wn.U1[self._snap_rows_y]
        Ey = self.wn.E[self._snap_rows_y]
        u = np.einsum("yj,xjk->yxk", Uy, P[self._snap_cols])
        d1 = central_stencils()["d1"] / self.grid.dx
        dP = np.zeros((len(self._snap_cols),) + P.shape[1:])
        for o in range(9):
            if d1[o] == 0:
                continue
            cc = self._snap_cols + o - X_HALF_WIDTH
            ok = (cc >= 0) & (cc < self.n_x)
            dP[ok] += d1[o] * P[cc[ok]]
        v = -np.einsum("yj,xjk->yxk", Ey, dP)
        out = np.concatenate([u.reshape(-1, P.shape[2]), v.reshape(-1, P.shape[2])], axis=0)
        return out[:, 0] if k is None else out

    def sensors(self, psi: NDArray) -> NDArray:
        """Sensor values ``C @ psi``, shape (n_sensors,) or (n_sensors, k)."""
        return self.C @ psi


def _base_flow(cfg: Config, x: NDArray, y: NDArray) -> dict[str, NDArray]:
    """U, V, Z_x, Z_y of the Blasius similarity solution at (x, y) (broadcast).

    Z = V_x - U_y; Z_x = V_xx - U_xy, Z_y = V_xy - U_yy with (X = x + x0,
    g = sqrt(Re/X), eta = g y) U_xy = -g (f'' + eta f''')/(2X),
    V_xy = -g (3 eta f'' + eta^2 f''') / (4 X sqrt(Re X)); V_xx by a central
    difference of V_x (it is O(Re^{-3/2})).
    """
    sol = blasius_similarity()
    re = cfg.re
    bf = blasius_base_flow(x, y, re, solution=sol)
    x0 = virtual_origin(re, sol.displacement_constant)
    X = x + x0
    g = np.sqrt(re / X)
    eta = g * y
    f, fp, fpp = sol(np.broadcast_to(eta, np.broadcast(x, y).shape))
    fppp = -0.5 * f * fpp
    u_xy = -g * (fpp + eta * fppp) / (2 * X)
    v_xy = -g * (3 * eta * fpp + eta**2 * fppp) / (4 * X * np.sqrt(re * X))
    h = 0.5
    v_xx = (blasius_base_flow(x + h, y, re, solution=sol).v_x
            - blasius_base_flow(x - h, y, re, solution=sol).v_x) / (2 * h)
    # taper V (and its derivatives) to zero over the upper half of the domain
    chi = 1.0 - fringe_rate(y, 0.5 * cfg.y_max, 0.5 * cfg.y_max, 1.0)
    return dict(U=bf.u, V=chi * bf.v, Zx=chi * v_xx - u_xy, Zy=chi * v_xy - bf.u_yy)


def build_system(cfg: Config) -> BlasiusSystem:
    """Assemble the discrete system (*) for ``cfg``.

    Parameters
    ----------
    cfg : Config

    Returns
    -------
    BlasiusSystem

    Raises
    ------
    ValueError
        From :func:`validate` for a bad config.

    Notes
    -----
    Implements the perturbation equations (2.2a,b) of [1] in streamfunction--vorticity
    form, the sensors (2.3) and the snapshot map of section 2.3.
    """
    validate(cfg)
    gp = resolve_grid(cfg)
    dx = gp.dx
    wn = wall_normal_grid(gp.ny, cfg.y_max, cfg.y_half)
    x = dx * np.arange(1, gp.nx)
    nx, ny = len(x), len(wn.free)
    yc = wn.y[wn.free]
    X, Y = np.meshgrid(x, yc, indexing="ij")
    bf = _base_flow(cfg, X, Y)
    st = central_stencils()
    c1, c2, c3, c4 = (st[f"d{k}"] / dx**k for k in range(1, 5))
    D1, D2, D3, D4 = wn.D[1:]
    I = np.eye(ny)
    nu = 1.0 / cfg.re
    lam = fringe_rate(x, cfg.fringe.start, cfg.fringe.rise, cfg.fringe.strength)
    nu_h = gp.hyperviscosity * dx**5
    h6, h8 = st["delta6"] / dx**6, st["delta8"] / dx**8

    blocks_M = np.zeros((nx, 9, ny, ny))
    blocks_L = np.zeros((nx, 9, ny, ny))
    U, V, Zx, Zy = (bf[k][:, :, None] for k in ("U", "V", "Zx", "Zy"))  # (nx, ny, 1) row scaling
    for o in range(9):
        centre = o == X_HALF_WIDTH
        Mo = -(c2[o] * I + (D2 if centre else 0.0))
        blocks_M[:, o] = Mo
        # U d_x lap psi = U (d_xxx + d_x D_yy) psi
        Lo = U * (c3[o] * I + c1[o] * D2)[None]
        # V d_y lap psi = V (d_xx D_y + D_yyy) psi
        Lo = Lo + V * (c2[o] * D1 + (D3 if centre else 0.0))[None]
        # - Z_x psi_y + Z_y psi_x
        if centre:
            Lo = Lo - Zx * D1[None]
        Lo = Lo + Zy * (c1[o] * I)[None]
        # - Re^-1 lap^2 psi
        Lo = Lo - nu * (c4[o] * I + 2.0 * c2[o] * D2 + (D4 if centre else 0.0))[None]
        # fringe: - lambda(x) M psi
        Lo = Lo - lam[:, None, None] * Mo[None]
        # hyperviscosity: - nu_h (delta8 + delta6 D_yy) psi
        if nu_h > 0:
            Lo = Lo - nu_h * (h8[o] * I + h6[o] * D2)[None]
        blocks_L[:, o] = Lo

    _, _, curl_w = gaussian_force(cfg.forcing, X, Y)
    _, _, curl_u = gaussian_force(cfg.actuator, X, Y)

    # sensors: wall shear du/dy(0), with u = psi_y at all nodes (wn.U1) differentiated by
    # the nodal Dy, the same operation as on a snapshot's u column (snap_ops), integrated in x
    tau_row = wall_shear_row(wn)
    specs = [("s", cfg.sensor_s.x, cfg.sensor_s.width), ("cp", cfg.sensor_cp.x, cfg.sensor_cp.width)]
    for a in cfg.sensor_arrays:
        xs = np.linspace(a.x_start, a.x_end, a.n) if a.n > 1 else np.array([a.x_start])
        for k, xk in enumerate(xs):
            specs.append((f"lse{a.n}_{a.x_start:g}_{a.x_end:g}_{k:02d}", float(xk), cfg.array_width))
    names = tuple(s[0] for s in specs)
    if len(set(names)) != len(names):
        raise ValueError("solver.sensor_arrays produce duplicate sensor names; remove duplicates")
    rows, cols, vals = [], [], []
    for r, (_, xs_, w) in enumerate(specs):
        idx, q = wall_integral_weights(x, xs_, w)
        for i, qi in zip(idx, q):
            rows += [r] * ny
            cols += list(i * ny + np.arange(ny))
            vals += list(qi * tau_row)
    C = sp.csr_matrix((vals, (rows, cols)), shape=(len(specs), nx * ny))

    # snapshot window
    sn = cfg.snapshot
    tol = 1e-9 * dx
    cols_all = np.nonzero((x >= sn.x_min - tol) & (x <= sn.x_max + tol))[0]
    snap_cols = cols_all[:: sn.stride_x]
    rows_y = np.nonzero((wn.y >= sn.y_min - 1e-12) & (wn.y <= sn.y_max + 1e-12))[0]
    xw, yw = x[snap_cols], wn.y[rows_y]
    wx = trapezoid_weights(xw)
    full_y = len(rows_y) == gp.ny
    wy = wn.quad if full_y else trapezoid_weights(yw)
    wxy = (wy[:, None] * wx[None, :]).ravel()
    snap_grid = SnapshotGrid(("u", "v"), (len(yw), len(xw)), {"y": yw, "x": xw})
    weights = np.concatenate([wxy, wxy])
    # sensors on the snapshot vector: du/dy at y=0 from u's column, integrated in x
    snap_ops = {}
    if rows_y[0] == 0:
        if full_y:
            dy0 = wn.Dy[0]
        else:  # one-sided polynomial derivative on the lowest 8 window points
            dy0 = np.zeros(len(yw))
            m = min(8, len(yw))
            dy0[:m] = fd_weights(0.0, yw[:m], 1)[1]
        for name, xs_, w in specs[:2]:
            if xs_ < xw[0] - tol or xs_ + w > xw[-1] + tol:
                continue
            idx, q = wall_integral_weights(xw, xs_, w)
            op = np.zeros(snap_grid.n_space)
            U2 = op[: len(wxy)].reshape(snap_grid.shape)
            for i, qi in zip(idx, q):
                U2[:, i] += qi * dy0
            snap_ops[name] = op
    return BlasiusSystem(cfg=cfg, grid=gp, x=x, wn=wn, blocks_M=blocks_M, blocks_L=blocks_L,
                         F_w=curl_w.ravel(), B_u=curl_u.ravel(), sensor_names=names, C=C,
                         snap_grid=snap_grid, snap_weights=weights, snap_ops=snap_ops,
                         fringe=lam, _snap_cols=snap_cols, _snap_rows_y=rows_y)
