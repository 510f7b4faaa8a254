"""The Blasius boundary layer of section 2.2 of [1]: neutral curve, dispersion, group velocity.

Lengths are scaled by the local displacement thickness delta*(x) and velocities by
U_inf in the local problem, Re = Re_{delta*}(x); conversion to the inlet units of [1]
(delta_0*, U_inf) uses delta*(x)/delta_0* = sqrt(1 + x/x0) from
:mod:`dynobs.solver.baseflow`: omega_inlet = omega_local / (delta*/delta_0*),
alpha_inlet = alpha_local / (delta*/delta_0*).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014), "A dynamic observer to
    capture and control perturbation energy in noise amplifiers".
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq, minimize_scalar

from dynobs.solver.baseflow import BlasiusSolution, virtual_origin

from .branches import (SpatialMode, _overlap, continue_spatial_mode, refine_spatial_mode,
                       track_spatial_branch, ts_spatial_mode)
from .config import StabilityConfig, check_positive
from .orr_sommerfeld import OrrSommerfeld, blasius_operator

log = logging.getLogger(__name__)


def _scale(x: ArrayLike, re_inlet: float) -> NDArray:
    """delta*(x)/delta_0* = sqrt(1 + x/x0) (:mod:`dynobs.solver.baseflow`)."""
    return np.sqrt(1.0 + np.asarray(x, dtype=float) / virtual_origin(re_inlet))


def _blasius_op(config: StabilityConfig, solution: BlasiusSolution | None) -> OrrSommerfeld:
    return blasius_operator(config.re_inlet, config.n_cheb, config.y_max, config.y_half, solution)


def neutral_frequencies(op: OrrSommerfeld, omega_min: float, omega_max: float,
                        n_scan: int = 24) -> tuple[SpatialMode, SpatialMode]:
    """Branch I and II of the spatial neutral curve, -Im alpha(omega) = 0, at ``op.re``.

    Parameters
    ----------
    op : OrrSommerfeld
    omega_min, omega_max : float
        Real-frequency interval (units of ``op``) that must contain both neutral points.
    n_scan : int
        Points of the bracketing scan of the TS branch.

    Returns
    -------
    lower, upper : SpatialMode
        The neutral modes (alpha real to ~1e-12), lower and upper frequency.

    Raises
    ------
    RuntimeError
        If the scan does not show exactly one unstable band.

    Notes
    -----
    1. Seed the TS mode at the middle of the interval (:func:`ts_spatial_mode`).
    2. Continue it over ``n_scan`` equispaced frequencies.
    3. In each bracket where -alpha_i changes sign, Brent's method (xtol 1e-13) on
       -alpha_i(omega), each evaluation continuing the branch from the bracket end.
    """
    omegas = np.linspace(omega_min, omega_max, n_scan)
    seed = ts_spatial_mode(op, 0.5 * (omega_min + omega_max))
    modes = track_spatial_branch(op, omegas, seed)
    growth = np.array([-m.alpha.imag for m in modes])
    idx = np.where(np.sign(growth[:-1]) != np.sign(growth[1:]))[0]
    if idx.size != 2 or growth[idx[0] + 1] <= 0.0:
        raise RuntimeError(f"expected one unstable band of the TS branch in omega in "
                           f"[{omega_min:.4g}, {omega_max:.4g}] at re={op.re:.6g}; found sign "
                           f"changes at {omegas[idx]}; widen stability.f_scan or raise n_scan")
    roots = []
    for i in idx:
        left = modes[i]

        def growth_at(omega: float, left: SpatialMode = left) -> float:
            return -continue_spatial_mode(op, left, omega).alpha.imag

        omega_n = brentq(growth_at, omegas[i], omegas[i + 1], xtol=1e-13, rtol=1e-13)
        roots.append(continue_spatial_mode(op, left, omega_n))
    return roots[0], roots[1]


@dataclass(frozen=True)
class CriticalPoint:
    """Minimum Reynolds number of the neutral curve (local units).

    Attributes
    ----------
    re : float
        Re_{delta*, crit}.
    omega, alpha : float
        Frequency and wavenumber (local displacement-thickness units) there.
    """

    re: float
    omega: float
    alpha: float


def _max_growth(op: OrrSommerfeld, bounds: tuple[float, float]) -> SpatialMode:
    """The TS mode of maximum spatial growth -alpha_i over real omega in ``bounds``."""
    seed = ts_spatial_mode(op, 0.5 * (bounds[0] + bounds[1]))
    cache = {"mode": seed}

    def alpha_i(omega: float) -> float:
        cache["mode"] = continue_spatial_mode(op, cache["mode"], omega)
        return cache["mode"].alpha.imag

    res = minimize_scalar(alpha_i, bounds=bounds, method="bounded",
                          options={"xatol": 1e-9, "maxiter": 200})
    mode = continue_spatial_mode(op, cache["mode"], float(res.x))
    if not bounds[0] + 1e-6 < mode.omega < bounds[1] - 1e-6:
        raise RuntimeError(f"maximum growth at re={op.re:.6g} lies on the edge of the omega bounds "
                           f"{bounds}; widen stability.omega_crit_bounds")
    return mode


def critical_reynolds(op: OrrSommerfeld, re_bracket: tuple[float, float] = (400.0, 700.0),
                      omega_bounds: tuple[float, float] = (0.07, 0.15)) -> CriticalPoint:
    """Critical Reynolds number: the root in Re of max_omega(-alpha_i) = 0.

    Parameters
    ----------
    op : OrrSommerfeld
        Operator of the profile (its ``re`` is ignored).
    re_bracket : tuple of float
        Re interval with a stable and an unstable end.
    omega_bounds : tuple of float
        Interval of real omega containing the frequency of maximum growth.

    Returns
    -------
    CriticalPoint
    """
    best: dict[str, SpatialMode] = {}

    def g(re: float) -> float:
        best["mode"] = _max_growth(op.with_re(re), omega_bounds)
        return -best["mode"].alpha.imag

    re_c = brentq(g, *re_bracket, xtol=1e-9, rtol=1e-12)
    mode = _max_growth(op.with_re(re_c), omega_bounds)
    return CriticalPoint(re=float(re_c), omega=mode.omega, alpha=float(mode.alpha.real))


@dataclass(frozen=True)
class DispersionRelation:
    """Spatial TS dispersion relation at one station, inlet units.

    Attributes
    ----------
    x, re_local : float
        Station and its Re_{delta*}.
    omega : (n,) ndarray
        Real frequencies (inlet units).
    alpha : (n,) complex ndarray
        Wavenumbers (inlet units); -alpha.imag > 0 is spatial growth.
    group_velocity : (n,) ndarray
        Real-axis group velocity 1 / (d alpha_r / d omega) (units of U_inf).
    """

    x: float
    re_local: float
    omega: NDArray
    alpha: NDArray
    group_velocity: NDArray


def spatial_dispersion(op: OrrSommerfeld, x: float, omega_inlet: ArrayLike,
                       re_inlet: float = 1000.0) -> DispersionRelation:
    """TS branch alpha(omega) at station ``x`` for inlet-unit frequencies ``omega_inlet``.

    ``op`` is the Blasius operator in local units (its ``re`` is replaced by
    Re_{delta*}(x)); omega_local = omega_inlet d, alpha_inlet = alpha_local / d with
    d = delta*(x)/delta_0*.
    """
    d = float(_scale(x, re_inlet))
    local = op.with_re(re_inlet * d)
    omega_inlet = np.asarray(omega_inlet, dtype=float)
    omega_local = omega_inlet * d
    seed = ts_spatial_mode(local, float(np.median(omega_local)))
    modes = track_spatial_branch(local, omega_local, seed)
    alpha = np.array([m.alpha for m in modes]) / d
    vg = np.array([m.group_velocity for m in modes])
    return DispersionRelation(x=float(x), re_local=re_inlet * d, omega=omega_inlet, alpha=alpha,
                              group_velocity=vg)


def n_factor(omega_inlet: float, x_start: float, x_end: float, re_inlet: float = 1000.0,
             n_quad: int = 24, op: OrrSommerfeld | None = None) -> float:
    """Amplification N = ln(A(x_end)/A(x_start)) = int -alpha_i(x) dx of a TS wave.

    Parameters
    ----------
    omega_inlet : float
        Real frequency in inlet units (fixed physical frequency).
    x_start, x_end : float
        Integration limits (inlet units, x_end > x_start > -x0).
    re_inlet : float
        Re_{delta_0*}.
    n_quad : int
        Gauss--Legendre nodes (the integrand is smooth in x).
    op : OrrSommerfeld, optional
        Blasius operator in local units (default: ``blasius_operator`` defaults).

    Returns
    -------
    float
        The signed integral of the local spatial growth rate in inlet units,
        -alpha_i,inlet(x) = -alpha_i,local(Re_{delta*}(x), omega_inlet d(x)) / d(x);
        damping upstream of branch I and downstream of branch II counts negatively.

    Raises
    ------
    ValueError
        For a non-positive frequency, x_end <= x_start or n_quad < 2.
    """
    check_positive("omega_inlet", omega_inlet)
    if not x_end > x_start > -virtual_origin(re_inlet):
        raise ValueError(f"need x_end > x_start > -x0; received x_start={x_start}, x_end={x_end}")
    if n_quad < 2:
        raise ValueError(f"n_quad must be >= 2; received n_quad={n_quad}")
    op = blasius_operator(re_inlet) if op is None else op
    nodes, weights = np.polynomial.legendre.leggauss(n_quad)
    xs = 0.5 * (x_end - x_start) * nodes + 0.5 * (x_end + x_start)
    d = _scale(xs, re_inlet)
    growth = np.empty(n_quad)
    mode = None
    for k in range(n_quad):
        local = op.with_re(re_inlet * d[k])
        omega_local = omega_inlet * d[k]
        if mode is None:
            mode = ts_spatial_mode(local, omega_local)
        else:  # same physical wave: alpha_inlet ~ constant, so scale the local guess
            guess = mode.alpha * d[k] / d[k - 1]
            new = refine_spatial_mode(local, omega_local, guess, mode.v)
            if _overlap(new.v, mode.v) < 0.9:
                log.debug("n_factor: reseeding the TS mode at x=%.4g", xs[k])
                new = ts_spatial_mode(local, omega_local)
            mode = new
        growth[k] = -mode.alpha.imag / d[k]
    return float(0.5 * (x_end - x_start) * weights @ growth)


@dataclass(frozen=True)
class StabilityAnalysis:
    """Results of :func:`run_stability_analysis` (figures 2 and 3 of [1]).

    Attributes
    ----------
    x : (n_x,) ndarray
        Stations of the neutral curve, inlet units.
    re_local : (n_x,) ndarray
        Re_{delta*}(x).
    omega_lo_curve, omega_hi_curve : (n_x,) ndarray
        Branch I and II neutral frequencies, inlet units.
    alpha_lo_curve, alpha_hi_curve : (n_x,) ndarray
        Neutral wavenumbers, inlet units.
    re_crit, omega_crit, alpha_crit : float
        Critical point of the Blasius neutral curve (local units).
    omega_lo_inlet, omega_hi_inlet, omega_lo_outlet, omega_hi_outlet : float
        Unstable band at x = 0 and x = x_max, inlet units.
    dispersion : tuple of DispersionRelation
        At ``config.dispersion_x``.
    group_velocity : float
        Real-axis v_g at the frequency of maximum spatial growth at the middle station.
    omega_max_growth_middle : float
        That frequency (inlet units).
    group_velocity_band_mean : float
        v_g averaged over the unstable band and over the stations in ``band_average_x``.
    config : StabilityConfig
    """

    x: NDArray
    re_local: NDArray
    omega_lo_curve: NDArray
    omega_hi_curve: NDArray
    alpha_lo_curve: NDArray
    alpha_hi_curve: NDArray
    re_crit: float
    omega_crit: float
    alpha_crit: float
    omega_lo_inlet: float
    omega_hi_inlet: float
    omega_lo_outlet: float
    omega_hi_outlet: float
    dispersion: tuple[DispersionRelation, ...]
    group_velocity: float
    omega_max_growth_middle: float
    group_velocity_band_mean: float
    config: StabilityConfig


def run_stability_analysis(config: StabilityConfig | None = None,
                           solution: BlasiusSolution | None = None) -> StabilityAnalysis:
    """Neutral curve, critical Reynolds number, dispersion relations and group velocity.

    Parameters
    ----------
    config : StabilityConfig, optional
    solution : BlasiusSolution, optional
        Precomputed similarity solution.

    Returns
    -------
    StabilityAnalysis

    Notes
    -----
    1. Blasius operator in local units (the profile does not depend on x).
    2. At each station, neutral frequencies by :func:`neutral_frequencies` over
       omega_local in Re_{delta*}(x) * f_scan; rescaled to inlet units (section 2.2 of [1]).
    3. Critical Re by :func:`critical_reynolds`.
    4. Dispersion relations at ``dispersion_x`` (figure 3 of [1]).
    5. v_g at maximum growth at the middle station and its mean over the unstable band
       (5 Gauss--Legendre frequencies per station) for x in ``band_average_x``.
    """
    cfg = StabilityConfig() if config is None else config
    cfg.validate()
    op = _blasius_op(cfg, solution)
    x = np.linspace(0.0, cfg.x_max, cfg.n_stations)
    d = _scale(x, cfg.re_inlet)
    re_local = cfg.re_inlet * d
    lo = np.empty((cfg.n_stations, 2))
    hi = np.empty((cfg.n_stations, 2))
    vg_means = []
    gl_nodes = 0.5 * (np.polynomial.legendre.leggauss(5)[0] + 1.0)
    for k in range(cfg.n_stations):
        local = op.with_re(re_local[k])
        m_lo, m_hi = neutral_frequencies(local, cfg.f_scan[0] * re_local[k],
                                         cfg.f_scan[1] * re_local[k], cfg.n_scan)
        lo[k] = m_lo.omega / d[k], m_lo.alpha.real / d[k]  # local -> inlet units
        hi[k] = m_hi.omega / d[k], m_hi.alpha.real / d[k]
        if cfg.band_average_x[0] <= x[k] <= cfg.band_average_x[1]:
            omegas = m_lo.omega + gl_nodes * (m_hi.omega - m_lo.omega)
            modes = track_spatial_branch(local, omegas, m_lo)
            vg_means.append(np.mean([m.group_velocity for m in modes]))
    if not vg_means:
        raise ValueError(f"stability.band_average_x={cfg.band_average_x} contains no station; "
                         "widen it or raise stability.n_stations")
    crit = critical_reynolds(op, cfg.re_crit_bracket, cfg.omega_crit_bounds)
    omega_grid = np.linspace(*cfg.dispersion_omega_inlet, cfg.n_dispersion)
    dispersion = tuple(spatial_dispersion(op, xd, omega_grid, cfg.re_inlet) for xd in cfg.dispersion_x)

    x_mid = 0.5 * cfg.x_max
    d_mid = float(_scale(x_mid, cfg.re_inlet))
    re_mid = cfg.re_inlet * d_mid
    band_mid = neutral_frequencies(op.with_re(re_mid), cfg.f_scan[0] * re_mid,
                                   cfg.f_scan[1] * re_mid, cfg.n_scan)
    peak = _max_growth(op.with_re(re_mid), (band_mid[0].omega, band_mid[1].omega))
    return StabilityAnalysis(
        x=x, re_local=re_local, omega_lo_curve=lo[:, 0], omega_hi_curve=hi[:, 0],
        alpha_lo_curve=lo[:, 1], alpha_hi_curve=hi[:, 1],
        re_crit=crit.re, omega_crit=crit.omega, alpha_crit=crit.alpha,
        omega_lo_inlet=float(lo[0, 0]), omega_hi_inlet=float(hi[0, 0]),
        omega_lo_outlet=float(lo[-1, 0]), omega_hi_outlet=float(hi[-1, 0]),
        dispersion=dispersion, group_velocity=peak.group_velocity,
        omega_max_growth_middle=peak.omega / d_mid,
        group_velocity_band_mean=float(np.mean(vg_means)), config=cfg)
