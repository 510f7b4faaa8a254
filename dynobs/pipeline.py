"""The tasks of [1] in paper order: the one place where the stages meet.

observer (§4):  data (cached; sensor noise added) -> POD (§4.2, cached) -> identification
                on a learning section (§4.4, App. A) -> observer (§4.3) -> validation on
                the testing run (§4.5), beside the Wiener oracle -> diagnostics (§4.6)
stability (§2.2), verify_solver (§2): local theory, and the solver against it.

Each task takes the typed run config and returns a frozen result; artefacts (figures,
recordings, report) are made from results by :mod:`dynobs.tracking.artefacts`, so this
module imports neither matplotlib nor rerun.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import dataclasses
import logging
import shutil
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from . import ident as ident_mod
from . import observer as obs
from . import oracle as oracle_mod
from . import pod as pod_mod
from . import pod_run
from . import validation as val
from .config import Plan, RunConfig, make_plan
from .data import Dataset, cached_dataset, cached_entry, config_hash, publish, write_json_atomic
from .paper import PAPER, STABILITY_KEYS
from .progress import progress
from .solver import get_solver

log = logging.getLogger(__name__)


class StageTimer:
    """Wall-clock seconds per stage, reported as ``seconds_<stage>`` metrics."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}

    @contextmanager
    def __call__(self, name: str):
        t = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - t


# ---- data ------------------------------------------------------------------------------------------


#: solver keys that do not enter the simulation (the sensor noise is added afterwards)
SENSOR_NOISE_KEYS = ("sensor_noise", "sensor_noise_seed")


def solver_key(cfg: RunConfig, seed: int, n_time: int) -> dict[str, Any]:
    """What determines a simulated dataset: the solver config, the seed, the length.

    The sensor-noise keys are left out: datasets are simulated noise-free and the noise is
    added when they are loaded (:func:`add_sensor_noise`), so that every noise level shares
    one dataset. ``G = 0`` stands in their place so that datasets cached before the sensor
    noise moved out of the simulation keep their content ids.
    """
    solver = {k: v for k, v in dataclasses.asdict(cfg.solver).items() if k not in SENSOR_NOISE_KEYS}
    solver["G"] = 0.0
    return {"solver": solver, "seed": int(seed), "n_time": int(n_time)}


def get_datasets(cfg: RunConfig, plan: Plan, cache_root: Path) -> tuple[Dataset, Dataset]:
    """Learning and testing datasets, simulated once and cached (content-addressed, checked on
    every load), with the sensor noise of ``solver.sensor_noise`` added to s."""
    G = sensor_noise_variance(cfg, cache_root) if cfg.solver.sensor_noise > 0 else 0.0
    return (get_run(cfg, "learn", cfg.data.seed_learn, plan.n_learn, cache_root, G=G),
            get_run(cfg, "test", cfg.data.seed_test, plan.n_test, cache_root, G=G))


def get_run(cfg: RunConfig, role: str, seed: int, n_time: int, cache_root: Path, *, G: float,
            u: np.ndarray | None = None, extra_key: dict[str, Any] | None = None) -> Dataset:
    """One simulated run (noise seed ``seed``; actuator signal ``u`` if given), cached by content.

    The key is :func:`solver_key` plus ``extra_key`` (what produced ``u``), so runs without
    an actuator are shared by every task. The sensor signals are checked for NaN/Inf on
    every load, and white noise of variance ``G`` (Eq. 3.4a) is added to s from the
    generator of (``solver.sensor_noise_seed``, ``seed``).
    """
    solver = get_solver(cfg.solver.name)
    key = {**solver_key(cfg, seed, n_time), **(extra_key or {})}
    which = "learn" if role.startswith("learn") else "test"
    what = (f"{'learning' if which == 'learn' else 'testing'} dataset (data.seed_{which}={seed})"
            + ("" if u is None else " with the actuator excitation"))

    def make(path: Path) -> None:
        kw = {} if u is None else {"u": u}
        solver.simulate(cfg.solver, n_time=n_time, rng=np.random.default_rng(seed), path=path,
                        progress=cfg.progress, **kw)

    ds = cached_dataset(cache_root / "datasets", key, make, label=f"{cfg.solver.name}-{role}", what=what)
    _check_finite_once(ds, key=f"data ({role} run, seed {seed})")
    if G > 0:
        ds = add_sensor_noise(ds, G, np.random.default_rng([cfg.solver.sensor_noise_seed, seed]))
    return ds


def noise_response(cfg: RunConfig, cache_root: Path) -> oracle_mod.NoiseResponse | None:
    """The solver's responses to its noise inputs (``noise_response``), or None if it has none."""
    solver = get_solver(cfg.solver.name)
    if not hasattr(solver, "noise_response"):
        return None
    return solver.noise_response(cfg.solver, data_dir=cache_root / "datasets", progress=cfg.progress)


def sensor_noise_variance(cfg: RunConfig, cache_root: Path) -> float:
    """G of Eq. (3.4a): ``solver.sensor_noise`` times the stationary variance of the noise-free s."""
    resp = noise_response(cfg, cache_root)
    if resp is None:
        raise ValueError(f"solver.sensor_noise={cfg.solver.sensor_noise} needs var(s), but solver "
                         f"{cfg.solver.name!r} provides no noise_response; set solver.sensor_noise=0")
    return cfg.solver.sensor_noise * resp.sensor_variance


def add_sensor_noise(ds: Dataset, G: float, rng: np.random.Generator) -> Dataset:
    """The dataset with white noise g(n) ~ N(0, G) added to s (Eq. 3.4a), drawn from ``rng``."""
    return dataclasses.replace(ds, s=ds.s + np.sqrt(G) * rng.standard_normal(ds.n_time))


def _check_finite_once(ds: Dataset, *, key: str) -> None:
    """NaN/Inf check of the sensor signals (every time; they are small). The snapshots were
    checked in full once, when the dataset was sealed, and are checked again whenever their
    file changes (:func:`dynobs.data.integrity.check_entry`), so sweep jobs sharing a dataset
    do not each read gigabytes of snapshots."""
    for name, sig in {"s": ds.s, **ds.sensors}.items():
        if not np.all(np.isfinite(sig)):
            raise ValueError(f"{key}: sensor signal {name!r} contains NaN or Inf ({ds.path})")


# ---- POD (§4.2) ---------------------------------------------------------------------------------

POD_FORMAT = 2  #: 2: keyed by the content ids of the datasets, sealed with its own


@dataclass(frozen=True)
class PODResult:
    """A POD basis with the projected coefficients of both runs (Eq. 4.2a)."""

    pod: pod_mod.POD
    Y_learn: np.ndarray  # (k, n_learn)
    Y_test: np.ndarray  # (k, n_test)

    def truncate(self, k: int) -> PODResult:
        return PODResult(self.pod.truncate(k), self.Y_learn[:k], self.Y_test[:k])


def get_pod(cfg: RunConfig, plan: Plan, learn: Dataset, test: Dataset, cache_root: Path) -> PODResult:
    """POD basis and coefficients, cached per (content of both datasets, POD settings) with up to
    max(pod.k, 100) modes so that jobs varying only k, N_snap or the section reuse them.

    The entry is keyed by the content ids of the datasets it was computed from, not by
    their names, so a dataset that is re-simulated with other content gets a new POD.
    """
    p = cfg.pod
    n_keep = min(max(p.k, 100), p.n_snap_pod)
    fresh: dict[str, Any] = {}  # metrics of a chunked POD computed now (a cache entry does not keep them)

    def compute() -> PODResult:
        if (p.backend, p.method) != ("memory", "exact"):  # chunked: dask and/or randomised (dynobs.pod_run)
            rows = slice(plan.pod_i0, plan.pod_i0 + plan.pod_stride * p.n_snap_pod, plan.pod_stride)
            basis, (Y_l, Y_t), info = pod_run.run_pod(p, learn.snapshot_data, rows, [test.snapshot_data],
                                                          learn.weights, n_keep=n_keep, show_progress=cfg.progress)
            fresh.update(info)
            return PODResult(basis, Y_l, Y_t)
        idx = plan.pod_i0 + plan.pod_stride * np.arange(p.n_snap_pod)
        X = np.asarray(learn.snapshot_data[idx]).T  # (n_space, n_snap_pod)
        with progress(X.shape[0], "POD X^T W X", unit="pt", enabled=cfg.progress, leave=False) as bar:
            basis = pod_mod.compute_pod(X, learn.weights, p.k, chunk=p.chunk, n_keep=n_keep, progress=bar.update)
        del X
        return PODResult(basis, pod_mod.project(basis, learn.snapshots),  # Eq. (4.2a)
                         pod_mod.project(basis, test.snapshots))

    if learn.content_id is None or test.content_id is None:  # datasets not from a store: nothing to key by
        return compute().truncate(p.k)
    key = {"learn": learn.content_id, "test": test.content_id, "n_snap_pod": p.n_snap_pod, "dt": p.dt,
           "t_start": p.t_start, "chunk": p.chunk, "format": POD_FORMAT, **pod_run.cache_key(p)}
    pr = cached_pod(cache_root / "pod" / f"pod-{config_hash(key)}", key, compute, learn.weights, p.k)
    return dataclasses.replace(pr, pod=dataclasses.replace(pr.pod, info=fresh)) if fresh else pr


def cached_pod(path: Path, key: dict, compute: Callable[[], PODResult], weights: np.ndarray, k: int) -> PODResult:
    """A POD cache entry at ``path`` (:func:`dynobs.data.cached_entry`): built by ``compute`` if
    absent, damaged or holding fewer than ``k`` modes, checked on every load; truncated to ``k``.

    ``key`` (the content ids of the datasets and the POD settings) is stored beside the basis.
    """

    def build(path: Path) -> None:
        partial = path.with_name(path.name + ".partial")
        shutil.rmtree(partial, ignore_errors=True)
        partial.mkdir(parents=True)
        r = compute()
        np.savez(partial / "pod.npz", modes=r.pod.modes, eigenvalues=r.pod.eigenvalues, Y_learn=r.Y_learn,
                 Y_test=r.Y_test)
        write_json_atomic(partial / "key.json", key)
        publish(partial, path, "pod", info={"n_modes": int(r.pod.modes.shape[1])})

    def enough_modes(rec) -> str | None:
        n = rec.info.get("n_modes", 0)
        return None if n >= k else f"holds {n} modes, pod.k={k} asks for more"

    def read() -> PODResult:
        rec = cached_entry(path, build, kind="pod", what="POD basis", accept=enough_modes)
        if not rec.finite:
            raise ValueError(f"the POD basis {path} holds NaN or Inf: the learning data are degenerate; "
                             "check pod.n_snap_pod, pod.t_start and the solver.* config")
        with np.load(path / "pod.npz") as z:
            return PODResult(pod_mod.POD(z["modes"], z["eigenvalues"], weights), z["Y_learn"], z["Y_test"])

    try:
        res = read()
    except FileNotFoundError:  # swapped by a job that needed more modes, between the check and the read
        res = read()
    return res.truncate(k)


# ---- the observer task (§4) -------------------------------------------------------------------------


@dataclass(frozen=True)
class ObserverResult:
    """Everything the observer task computed, for metrics, figures and the recording.

    Attributes
    ----------
    plan : Plan
    learn, test : Dataset
    pod : PODResult
    model : dynobs.ident.StateSpace
        The identified model (before it is written in POD coordinates).
    observer : dynobs.observer.Observer
    validation : dynobs.validation.Validation
        The observer on the testing run.
    sensor_error : dynobs.validation.SensorError
        Fig. 11 on the learning section.
    fields : list of (t, true, estimated)
        Snapshots at ``validation.fields_at`` and their reconstruction (4.2b).
    metrics : dict
    """

    plan: Plan
    learn: Dataset
    test: Dataset
    pod: PODResult
    model: ident_mod.StateSpace
    observer: obs.Observer
    validation: val.Validation
    sensor_error: val.SensorError
    fields: list = field(default_factory=list)
    metrics: dict = field(default_factory=dict)


def identify_observer(cfg: RunConfig, plan: Plan, learn: Dataset, pr: PODResult) -> tuple[ident_mod.StateSpace, obs.Observer]:
    """§4.3-4.4: identification from s to Y on the learning section, in POD coordinates.

    C~ of Eq. (4.6) is handed to the identification, which keeps the flow model
    A~_w = A~_s + L~ C~ (4.8) stable (``ident.method=markov``).
    """
    sec = plan.section
    u = learn.s[None, sec]
    y = pr.Y_learn[:, sec]
    C_w = obs.c_least_squares(u[0], y)  # Eq. (4.6)
    model = ident_mod.identify(u, y, plan.order, cfg.ident, C_w)
    C_exact = obs.c_exact(learn.sensor_ops["s"], pr.pod.modes) if "s" in learn.sensor_ops else None  # Eq. (4.5)
    return model, obs.build_observer(model, learn.s[sec], y, C_exact)


def oracle_metrics(cfg: RunConfig, plan: Plan, test: Dataset, pr: PODResult, cache_root: Path) -> dict[str, Any]:
    """FIT_E (4.9) of the causal Wiener predictor (:mod:`dynobs.oracle`) on the testing run.

    ``fit_energy_oracle``: driven by the same s as the observer, from rest at the same
    instant (the best any observer started there can do); ``fit_energy_oracle_full``: driven
    by the whole testing record from t = 0 (what the transient costs). Empty if the solver
    has no ``noise_response``.
    """
    resp = noise_response(cfg, cache_root)
    if resp is None:
        return {}
    h_Y = np.stack([pod_mod.project(pr.pod, np.asarray(snap).T) for snap in resp.snapshots], axis=1)  # (k, n_w, K+1)
    G = cfg.solver.sensor_noise * resp.sensor_variance
    wp = oracle_mod.wiener_predictor(resp.s, h_Y, W=resp.W, G=G)
    a, b = plan.window
    n0 = plan.val_i0
    E = val.energy(pr.Y_test)
    E_o = val.energy(wp.estimate(test.s[n0:]))
    E_full = val.energy(wp.estimate(test.s))
    return {
        "fit_energy_oracle": val.fit_percent(E[a:b], E_o[a - n0 : b - n0]),
        "fit_energy_oracle_full": val.fit_percent(E[a:b], E_full[a:b]),
        "oracle_innovation_variance": wp.innovation_variance / wp.sensor_variance,
        "sensor_variance": resp.sensor_variance,
        "sensor_noise_G": G,
    }


def run_observer_task(cfg: RunConfig, plan: Plan | None = None) -> ObserverResult:
    """§4 of [1]: POD, identification, observer, validation and the §4.6 diagnostics."""
    plan = make_plan(cfg) if plan is None else plan
    timer = StageTimer()
    cache_root = Path(cfg.data.cache_dir)
    with timer("data"):
        log.info("datasets (cached under %s)", cache_root / "datasets")
        learn, test = get_datasets(cfg, plan, cache_root)
    with timer("pod"), pod_run.PeakMemory() as pod_memory:
        log.info("POD of %d snapshots, k = %d", cfg.pod.n_snap_pod, cfg.pod.k)
        pr = get_pod(cfg, plan, learn, test, cache_root)
    log.info("identification (order %d, %s) and validation", plan.order, cfg.ident.method)
    with timer("ident"):
        model, observer = identify_observer(cfg, plan, learn, pr)
    rho_s = obs.flag_unstable("A_s", observer.rho_A_s)
    rho_w = obs.flag_unstable("A_w", observer.rho_A_w)
    sec = plan.section
    y = pr.Y_learn[:, sec]
    with timer("validation"):
        C_p = obs.c_least_squares(learn.sensors["cp"][sec], y)  # C~_p by (4.6) on the learning section
        v = val.validate_observer(observer, test.t, test.s, pr.Y_test, test.sensors["cp"], C_p,
                                  plan.val_i0, plan.window, cfg.validation.transient_window)
        m = dict(v.metrics)
        finite = bool(np.all(np.isfinite(v.Y_est[:, plan.val_i0:])))
        # a diverged observer: non-finite estimate or an unstable A~_s (it would diverge on a longer record)
        m["status"] = "ok" if finite and rho_s < 1.0 else "diverged"
        m.update({**pod_memory.metrics("pod"), **pr.pod.info})  # peak RSS; how a fresh POD was computed
        m.update({
            "pod_energy_10": pr.pod.energy_fraction(10),
            "rho_A_s": rho_s,
            "rho_A_w": rho_w,
            "rho_A_identified": model.rho_raw,
            "n_poles_stabilized": model.n_stabilized,
            "ident_method": cfg.ident.method,
            "past_horizon": int(model.past_horizon),
            "future_horizon": int(model.future_horizon),
            "horizon_criterion": model.horizon_criterion,
            **model.info,
        })
        se = val.sensor_error_curve(learn.s[sec], y, observer.C_exact)  # Fig. 11
        m["sensor_rel_err_lstsq"] = float(se.lstsq[-1])
        if se.exact is not None:
            m["sensor_rel_err_exact"] = float(se.exact[-1])
        m["sensor_err_drop_modes"] = se.drop_modes
        x_s = get_solver(cfg.solver.name).input_sensor_x(cfg.solver)
        m["t_conv_distance"] = float(learn.grid.coords["x"].max() - x_s)
        m["first_mode_at_sensor"] = pod_mod.first_mode_at(learn.grid, pr.pod, x_s)  # Fig. 12
    with timer("oracle"):  # a diagnostic: its failure is reported, it does not fail the run
        try:
            m.update(oracle_metrics(cfg, plan, test, pr, cache_root))
        except (ValueError, np.linalg.LinAlgError) as exc:
            log.warning("the Wiener oracle could not be computed: %s", exc)
            m["oracle_error"] = str(exc)
    if m["status"] == "diverged":
        log.warning("the observer diverged (rho(A~_s) = %.6f, finite estimate: %s)", rho_s, finite)
    fields = reconstruct_fields(cfg.validation.fields_at, test, pr.pod, v.Y_est)
    m.update({f"seconds_{k}": s for k, s in timer.seconds.items()})
    return ObserverResult(plan, learn, test, pr, model, observer, v, se, fields, m)


def reconstruct_fields(times, test: Dataset, pod: pod_mod.POD, Y_est: np.ndarray) -> list:
    """True snapshots and their reconstruction from the estimate (Eq. 4.2b) at ``times``."""
    out = []
    for tt in times:
        n = test.index_of(tt, key="validation.fields_at")
        true = np.asarray(test.snapshot_data[n], dtype=float)
        est = pod_mod.reconstruct(pod, np.nan_to_num(Y_est[:, n]))  # Eq. (4.2b)
        out.append((float(test.t[n]), true, est))
    return out


# ---- stability (§2.2) and solver verification (§2) ----------------------------------------------------


@dataclass(frozen=True)
class StabilityResult:
    """The local stability analysis (:class:`dynobs.stability.blasius.StabilityAnalysis`) and its metrics."""

    analysis: Any
    metrics: dict


def run_stability_task(cfg: RunConfig) -> StabilityResult:
    """§2.2: neutral curve, critical Re, dispersion relation and group velocity (Figs 2-3)."""
    from .stability.blasius import run_stability_analysis

    cfg.stability.validate()
    t0 = time.perf_counter()
    log.info("local Orr–Sommerfeld analysis at %d stations", cfg.stability.n_stations)
    res = run_stability_analysis(cfg.stability)
    m: dict[str, Any] = {
        "re_crit": res.re_crit,
        "alpha_crit": res.alpha_crit,
        "omega_crit_local": res.omega_crit,
        "omega_lo_inlet": res.omega_lo_inlet,
        "omega_hi_inlet": res.omega_hi_inlet,
        "omega_lo_outlet": res.omega_lo_outlet,
        "omega_hi_outlet": res.omega_hi_outlet,
        "group_velocity": res.group_velocity,
        "group_velocity_band_mean": res.group_velocity_band_mean,
        "omega_max_growth_middle": res.omega_max_growth_middle,
        "seconds_stability": time.perf_counter() - t0,
    }
    for k in STABILITY_KEYS:
        m[f"paper_{k}"] = PAPER[k].value
        m[f"rel_diff_{k}"] = (m[k] - PAPER[k].value) / PAPER[k].value
    log.info(
        "Re_crit = %.2f; inlet band %.4f-%.4f; outlet band %.4f-%.4f; v_g = %.3f",
        res.re_crit, res.omega_lo_inlet, res.omega_hi_inlet, res.omega_lo_outlet, res.omega_hi_outlet,
        res.group_velocity,
    )
    return StabilityResult(res, {k: float(v) if isinstance(v, (float, np.floating)) else v for k, v in m.items()})


@dataclass(frozen=True)
class VerifyResult:
    """The solver verification (:func:`dynobs.stability.verify.run_verification`) and its metrics."""

    result: dict
    metrics: dict


def run_verify_task(cfg: RunConfig) -> VerifyResult:
    """§2: the Blasius solver against local stability theory on ``verify.grid``."""
    from .stability.verify import metrics, run_verification

    v = cfg.verify
    v.validate()
    log.info("verifying the Blasius solver on the %s grid (skip: %s)", v.grid, list(v.skip))
    res = run_verification(v.grid, frequencies=tuple(v.frequencies), cache_dir=Path(cfg.data.cache_dir) / "impulse",
                           progress=cfg.progress, skip=tuple(v.skip))
    m = metrics(res)
    m.update({f"seconds_{k}": float(t) for k, t in res.get("timing", {}).items()})
    m["unknowns"] = int(res["unknowns"])
    return VerifyResult(res, {k: float(x) if isinstance(x, (np.floating, float)) else x for k, x in m.items()})
