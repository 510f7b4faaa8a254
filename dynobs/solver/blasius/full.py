"""The full state of the boundary layer as a linear system (capability ``full_state``).

The Galerkin model of §3 of [1] is projected from it: state psi (streamfunction),
u = psi_y, v = -psi_x; the energy int (u^2 + v^2) dx dy over the whole computational
domain (fringe included, so that it is a norm of the state) with the solver's own
velocity map and quadrature (trapezoid in x, Clenshaw–Curtis in y); A = M^-1 L and
f = M^-1 F_w from M dpsi/dt = L psi + F_w w; the impulse response of w by the solver's
Crank–Nicolson stepper (:func:`dynobs.solver.blasius.responses.impulse_response_state`, cached with
the other impulse responses and made in the same stepping).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...sources.base import FullSystem
from ..spectral import trapezoid_weights
from .config import Config
from .responses import impulse_cache_dir, impulse_response_state
from .operators import BlasiusSystem, build_system
from .stepper import BlockTridiagLU


def full_operator(system: BlasiusSystem, G: float = 0.0) -> FullSystem:
    """The Blasius LNS system (:class:`~dynobs.solver.blasius.operators.BlasiusSystem`) as a :class:`FullSystem`.

    ``G`` is the absolute sensor-noise variance (``solver.sensor_noise`` times var(s)).
    """
    wn = system.wn
    ny_all = len(wn.y)
    # the solver's own velocity map, on every column and every Chebyshev point
    Q = system.velocity_map(np.arange(system.n_x), np.arange(ny_all))
    wxy = (wn.quad[:, None] * trapezoid_weights(system.x)[None, :]).ravel()
    lu_M = BlockTridiagLU(system.blocks_M)
    L = system.L
    cfg = system.cfg
    return FullSystem(
        n=system.n, apply_A=lambda X: lu_M.solve(L @ X), f=lu_M.solve(system.F_w), Q=Q,
        weights=np.concatenate([wxy, wxy]), C_s=system.C[0:1], M_snap=system.M_snap, dt=float(cfg.dt), n_sub=1,
        noise_var=float(cfg.W), G=float(G),
    )


def full_system(cfg: Config, *, cache_dir: Path, progress: bool = True,
                length: float | None = None) -> tuple[FullSystem, np.ndarray, dict]:
    """The full system and its impulse response of w over the whole domain, (n, K+1).

    ``cache_dir`` is the datasets directory (as for :func:`~.run.noise_response`): the
    response is cached with the solver's other impulse responses (``solver.impulse_cache``).

    ``length`` (time units) defaults to the preset's ``impulse_time``; the extras hold the
    :class:`BlasiusSystem` (``"system"``). The sensor-noise variance is
    G = ``solver.sensor_noise`` var(s), var(s) = W sum_k (C_s psi(k dt))^2.
    """
    system = build_system(cfg)
    where = impulse_cache_dir(cfg, Path(cache_dir) / "dataset")  # beside the responses of w and u
    states = impulse_response_state(system, cache_dir=where, impulse_time=length, progress=progress)
    G = 0.0
    if cfg.sensor_noise > 0:
        G = cfg.sensor_noise * cfg.W * float(np.sum((np.asarray(states) @ system.C[0]) ** 2))
    return full_operator(system, G), np.asarray(states).T, {"system": system}
