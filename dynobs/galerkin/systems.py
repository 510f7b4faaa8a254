"""The full systems the Galerkin model of §3 is projected from, one per solver.

Each builder returns a :class:`~dynobs.galerkin.rom.FullSystem` (the continuous operator,
the noise input, the energy inner product over the whole computational domain, the
sensor and the map to the data's snapshot window) and the impulse response of w over
the whole domain, sampled every ``solver.dt``, as states (n, K+1).

* Ginzburg–Landau: state (Re q, Im q) at the interior collocation points, energy
  int |q|^2 dx with the solver's trapezoidal weights; the response to a unit w held on
  one sampling interval is exact (matrix exponentials).
* Blasius: state psi (streamfunction), u = psi_y, v = -psi_x; the energy
  int (u^2 + v^2) dx dy over the whole computational domain (fringe included, so that
  it is a norm of the state) with the solver's own velocity map and quadrature
  (trapezoid in x, Clenshaw–Curtis in y); A = M^-1 L and f = M^-1 F_w from
  M dpsi/dt = L psi + F_w w; the impulse response by the solver's Crank–Nicolson
  stepper (:func:`dynobs.solver.blasius.loops.impulse_response_state`, cached).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from .rom import FullSystem


def ginzburg_landau_system(cfg: Any) -> tuple[FullSystem, dict]:
    """The Ginzburg–Landau operator of :mod:`dynobs.solver.ginzburg_landau` as a :class:`FullSystem`.

    Returns the system and ``{"A": real operator (n, n), "true": TrueSystem}``.
    """
    from ..solver import ginzburg_landau as gl

    op = gl.build_operator(cfg)
    ts = gl.true_system(cfg)
    n = op.x.size
    A = np.block([[op.A.real, -op.A.imag], [op.A.imag, op.A.real]])  # acting on (Re q, Im q)
    f = np.concatenate([np.exp(-(((op.x - cfg.x_w) / cfg.sigma_w) ** 2)), np.zeros(n)])
    h = cfg.dt / cfg.n_sub
    full = FullSystem(
        n=2 * n, apply_A=lambda X: A @ X, f=f, Q=sp.identity(2 * n, format="csr"),
        weights=np.concatenate([op.weights, op.weights]), C_s=ts.C_s, M_snap=ts.M_snap,
        dt=float(cfg.dt), n_sub=int(cfg.n_sub), noise_var=float(cfg.W) / h, G=float(ts.G),
    )
    return full, {"A": A, "true": ts}


def ginzburg_landau_impulse(cfg: Any, full: FullSystem, A: np.ndarray, length: float) -> np.ndarray:
    """Exact sampled response to a unit w held on [0, dt): h(0) = 0,
    h(1) = int_0^dt exp(A tau) dtau f, h(k+1) = exp(A dt) h(k); returns (n, K+1)."""
    K = int(round(length / cfg.dt))
    n = full.n
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n], aug[:n, n] = A * cfg.dt, full.f * cfg.dt
    E = sla.expm(aug)
    X = np.zeros((n, K + 1))
    X[:, 1] = E[:n, n]
    for k in range(2, K + 1):
        X[:, k] = E[:n, :n] @ X[:, k - 1]
    return X


def blasius_system(system: Any, G: float = 0.0) -> FullSystem:
    """The Blasius LNS system (:class:`~dynobs.solver.blasius.operators.BlasiusSystem`) as a :class:`FullSystem`.

    ``G`` is the absolute sensor-noise variance (``solver.sensor_noise`` times var(s)).
    """
    from ..data import SnapshotGrid
    from ..solver.blasius.stepper import BlockTridiagLU
    from ..solver.spectral import trapezoid_weights

    wn = system.wn
    ny_all = len(wn.y)
    # the solver's own snapshot map, on every column and every Chebyshev point
    grid = SnapshotGrid(("u", "v"), (ny_all, system.n_x), {"y": wn.y, "x": system.x})
    wxy = (wn.quad[:, None] * trapezoid_weights(system.x)[None, :]).ravel()
    whole = dataclasses.replace(system, snap_grid=grid, snap_weights=np.concatenate([wxy, wxy]), snap_ops={},
                                _snap_cols=np.arange(system.n_x), _snap_rows_y=np.arange(ny_all))
    lu_M = BlockTridiagLU(system.blocks_M)
    L = system.L
    cfg = system.cfg
    return FullSystem(
        n=system.n, apply_A=lambda X: lu_M.solve(L @ X), f=lu_M.solve(system.F_w), Q=whole.M_snap,
        weights=whole.snap_weights, C_s=system.C[0:1], M_snap=system.M_snap, dt=float(cfg.dt), n_sub=1,
        noise_var=float(cfg.W), G=float(G),
    )


def full_system_and_impulse(solver_cfg: Any, cache_dir: Path, *, progress: bool = True,
                            length: float | None = None) -> tuple[FullSystem, np.ndarray, dict]:
    """The full system of ``solver_cfg`` and its impulse response over the whole domain, (n, K+1).

    ``length`` (time units) defaults to the Blasius preset's ``impulse_time`` (or 200 dt on
    Ginzburg–Landau). The third item holds solver-specific extras (``"true"`` on Ginzburg–Landau).
    """
    name = solver_cfg.name
    if name == "ginzburg_landau":
        full, extra = ginzburg_landau_system(solver_cfg)
        T = 200 * solver_cfg.dt if length is None else length
        return full, ginzburg_landau_impulse(solver_cfg, full, extra["A"], T), extra
    if name == "blasius":
        from ..solver.blasius import build_system
        from ..solver.blasius.loops import impulse_response_state

        system = build_system(solver_cfg)
        states = impulse_response_state(system, cache_dir=cache_dir, impulse_time=length, progress=progress)
        G = 0.0
        if solver_cfg.sensor_noise > 0:  # G = sensor_noise * var(s), var(s) = W sum_k (C_s psi(k dt))^2
            G = solver_cfg.sensor_noise * solver_cfg.W * float(np.sum((np.asarray(states) @ system.C[0]) ** 2))
        return blasius_system(system, G), np.asarray(states).T, {"system": system}
    raise ValueError(f"the Galerkin model needs the full operator; solver.name={name!r} provides none "
                     "(available: blasius, ginzburg_landau)")
