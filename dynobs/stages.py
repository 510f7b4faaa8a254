"""What every task shares, in paper order: runs, POD, identification, the oracle, timing.

data (§2):    one run of a source (simulated once and cached by content, checked for NaN;
              sensor noise of Eq. 3.4a added to s on loading)
POD (§4.2):   the basis of the learning run's snapshots, on the whole snapshot window or on
              a part of it (§6), and the coefficients of both runs (4.2a), cached
ident (§4.4): the observer (4.3) identified from s to Y on the learning section
oracle:       the causal Wiener predictor from s, or from several sensors, on the testing run (a reference)

The tasks (:mod:`dynobs.tasks`) call these downward; nothing here knows which task runs,
and nothing here imports matplotlib or rerun.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import dataclasses
import logging
import shutil
import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import ident as ident_mod
from . import lse as lse_mod
from . import observer as obs
from . import oracle as oracle_mod
from . import pod as pod_mod
from . import pod_run
from . import validation as val
from .config import Plan, RunConfig
from .control.window import Window
from .data import Dataset, cached_arrays, cached_dataset, cached_entry, config_hash, publish, write_json_atomic
from .progress import progress
from .sources import NoiseResponse, get_source, provides, require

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
    noise moved out of the simulation keep their content ids. A source's ``runtime_keys`` (how
    fast, not what, it simulates) are left out too, and its ``data_version`` (the arithmetic its
    data come from) is part of the key where it declares one.
    """
    source = get_source(cfg.solver.name)
    skip = SENSOR_NOISE_KEYS + tuple(getattr(source, "runtime_keys", ()))
    solver = {k: v for k, v in dataclasses.asdict(cfg.solver).items() if k not in skip}
    solver["G"] = 0.0
    key = {"solver": solver, "seed": int(seed), "n_time": int(n_time)}
    if getattr(source, "data_version", None) is not None:
        key["data_version"] = int(source.data_version)
    return key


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
    if provides(cfg.solver.name, "load"):  # a recorded flow: read, not simulated
        ds = get_source(cfg.solver.name).load(cfg.solver, role, n_time=n_time)
        _check_finite_once(ds, key=f"data ({role} run, {ds.path})")
        return ds
    solver = require(cfg.solver.name, "simulate", "a run of the data")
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
        if cfg.data.sensor_noise_on == "all":
            ds = add_noise_to_other_sensors(cfg, ds, seed, noise_response(cfg, cache_root))
    return ds


def noise_response(cfg: RunConfig, cache_root: Path) -> NoiseResponse | None:
    """The source's responses to its noise inputs (capability ``noise_response``), or None without it."""
    if not provides(cfg.solver.name, "noise_response"):
        return None
    return get_source(cfg.solver.name).noise_response(cfg.solver, data_dir=cache_root / "datasets",
                                                      progress=cfg.progress)


def sensor_noise_variance(cfg: RunConfig, cache_root: Path) -> float:
    """G of Eq. (3.4a): ``solver.sensor_noise`` times the stationary variance of the noise-free s."""
    require(cfg.solver.name, "noise_response", f"solver.sensor_noise={cfg.solver.sensor_noise} (G / var(s))")
    return cfg.solver.sensor_noise * noise_response(cfg, cache_root).sensor_variance


def add_sensor_noise(ds: Dataset, G: float, rng: np.random.Generator) -> Dataset:
    """The dataset with white noise g(n) ~ N(0, G) added to s (Eq. 3.4a), drawn from ``rng``."""
    return dataclasses.replace(ds, s=ds.s + np.sqrt(G) * rng.standard_normal(ds.n_time))


def noisy_sensors(ds: Dataset) -> list[str]:
    """The sensors besides s that ``data.sensor_noise_on=all`` makes noisy: every signal but the actuator's u."""
    return sorted(name for name in ds.sensors if name != "u")


def add_noise_to_other_sensors(cfg: RunConfig, ds: Dataset, seed: int, resp: NoiseResponse) -> Dataset:
    """The dataset with independent white noise on every sensor of :func:`noisy_sensors`, of variance
    G_i = ``solver.sensor_noise`` var(sensor_i) (the stationary variance of its noise response), the
    i-th drawn from the generator of (``solver.sensor_noise_seed``, ``seed``, i + 1)."""
    sensors = dict(ds.sensors)
    for i, name in enumerate(noisy_sensors(ds)):
        G = cfg.solver.sensor_noise * resp.W * float(np.sum(resp.sensor(name) ** 2))
        rng = np.random.default_rng([cfg.solver.sensor_noise_seed, seed, i + 1])
        sensors[name] = np.asarray(sensors[name], float) + np.sqrt(G) * rng.standard_normal(ds.n_time)
    return dataclasses.replace(ds, sensors=sensors)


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
#: a cached basis keeps at least this many modes, so that jobs varying only k, N_snap or the section share it
POD_KEEP_MODES = 100


@dataclass(frozen=True)
class PODResult:
    """A POD basis with the projected coefficients of both runs (Eq. 4.2a)."""

    pod: pod_mod.POD
    Y_learn: np.ndarray  # (k, n_learn)
    Y_test: np.ndarray  # (k, n_test)
    content_id: str | None = None  # of the cache entry it was read from (None if computed in place)

    def truncate(self, k: int) -> PODResult:
        return PODResult(self.pod.truncate(k), self.Y_learn[:k], self.Y_test[:k], self.content_id)


class _Restricted:
    """(n_keep, n_time) view of a time-major snapshot array restricted to a window (for pod.project)."""

    def __init__(self, data, mask: np.ndarray) -> None:
        self.data, self.mask = data, mask
        self.shape = (int(mask.sum()), data.shape[0])
        self.ndim = 2

    def __getitem__(self, key):
        _, cols = key
        return np.asarray(self.data[cols])[:, self.mask].T


def get_pod(cfg: RunConfig, plan: Plan, learn: Dataset, test: Dataset, cache_root: Path,
            window: Window | None = None, window_range: list[float] | None = None) -> PODResult:
    """POD basis and coefficients (Eq. 4.2a) of the learning run's snapshots, on the whole snapshot
    window or on ``window`` (the part of it given by ``window_range``, §6), cached per (content of
    both datasets, POD settings[, window]) with up to max(pod.k, :data:`POD_KEEP_MODES`) modes so
    that jobs varying only k, N_snap or the section reuse them.

    The entry is keyed by the content ids of the datasets it was computed from, not by
    their names, so a dataset that is re-simulated with other content gets a new POD.
    """
    p = cfg.pod
    n_keep = min(max(p.k, POD_KEEP_MODES), p.n_snap_pod)
    idx = plan.pod_i0 + plan.pod_stride * np.arange(p.n_snap_pod)
    fresh: dict[str, Any] = {}  # metrics of a chunked POD computed now (a cache entry does not keep them)

    def compute() -> PODResult:
        if window is None and (p.backend, p.method) != ("memory", "exact"):  # chunked: dask and/or randomised
            rows = slice(plan.pod_i0, plan.pod_i0 + plan.pod_stride * p.n_snap_pod, plan.pod_stride)
            basis, (Y_l, Y_t), info = pod_run.run_pod(p, learn.snapshot_data, rows, [test.snapshot_data],
                                                      learn.weights, n_keep=n_keep, show_progress=cfg.progress)
            fresh.update(info)
            return PODResult(basis, Y_l, Y_t)
        if window is None:
            X = np.asarray(learn.snapshot_data[idx]).T  # (n_space, n_snap_pod)
            with progress(X.shape[0], "POD X^T W X", unit="pt", enabled=cfg.progress, leave=False) as bar:
                basis = pod_mod.compute_pod(X, learn.weights, p.k, chunk=p.chunk, block=p.block, n_keep=n_keep,
                                            progress=bar.update)
            del X
            return PODResult(basis, pod_mod.project(basis, learn.snapshots),  # Eq. (4.2a)
                             pod_mod.project(basis, test.snapshots))
        X = window.restrict(np.asarray(learn.snapshot_data[idx])).T  # (n_keep, n_snap_pod)
        basis = pod_mod.compute_pod(X, window.weights, p.k, chunk=p.chunk, n_keep=n_keep)
        del X
        return PODResult(basis, pod_mod.project(basis, _Restricted(learn.snapshot_data, window.mask)),  # Eq. (4.2a)
                         pod_mod.project(basis, _Restricted(test.snapshot_data, window.mask)))

    if learn.content_id is None or test.content_id is None:  # datasets not from a store: nothing to key by
        return compute().truncate(p.k)
    key = {"learn": learn.content_id, "test": test.content_id}
    if window is not None:
        key["window"] = [int(i) for i in window.mask.nonzero()[0][[0, -1]]]
        key["control_window"] = None if window_range is None else list(window_range)
    key.update({"n_snap_pod": p.n_snap_pod, "dt": p.dt, "t_start": p.t_start, "chunk": p.chunk, "format": POD_FORMAT,
                **(pod_run.cache_key(p) if window is None else {}),
                **({} if p.block == type(p)().block else {"block": p.block})})  # the order of the Gram's sums
    name = "pod" if window is None else "pod-control"
    weights = learn.weights if window is None else window.weights
    pr = cached_pod(cache_root / "pod" / f"{name}-{config_hash(key)}", key, compute, weights, p.k)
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
            return PODResult(pod_mod.POD(z["modes"], z["eigenvalues"], weights), z["Y_learn"], z["Y_test"],
                             rec.content_id)

    try:
        res = read()
    except FileNotFoundError:  # swapped by a job that needed more modes, between the check and the read
        res = read()
    return res.truncate(k)


# ---- identification (§4.3-4.4) ------------------------------------------------------------------


def identify_observer(cfg: RunConfig, plan: Plan, learn: Dataset, pr: PODResult) -> tuple[ident_mod.StateSpace, obs.Observer]:
    """§4.3-4.4: identification from s to Y on the learning section, in POD coordinates.

    C~ of Eq. (4.6) is handed to the identification, which keeps the flow model
    A~_w = A~_s + L~ C~ (4.8) stable (``ident.method=markov``), and the reconstruction of s
    from Y (Eq. 4.5, or 4.6 without the sensor's functional), which takes white sensor noise
    out of the fit (``ident.noise_model``).
    """
    sec = plan.section
    u = learn.s[None, sec]
    y = pr.Y_learn[:, sec]
    C_w = obs.c_least_squares(u[0], y)  # Eq. (4.6)
    C_exact = obs.c_exact(learn.sensor_ops["s"], pr.pod.modes) if "s" in learn.sensor_ops else None  # Eq. (4.5)
    # s reconstructed from Y, for the sensor noise model (dynobs.ident.noise): (4.5) if known, else (4.6)
    model = ident_mod.identify(u, y, plan.order, cfg.ident, C_w, C_w if C_exact is None else C_exact)
    return model, obs.build_observer(model, learn.s[sec], y, C_exact)


def oracle_metrics(cfg: RunConfig, plan: Plan, test: Dataset, pr: PODResult, cache_root: Path) -> dict[str, Any]:
    """FIT_E (4.9) of the causal Wiener predictor (:mod:`dynobs.oracle`) on the testing run.

    ``fit_energy_oracle``: driven by the same s as the observer, from rest at the same
    instant (the best any observer started there can do); ``fit_energy_oracle_full``: driven
    by the whole testing record from t = 0 (what the transient costs). Empty if the solver
    has no ``noise_response``. It depends on the flow, the POD basis, the testing run and the
    validation window, not on the identification: with a cached basis and testing run it is
    computed once and kept (``<cache>/oracle``), so the jobs of a sweep over N_snap or the
    learning section share it.
    """
    if not provides(cfg.solver.name, "noise_response"):
        return {"oracle": f"not available: solver {cfg.solver.name!r} has no noise_response"}
    if pr.content_id is None or test.content_id is None:
        return _oracle_metrics(cfg, plan, test, pr, cache_root)
    key = {"solver": dataclasses.asdict(cfg.solver), "pod": pr.content_id, "k": pr.pod.k, "test": test.content_id,
           "window": list(plan.window), "val_i0": plan.val_i0, "memory_gib": cfg.limits.memory_limit_gib()}
    held: dict[str, Any] = {}

    def compute() -> dict[str, np.ndarray]:
        held.update(_oracle_metrics(cfg, plan, test, pr, cache_root))
        return {k: np.asarray(v) for k, v in held.items()}

    arrays = cached_arrays(cache_root / "oracle" / f"oracle-{config_hash(key)}", compute, what="Wiener oracle")
    return held or {k: v.item() for k, v in arrays.items()}


def _oracle_metrics(cfg: RunConfig, plan: Plan, test: Dataset, pr: PODResult, cache_root: Path) -> dict[str, Any]:
    resp = noise_response(cfg, cache_root)
    if resp is None:
        return {"oracle": f"not available: solver {cfg.solver.name!r} has no noise_response"}
    n_w, n_lags = np.atleast_2d(resp.s).shape
    need = oracle_mod.grid_bytes(n_lags, pr.pod.modes.shape[1], n_w) / 2**30
    limit = cfg.limits.memory_limit_gib()
    if need > limit:  # a slowly decaying response (a flow near its global instability) makes the grid large
        raise ValueError(f"the Wiener oracle's frequency grid needs {need:.3g} GiB ({n_lags} lags of the noise "
                         f"response), more than limits.memory_gib={limit:.3g}; raise limits.memory_gib to compute it")
    log.info("Wiener oracle: %d lags of the noise response, frequency grid %.3g GiB", n_lags, need)
    h_Y = _output_responses(resp, pr)
    G = cfg.solver.sensor_noise * resp.sensor_variance
    wp = oracle_mod.wiener_predictor(resp.s, h_Y, W=resp.W, G=G)
    a, b = plan.window
    n0 = plan.val_i0
    E = val.energy(pr.Y_test)
    Y_o = wp.estimate(test.s[n0:])
    E_o = val.energy(Y_o)
    E_full = val.energy(wp.estimate(test.s))
    return {
        "fit_energy_oracle": val.fit_percent(E[a:b], E_o[a - n0 : b - n0]),
        "fit_mse_oracle": val.fit_mse(pr.Y_test[:, a:b], Y_o[:, a - n0 : b - n0]),  # the FIT the oracle bounds
        "fit_energy_oracle_full": val.fit_percent(E[a:b], E_full[a:b]),
        "oracle_innovation_variance": wp.innovation_variance / wp.sensor_variance,
        "sensor_variance": resp.sensor_variance,
        "sensor_noise_G": G,
    }


def _output_responses(resp: NoiseResponse, pr: PODResult) -> np.ndarray:
    """Responses of the POD coefficients to each noise input (Eq. 4.2a on the snapshot responses), (k, n_w, K+1)."""
    return np.stack([pod_mod.project(pr.pod, np.asarray(snap).T) for snap in resp.snapshots], axis=1)


def sensor_noise_variances(cfg: RunConfig, resp: NoiseResponse, names: tuple[str, ...]) -> np.ndarray:
    """G of each sensor of ``names`` as the runs carry it (:func:`get_run`): ``solver.sensor_noise``
    var(s) on s (Eq. 3.4a, :func:`add_sensor_noise`); on the other sensors none, or with
    ``data.sensor_noise_on=all`` ``solver.sensor_noise`` times their own variance
    (:func:`add_noise_to_other_sensors`); (m,)."""
    every = cfg.data.sensor_noise_on == "all"
    return np.array([cfg.solver.sensor_noise * resp.W * float(np.sum(resp.sensor(name) ** 2))
                     if name == "s" or (every and name != "u") else 0.0 for name in names])


def sensors_oracle_metrics(cfg: RunConfig, plan: Plan, test: Dataset, pr: PODResult, cache_root: Path,
                           names: tuple[str, ...]) -> dict[str, Any]:
    """FIT_E (4.9) and FIT_mse of the causal Wiener predictor from the sensors ``names`` on the testing run.

    The oracle of an observer from one or several sensors: at each time of the validation window
    the least-mean-square linear estimate of Y from every sample of these sensors since
    ``validation.t_start``, where the observer starts from rest (:func:`dynobs.oracle.wiener_estimate_from_start`,
    the Wiener-Hopf equations from the noise responses, each sensor with the noise it carries in
    the runs: :func:`sensor_noise_variances`): ``fit_mse_oracle``, a bound on FIT_mse for any
    estimate from these sensors started there, and ``fit_energy_oracle``, a reference for FIT_E.
    Kept like :func:`oracle_metrics` (``<cache>/oracle``, keyed by the sensors too), so the jobs
    of a sweep over the learning section share it. Raises ``ValueError`` past ``limits.memory_gib``.
    """
    names = tuple(names)
    if not provides(cfg.solver.name, "noise_response"):
        return {"oracle": f"not available: solver {cfg.solver.name!r} has no noise_response"}
    if pr.content_id is None or test.content_id is None:
        return _sensors_oracle_metrics(cfg, plan, test, pr, cache_root, names)
    key = {"solver": dataclasses.asdict(cfg.solver), "pod": pr.content_id, "k": pr.pod.k, "test": test.content_id,
           "window": list(plan.window), "val_i0": plan.val_i0, "memory_gib": cfg.limits.memory_limit_gib(),
           "sensors": list(names), "estimate": "from_start", "sensor_noise_on": cfg.data.sensor_noise_on}
    held: dict[str, Any] = {}

    def compute() -> dict[str, np.ndarray]:
        held.update(_sensors_oracle_metrics(cfg, plan, test, pr, cache_root, names))
        return {k: np.asarray(v) for k, v in held.items()}

    arrays = cached_arrays(cache_root / "oracle" / f"oracle-sensors-{config_hash(key)}", compute,
                           what=f"Wiener oracle from {' '.join(names)}")
    return held or {k: v.item() for k, v in arrays.items()}


def _sensors_oracle_metrics(cfg: RunConfig, plan: Plan, test: Dataset, pr: PODResult, cache_root: Path,
                            names: tuple[str, ...]) -> dict[str, Any]:
    resp = noise_response(cfg, cache_root)
    if resp is None:
        return {"oracle": f"not available: solver {cfg.solver.name!r} has no noise_response"}
    h_z = np.stack([resp.sensor(name) for name in names])  # (m, n_w, K+1)
    a, b = plan.window
    n0 = plan.val_i0
    times = np.arange(a, b) - n0  # samples since the start at each time of the window
    n_w, n_lags = h_z.shape[1:]
    need = oracle_mod.from_start_bytes(len(names), int(times.max()), times.size, n_lags, pr.pod.k, n_w) / 2**30
    limit = cfg.limits.memory_limit_gib()
    if need > limit:
        raise ValueError(f"the Wiener oracle from {' '.join(names)} needs {need:.3g} GiB ({times.max()} samples of "
                         f"{len(names)} sensors), more than limits.memory_gib={limit:.3g}; raise limits.memory_gib "
                         "to compute it")
    log.info("Wiener oracle from %s: %d samples from the start, %.3g GiB", " ".join(names), times.max(), need)
    z = lse_mod.sensor_matrix(test.s, test.sensors, names, key="the oracle's sensors")[:, n0:]
    Y_o = oracle_mod.wiener_estimate_from_start(h_z, _output_responses(resp, pr), z, times, W=resp.W,
                                                G=sensor_noise_variances(cfg, resp, names),
                                                running=None if resp.spinup is None else resp.spinup + n0)
    return {
        "fit_energy_oracle": val.fit_percent(val.energy(pr.Y_test)[a:b], val.energy(Y_o)),
        "fit_mse_oracle": val.fit_mse(pr.Y_test[:, a:b], Y_o),  # the FIT the oracle bounds
    }


def reconstruct_fields(times, test: Dataset, pod: pod_mod.POD, Y_est: np.ndarray) -> list:
    """True snapshots and their reconstruction from the estimate (Eq. 4.2b) at ``times``."""
    out = []
    for tt in times:
        n = test.index_of(tt, key="validation.fields_at")
        true = np.asarray(test.snapshot_data[n], dtype=float)
        est = pod_mod.reconstruct(pod, np.nan_to_num(Y_est[:, n]))  # Eq. (4.2b)
        out.append((float(test.t[n]), true, est))
    return out
