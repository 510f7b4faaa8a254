"""Verification of the Blasius LNS solver against local stability theory (numerics only).

:func:`run_verification` returns a dict of metrics and arrays for figures;
:func:`dynobs.tracking.figures.stability.plot_verification` draws them.

Experiments
-----------
1. **TS waves vs Orr--Sommerfeld.** Harmonic forcing F_w e^{i omega t}: the periodic
   state solves (L - i omega M) psi_hat = -F_w exactly (no transient; Crank--Nicolson
   only warps omega by (2/dt) tan(omega dt/2), 5e-5 relative). From the wall shear
   tau(x): N_LNS = ln|tau(800)/tau(300)| against N_OS = int_300^800 -alpha_i dx of
   parallel theory (:func:`dynobs.stability.blasius.n_factor`), and the mean wavenumber
   d arg(tau)/dx over [300, 800] against the mean alpha_r of theory.
   ``ts_nfactor_rel_err`` (worst over frequencies) = |N_LNS - N_OS| / |N_OS|: the
   non-parallel difference (wall-shear growth of the full LNS vs parallel theory).
2. **Wave packet.** Impulse response of the sensors: Hilbert envelope peaks at the
   sensor s (x = 200) and at x = 800 -> ``packet_group_velocity`` = 600 / delay.
3. **Fringe reflection.** Same harmonic forcing with the physical domain extended by
   ``reflection_extension`` (fringe moved downstream):
   ``reflection_ratio`` = max over x in [200, 800] of |tau - tau_long| / max |tau_long|
   (a reflected wave reaches the whole domain); ``fringe_footprint_950``: the local
   change at x = 950, within the fringe's upstream influence.
4. **Grid convergence.** Transfer functions of s and cp at ``convergence_omegas`` and
   the N-factor at 0.05 on the preset and on the next finer preset:
   ``grid_rel_change`` = worst relative change.
5. **Global stability.** Shift-invert Arnoldi (``scipy.sparse.linalg.eigs``) at shifts
   i omega on the imaginary axis: ``max_growth_rate`` = largest Re(lambda) found.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from pathlib import Path

import numpy as np
import scipy.signal as ssig
import scipy.sparse.linalg as sla

from dynobs.solver.blasius import Config, build_system, impulse_response
from dynobs.solver.blasius.operators import BlasiusSystem, wall_shear_row
from dynobs.solver.blasius.stepper import factor_combination
from .blasius import n_factor, spatial_dispersion
from .orr_sommerfeld import blasius_operator

log = logging.getLogger(__name__)

FINER = {"tiny": "quick", "quick": "paper", "paper": "fine"}


def wall_shear_response(system: BlasiusSystem, omega: float) -> tuple[np.ndarray, np.ndarray]:
    """Complex wall shear tau_hat(x) at the columns and sensor responses for F_w e^{i omega t}."""
    lu = factor_combination(system, -1j * omega, 1.0 + 0j)
    psi = lu.solve(-system.F_w.astype(complex))
    tau_row = wall_shear_row(system.wn)
    return psi.reshape(system.n_x, system.n_y) @ tau_row, system.C.astype(complex) @ psi


def ts_comparison(system: BlasiusSystem, omega: float, x0: float = 300.0, x1: float = 800.0) -> dict:
    """N-factor and wavenumber of the LNS TS wave vs parallel OS theory."""
    tau, sens = wall_shear_response(system, omega)
    x = system.x
    i0, i1 = int(np.argmin(abs(x - x0))), int(np.argmin(abs(x - x1)))
    n_lns = float(np.log(abs(tau[i1]) / abs(tau[i0])))
    phase = -np.unwrap(np.angle(tau))  # e^{i(omega t - alpha x)}
    alpha_lns = float((phase[i1] - phase[i0]) / (x[i1] - x[i0]))
    n_os = n_factor(omega, x[i0], x[i1], re_inlet=system.cfg.re)
    op = blasius_operator(system.cfg.re)
    g, wg = np.polynomial.legendre.leggauss(6)
    xs = 0.5 * (x[i1] - x[i0]) * g + 0.5 * (x[i1] + x[i0])
    a_os = np.array([spatial_dispersion(op, float(xx), [omega], system.cfg.re).alpha[0] for xx in xs])
    alpha_os = float(0.5 * wg @ a_os.real)
    return dict(omega=omega, n_lns=n_lns, n_os=float(n_os), n_rel_err=abs(n_lns - n_os) / abs(n_os),
                alpha_lns=alpha_lns, alpha_os=alpha_os,
                alpha_rel_err=abs(alpha_lns - alpha_os) / abs(alpha_os),
                x=x, tau=tau, sensors=sens, x_os=xs, alpha_os_x=a_os)


def packet_group_velocity(system: BlasiusSystem, *, cache_dir: Path | None, progress: bool,
                          x_far: float = 800.0) -> dict:
    """Group velocity of the impulse wave packet between the sensor s and ``x_far``."""
    names = system.sensor_names
    ir = impulse_response(system, cache_dir=cache_dir, progress=progress)
    far = [i for i, n in enumerate(names) if n.startswith("lse17_150_950_")]
    xs_far = [150 + 50 * int(names[i][-2:]) for i in far]
    j_far = far[int(np.argmin(abs(np.array(xs_far) - x_far)))]
    t = system.cfg.dt * np.arange(ir.signals.shape[1])

    def peak(sig: np.ndarray) -> float:
        env = np.abs(ssig.hilbert(sig))
        k = int(np.argmax(env))
        if 0 < k < len(env) - 1:  # parabolic refinement
            a, b, c = np.log(env[k - 1: k + 2])
            k = k + 0.5 * (a - c) / (a - 2 * b + c)
        return float(k * system.cfg.dt)

    x_s = system.cfg.sensor_s.x + 0.5 * system.cfg.sensor_s.width
    x_f = 150 + 50 * int(names[j_far][-2:]) + 0.5 * system.cfg.array_width
    t_s, t_f = peak(ir.signals[0]), peak(ir.signals[j_far])
    return dict(packet_group_velocity=(x_f - x_s) / (t_f - t_s), t_peak_s=t_s, t_peak_far=t_f,
                x_far=x_f, t=t, s=ir.signals[0], far=ir.signals[j_far], impulse_tail_ratio=ir.tail_ratio)


def reflection(cfg: Config, omegas: tuple[float, ...], extension: float) -> dict:
    """Fringe reflection: wall shear vs a domain extended by ``extension``.

    A wave reflected by the fringe travels upstream through the whole domain, so
    ``reflection_ratio`` = max over x in [200, 800] of |tau - tau_long| / max |tau_long|,
    upstream of the fringe's footprint. The footprint itself (the fringe start
    changes the field within ~150 units upstream of it: elliptic and viscous
    upstream influence, not a reflected wave) is reported separately as
    ``fringe_footprint_950``, the local relative change at x = 950, the downstream
    edge of the default snapshot window.
    """
    base = build_system(cfg)
    long_cfg = dataclasses.replace(cfg, x_length=cfg.x_length + extension,
                                   fringe=dataclasses.replace(cfg.fringe,
                                                              start=cfg.fringe.start + extension))
    long = build_system(long_cfg)
    out, worst, foot = {}, 0.0, 0.0
    m = (base.x >= 200) & (base.x <= 800)
    i950 = int(np.argmin(abs(base.x - 950)))
    for om in omegas:
        tau, _ = wall_shear_response(base, om)
        tau_l, _ = wall_shear_response(long, om)
        tau_l = tau_l[: len(tau)]
        r = float(np.max(abs(tau - tau_l)[m]) / np.max(abs(tau_l)[m]))
        out[f"reflection_ratio_{om:g}"] = r
        local = abs(tau - tau_l) / np.maximum(abs(tau_l), 1e-300)
        out[f"reflection_local_{om:g}"] = local
        out[f"fringe_footprint_950_{om:g}"] = float(local[i950])
        worst = max(worst, r)
        foot = max(foot, float(local[i950]))
    out["reflection_ratio"] = worst
    out["fringe_footprint_950"] = foot
    out["x"] = base.x
    return out


def grid_change(cfg: Config, omegas: tuple[float, ...]) -> dict:
    """Relative change of H_s, H_cp (and N at 0.05) from ``cfg.grid`` to the next finer preset."""
    fine_cfg = dataclasses.replace(cfg, grid=FINER[cfg.grid])
    res = {}
    for label, c in (("coarse", cfg), ("fine", fine_cfg)):
        s = build_system(c)
        h = {}
        for om in omegas:
            tau, sens = wall_shear_response(s, om)
            i0, i1 = int(np.argmin(abs(s.x - 300))), int(np.argmin(abs(s.x - 800)))
            h[om] = (sens[0], sens[1], float(np.log(abs(tau[i1]) / abs(tau[i0]))))
        res[label] = h
        del s
    changes = {}
    for om in omegas:
        (sc, cc, nc), (sf, cf, nf) = res["coarse"][om], res["fine"][om]
        changes[f"H_s_{om:g}"] = float(abs(sc - sf) / abs(sf))
        changes[f"H_cp_{om:g}"] = float(abs(cc - cf) / abs(cf))
        changes[f"N_{om:g}"] = float(abs(nc - nf) / abs(nf))
    return dict(grid_rel_change=max(changes.values()), grid_changes=changes,
                finer_grid=fine_cfg.grid)


def eigen_scan(system: BlasiusSystem, shifts: tuple[float, ...], k: int = 10) -> dict:
    """Eigenvalues of M^{-1} L nearest to the shifts i*omega (shift-invert Arnoldi)."""
    M = system.M.astype(complex)
    lams = []
    for om in shifts:
        sigma = 1j * om
        lu = factor_combination(system, -sigma, 1.0 + 0j)  # L - sigma M
        op = sla.LinearOperator((system.n, system.n), matvec=lambda v, lu=lu: lu.solve(M @ v),
                                dtype=complex)
        mu = sla.eigs(op, k=k, which="LM", return_eigenvectors=False, tol=1e-10, maxiter=5000)
        lams.append(sigma + 1.0 / mu)
        del lu, op  # free the factor before the next shift
    lam = np.concatenate(lams)
    return dict(max_growth_rate=float(lam.real.max()), eigenvalues=lam, shifts=np.array(shifts))


def run_verification(grid: str = "paper", *, frequencies: tuple[float, ...] = (0.05, 0.04, 0.065),
                     reflection_omegas: tuple[float, ...] = (0.05, 0.08),
                     reflection_extension: float = 300.0,
                     convergence_omegas: tuple[float, ...] = (0.03, 0.05, 0.08),
                     eigen_shifts: tuple[float, ...] = (0.0, 0.03, 0.06, 0.1, 0.2, 0.4, 0.8, 1.2),
                     cache_dir: Path | str | None = None, progress: bool = True,
                     skip: tuple[str, ...] = ()) -> dict:
    """All verification numbers for ``grid``; returns metrics + figure data.

    ``skip`` may name ``"ts"``, ``"packet"``, ``"reflection"``, ``"grid"``, ``"eigen"``.
    """
    cfg = Config(grid=grid)
    out: dict = {"grid": grid}
    timing = {}
    system = build_system(cfg)
    out["unknowns"] = system.n
    if "ts" not in skip:
        t0 = time.perf_counter()
        ts = [ts_comparison(system, om) for om in frequencies]
        out["ts"] = ts
        out["ts_nfactor_rel_err"] = max(r["n_rel_err"] for r in ts)
        out["ts_wavenumber_rel_err"] = max(r["alpha_rel_err"] for r in ts)
        timing["ts"] = time.perf_counter() - t0
    if "packet" not in skip:
        t0 = time.perf_counter()
        out["packet"] = packet_group_velocity(system, cache_dir=None if cache_dir is None else Path(cache_dir),
                                              progress=progress)
        out["packet_group_velocity"] = out["packet"]["packet_group_velocity"]
        timing["packet"] = time.perf_counter() - t0
    if "eigen" not in skip:
        t0 = time.perf_counter()
        out["eigen"] = eigen_scan(system, eigen_shifts)
        out["max_growth_rate"] = out["eigen"]["max_growth_rate"]
        timing["eigen"] = time.perf_counter() - t0
    del system
    if "reflection" not in skip:
        t0 = time.perf_counter()
        out["reflection"] = reflection(cfg, reflection_omegas, reflection_extension)
        out["reflection_ratio"] = out["reflection"]["reflection_ratio"]
        out["fringe_footprint_950"] = out["reflection"]["fringe_footprint_950"]
        timing["reflection"] = time.perf_counter() - t0
    if "grid" not in skip and grid in FINER:
        t0 = time.perf_counter()
        out["grid"] = grid_change(cfg, convergence_omegas)
        out["grid_rel_change"] = out["grid"]["grid_rel_change"]
        timing["grid"] = time.perf_counter() - t0
    out["timing"] = timing
    return out


METRIC_KEYS = ("ts_nfactor_rel_err", "ts_wavenumber_rel_err", "packet_group_velocity",
               "reflection_ratio", "fringe_footprint_950", "grid_rel_change", "max_growth_rate")


def metrics(result: dict) -> dict[str, float]:
    """The scalar metrics of :func:`run_verification` (for metrics.json)."""
    m = {k: float(result[k]) for k in METRIC_KEYS if k in result}
    for r in result.get("ts", []):
        m[f"ts_n_lns_{r['omega']:g}"] = r["n_lns"]
        m[f"ts_n_os_{r['omega']:g}"] = r["n_os"]
        m[f"ts_alpha_lns_{r['omega']:g}"] = r["alpha_lns"]
        m[f"ts_alpha_os_{r['omega']:g}"] = r["alpha_os"]
    if "grid" in result and isinstance(result["grid"], dict):
        m.update({f"grid_{k}": v for k, v in result["grid"]["grid_changes"].items()})
    if "reflection" in result:
        m.update({k: v for k, v in result["reflection"].items()
                  if k.startswith(("reflection_ratio_", "fringe_footprint_950_"))})
    return m
