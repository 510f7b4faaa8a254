"""The estimators of §5 of [1], each fitted on the learning run and run on the testing run.

Every estimator returns an :class:`Estimate`: the POD coefficients of the testing run in
the common basis (the identified model's POD modes, §5.1: "a fair comparison has to be
performed on a common basis"), NaN before ``validation.t_start``, where it starts
knowing nothing of the past (the observers from a zero state; the time-delay LSE with
zero samples before it).

``observer``         the identified dynamic observer (4.3), from s or from several sensors
                     (subspace identification with several inputs)
``galerkin_kalman``  the Galerkin model (3.1)-(3.2) of the full system with its Kalman
                     filter (3.3)-(3.4); X_e written in the common basis
``lse``              linear stochastic estimation (5.1), static or with time delays

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import galerkin as gal
from .. import ident as ident_mod
from .. import lse as lse_mod
from .. import observer as obs
from ..kalman import kalman_predictor, run_kalman_predictor
from ..pod import project as pod_project
from ..sources import get_source
from ..stages import PODResult, identify_observer
from ..compare.config import EstimatorConfig


@dataclass
class CompareData:
    """What every estimator of a comparison shares: the runs, the POD basis, the plan.

    ``cache`` holds what is expensive and shared (the full system, its impulse response
    and their Gram matrix), filled on first use.
    """

    cfg: Any
    plan: Any
    learn: Any
    test: Any
    pr: PODResult
    cache_root: Path
    cache: dict = field(default_factory=dict)

    @property
    def n0(self) -> int:
        return self.plan.val_i0

    def sensors(self, names, which: str = "test") -> np.ndarray:
        ds = self.test if which == "test" else self.learn
        return lse_mod.sensor_matrix(ds.s, ds.sensors, names)

    def pulse(self) -> np.ndarray:
        """A unit pulse of s at lag 0, as long as the FIT window, (1, n_lags)."""
        a, b = self.plan.window
        p = np.zeros((1, b - a))
        p[0, 0] = 1.0
        return p

    def start_nan(self, Y_from_n0: np.ndarray) -> np.ndarray:
        """(k, n_test) with NaN before n0 and ``Y_from_n0`` (k_e <= k rows; zero rows after) from n0."""
        k = self.pr.Y_test.shape[0]
        Y = np.full((k, self.test.n_time), np.nan)
        Y[:, self.n0 :] = 0.0
        Y[: Y_from_n0.shape[0], self.n0 :] = Y_from_n0
        return Y


@dataclass(frozen=True)
class Estimate:
    """An estimator's output on the testing run.

    Attributes
    ----------
    Y_est : (k, n_test) ndarray
        POD coefficients in the common basis, NaN before ``validation.t_start``.
    sensors : tuple of str
    n_parameters : int
        Numbers the estimator stores to map its inputs to Y (matrices of the recursion, gains, output maps).
    seconds_fit, seconds_run : float
    requires : str
        What building it needs, in the words of §3.3 and §5.2 of [1].
    extra : dict
        Kind-specific scalar diagnostics (spectral radii, the Galerkin model's stability).
    impulse : (k, n_lags) ndarray or None
        Response of the estimate to a unit pulse of s at lag 0 (single-sensor estimators; Fig. 13).
    """

    Y_est: np.ndarray
    sensors: tuple
    n_parameters: int
    seconds_fit: float
    seconds_run: float
    requires: str
    extra: dict = field(default_factory=dict)
    impulse: np.ndarray | None = None


def identify_multi_input(cfg: Any, plan: Any, U: np.ndarray, Y: np.ndarray,
                         C_exact: np.ndarray | None = None) -> obs.Observer:
    """The identified observer (4.3) with several sensors as inputs, U (m, n_snap) and Y (k, n_snap).

    Identified by :func:`dynobs.ident.identify` with ``ident.*`` (every method takes several
    inputs; the horizons follow :func:`dynobs.ident.plan_horizons`). ``C_exact`` (m, k): the
    sensors' functionals on the modes (4.5), a NaN row where unknown, for the reconstruction of
    each sensor by the sensor noise model (else C~ of 4.6).
    """
    C_w = obs.c_least_squares(U, Y)  # Eq. (4.6)
    C_rec = C_w if C_exact is None else np.where(np.isfinite(C_exact), C_exact, C_w)
    model = ident_mod.identify(U, Y, plan.order, cfg.ident, C_w, C_rec)  # several inputs, any method
    return obs.build_observer(model, U, Y)


def run_observer_estimator(d: CompareData, e: EstimatorConfig) -> Estimate:
    """The identified observer (§4.3) from s (the pipeline's) or from several sensors."""
    names = lse_mod.layout_signals(e.layout, e.sensors)
    sec = d.plan.section
    t0 = time.perf_counter()
    if names == ("s",):
        _, ob = identify_observer(d.cfg, d.plan, d.learn, d.pr)
    else:
        ops = d.learn.sensor_ops
        C_exact = np.vstack([obs.c_exact(ops[n], d.pr.pod.modes) if n in ops else np.full((1, d.pr.pod.k), np.nan)
                             for n in names])  # Eq. (4.5) where the sensor's functional is known
        ob = identify_multi_input(d.cfg, d.plan, d.sensors(names, "learn")[:, sec], d.pr.Y_learn[:, sec], C_exact)
    t1 = time.perf_counter()
    Ye = obs.run_observer(ob.A_s, ob.L, d.sensors(names)[:, d.n0 :])  # Eq. (4.3) from Y_e = 0
    k, m = ob.L.shape
    h = obs.run_observer(ob.A_s, ob.L, d.pulse()) if m == 1 else None
    return Estimate(d.start_nan(Ye), names, k * k + k * m, t1 - t0, time.perf_counter() - t1,
                    "sensors and snapshots of a learning run", {"rho_A_s": ob.rho_A_s, "rho_A_w": ob.rho_A_w}, h)


# ---- the Galerkin-Kalman observer (§3, §5.1) --------------------------------------------------------


def galerkin_inputs(d: CompareData) -> tuple[gal.FullSystem, np.ndarray, np.ndarray]:
    """The full system, its impulse response (n, K) (lags 1..K) and their Gram matrix X^T H X, cached."""
    if "galerkin" not in d.cache:
        full, X, _ = get_source(d.cfg.solver.name).full_system(d.cfg.solver, cache_dir=d.cache_root / "datasets",
                                                               progress=d.cfg.progress)
        X = X[:, 1:]  # h(0) = 0
        d.cache["galerkin"] = (full, X, X.T @ full.energy_apply(X))
    return d.cache["galerkin"]


def impulse_columns(n_lags: int, dt: float, stride: int, length: float | None) -> np.ndarray:
    """Indices of the impulse-response snapshots used: every ``stride``-th lag up to ``length``."""
    last = n_lags if length is None else min(n_lags, int(round(length / dt)))
    idx = np.arange(0, last, stride)
    if idx.size < 2:
        raise ValueError(f"galerkin.impulse_stride={stride} and galerkin.impulse_length={length} leave "
                         f"{idx.size} impulse-response snapshot(s); use a shorter stride or a longer length")
    return idx


def galerkin_modes(d: CompareData, k: int, stride: int, length: float | None) -> gal.ImpulsePOD:
    """POD modes of the sampled impulse response (Barbagallo et al. 2009) from the cached Gram matrix."""
    full, X, gram = galerkin_inputs(d)
    idx = impulse_columns(X.shape[1], full.dt, stride, length)
    return gal.impulse_pod(full, X[:, idx], k, gram=gram[np.ix_(idx, idx)])


def common_basis(d: CompareData, full: gal.FullSystem, Phi: np.ndarray) -> np.ndarray:
    """T (k_id, k): Galerkin coefficients -> coefficients on the identified model's POD basis (§5.1)."""
    pod = d.pr.pod
    return (pod.modes * pod.weights[:, None]).T @ (full.M_snap @ Phi)


def galerkin_estimate(d: CompareData, go: gal.GalerkinObserver, full: gal.FullSystem,
                      T: np.ndarray | None = None) -> np.ndarray:
    """The Galerkin-Kalman estimate on the testing run in the common basis (k_id, n_test); T from :func:`common_basis`."""
    Xe = go.estimate(d.test.s[None, d.n0 :])  # Eq. (3.3) from X_e = 0
    return d.start_nan((common_basis(d, full, go.Phi) if T is None else T) @ Xe)


def run_galerkin_estimator(d: CompareData, e: EstimatorConfig) -> Estimate:
    """§3.1-3.2: POD of w's impulse response over the full domain, projection, ZOH, Kalman filter."""
    g = d.cfg.galerkin
    k = d.cfg.pod.k if g.k is None else g.k
    t0 = time.perf_counter()
    full, _, _ = galerkin_inputs(d)
    ip = galerkin_modes(d, k, g.impulse_stride, g.impulse_length)
    go = gal.galerkin_observer(full, ip.modes, G=g.G, method=g.riccati, eigenvalues=ip.eigenvalues)
    t1 = time.perf_counter()
    T = common_basis(d, full, go.Phi)
    Y = galerkin_estimate(d, go, full, T)
    k_id = d.pr.Y_test.shape[0]
    h = T @ go.estimate(d.pulse())
    return Estimate(Y, ("s",), k * k + k + k_id * k, t1 - t0, time.perf_counter() - t1,
                    "the linearised operator, the noise distribution F_w and variance W, an impulse response of w",
                    {"rho_A_s": go.rho_A_s, "rho_A_w": go.rom.rho, "growth_rate": go.growth_rate, "galerkin_k": k,
                     "n_impulse_snapshots": ip.n_snap}, h)


# ---- linear stochastic estimation (§5.2) ------------------------------------------------------------


def lse_learning_record(d: CompareData, e: EstimatorConfig) -> slice:
    """Samples of the learning run R~ is fitted on, with the q + first_lag - 1 samples of history before."""
    if e.learn == "section":
        a, b = d.plan.section.start, d.plan.section.stop
    else:
        a, b = int(round(d.cfg.ident.t0 / d.plan.dt)), d.learn.n_time
    return slice(max(0, a - (e.q + e.first_lag - 1)), b)


def fit_layout(d: CompareData, e: EstimatorConfig) -> tuple[lse_mod.LSE, tuple]:
    """R~ of (5.1) (with delays) for the layout of ``e`` on its learning record."""
    names = lse_mod.layout_signals(e.layout, e.sensors)
    k = d.cfg.pod.k if e.n_modes is None else e.n_modes
    rec = lse_learning_record(d, e)
    S = d.sensors(names, "learn")[:, rec]
    return lse_mod.fit_lse(S, d.pr.Y_learn[:k, rec], e.q, e.first_lag, e.ridge), names


def run_lse_estimator(d: CompareData, e: EstimatorConfig) -> Estimate:
    """LSE (5.1): Y_e(n) = R~ S(n), or with q delays per sensor; the other modes are estimated as 0."""
    t0 = time.perf_counter()
    est, names = fit_layout(d, e)
    t1 = time.perf_counter()
    Y = d.start_nan(est.estimate(d.sensors(names)[:, d.n0 :]))
    h = est.estimate(d.pulse()) if len(names) == 1 else None
    return Estimate(Y, names, est.n_parameters, t1 - t0, time.perf_counter() - t1,
                    "sensors and snapshots of a learning run", {}, h)


# ---- the Kalman filter of the true system (where the solver knows it) ------------------------------------


def run_true_kalman_estimator(d: CompareData, e: EstimatorConfig) -> Estimate:
    """The Kalman predictor (3.3)-(3.4) of the true sampled system, driven by s: the best linear
    estimator from the past of s, the limit of every other estimator here (an oracle)."""
    t0 = time.perf_counter()
    ts = get_source(d.cfg.solver.name).true_system(d.cfg.solver)
    L = kalman_predictor(ts.A, ts.B_w, ts.C_s, ts.W, ts.G)
    t1 = time.perf_counter()
    Y = pod_project(d.pr.pod, ts.M_snap @ run_kalman_predictor(ts.A, ts.C_s, L, d.test.s[None, d.n0 :]))
    h = pod_project(d.pr.pod, ts.M_snap @ run_kalman_predictor(ts.A, ts.C_s, L, d.pulse()))
    n = ts.A.shape[0]
    return Estimate(d.start_nan(Y), ("s",), n * n + n, t1 - t0, time.perf_counter() - t1,
                    "the true system and its noise covariances (an oracle)",
                    {"rho_A_s": float(np.abs(np.linalg.eigvals(ts.A - L @ ts.C_s)).max())}, h)


#: estimator kind -> runner
RUNNERS: dict[str, Callable[[CompareData, EstimatorConfig], Estimate]] = {
    "observer": run_observer_estimator,
    "galerkin_kalman": run_galerkin_estimator,
    "lse": run_lse_estimator,
    "true_kalman": run_true_kalman_estimator,
}
