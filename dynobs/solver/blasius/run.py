"""Running the solver: noise, the fast LTI path, direct stepping, closed loop, datasets.

Data model (Eq. 3.2 of [1])
---------------------------
The noise w(t) is held constant on each sampling interval [n dt, (n+1) dt)
(zero-order hold) with w(n) ~ N(0, W) i.i.d. from the caller's generator, so that
the sampled system is exactly x(n+1) = A x(n) + B_w w(n) and no datum depends on
the internal step. The sensor noise g(n) ~ N(0, G) is added to ``s`` only. The
generator is consumed as: w for all intervals (``t_spinup/dt + n_time`` values),
then g (``n_time`` values), whatever the method.

Methods (``solver.method``)
---------------------------
``impulse`` (default)
    The system is linear and time invariant, so every output is the convolution
    y(n) = sum_{k=1}^{K} h(k) w(n-k) of the response h to one held unit pulse of w,
    computed once by Crank--Nicolson (and cached on disk, resumable) and applied by
    FFT in chunks of snapshot entries. Identical to direct stepping except for the
    truncation of h at ``impulse_time`` (its tail ratio is stored in ``meta``).
``direct``
    Crank--Nicolson stepping; used for verification and closed loops.

Long runs show a progress bar (:mod:`dynobs.progress`), checkpoint into ``<path>.partial/checkpoint.npz``
(atomic), resume bit-identically when rerun with the same config and seed, and
never leave a half-written dataset (:class:`dynobs.data.DatasetWriter`).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014), "A dynamic observer to
    capture and control perturbation energy in noise amplifiers".
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.fft as sfft
from filelock import FileLock
from numpy.typing import NDArray

from dynobs.data import DatasetWriter, config_hash, save_npz_atomic, write_json_atomic
from dynobs.progress import progress as progress_bar

from .config import Config, config_dict, resolve_grid, validate
from .operators import BlasiusSystem, build_system
from .stepper import CrankNicolson

log = logging.getLogger(__name__)

#: Fields of :class:`Config` that do not change the discrete system's impulse response.
_NON_SYSTEM_KEYS = ("W", "G", "method", "t_spinup", "checkpoint_seconds", "impulse_cache", "name")
IMPULSE_FORMAT = 1
TAIL_WARN = 1e-4  # relative truncation of the impulse response tolerated silently
_CHUNK_BYTES = 2.0e8  # working-set bytes of one FFT-convolution chunk


@dataclass(frozen=True)
class ImpulseResponse:
    """Sampled response to a unit input held on [0, dt).

    Attributes
    ----------
    snapshots : (K+1, n_space) ndarray
        h(k) on the snapshot window, k = 0..K (h(0) = 0).
    signals : (n_sensors, K+1) ndarray
        Sensor responses, rows in ``system.sensor_names`` order.
    tail_ratio : float
        max |h| over the last 5 % of lags / max |h| (snapshot entries).
    """

    snapshots: NDArray
    signals: NDArray
    tail_ratio: float


def system_key(cfg: Config) -> dict:
    """The part of ``cfg`` that determines the discrete system (cache key)."""
    d = config_dict(cfg)
    for k in _NON_SYSTEM_KEYS:
        d.pop(k, None)
    g = resolve_grid(cfg)
    d.update(dx=g.dx, ny=g.ny, dt_internal=g.dt_internal, hyperviscosity=g.hyperviscosity,
             impulse_time=g.impulse_time, format=IMPULSE_FORMAT)
    return d


def draw_noise(cfg: Config, n_time: int, rng: np.random.Generator) -> tuple[NDArray, NDArray, int]:
    """w for every interval (spin-up first) and g for every sample; returns (w, g, n_spin)."""
    n_spin = int(round(cfg.t_spinup / cfg.dt))
    w = np.sqrt(cfg.W) * rng.standard_normal(n_spin + n_time)
    g = np.sqrt(cfg.G) * rng.standard_normal(n_time)
    return w, g, n_spin


# ---------------------------------------------------------------------------
# impulse response
# ---------------------------------------------------------------------------

def impulse_response(system: BlasiusSystem, *, input: str = "w", cache_dir: Path | None = None,
                     progress: bool = True, stepper: CrankNicolson | None = None) -> ImpulseResponse:
    """Response of snapshots and sensors to a unit ``input`` (``"w"`` or ``"u"``) held on [0, dt).

    Parameters
    ----------
    system : BlasiusSystem
    input : str
        ``"w"``: the noise source F_w; ``"u"``: the actuator B_u.
    cache_dir : Path, optional
        If given, the result is stored in (and reused from) a subdirectory named by the
        hash of :func:`system_key`; the computation checkpoints there and resumes.
    progress : bool
    stepper : CrankNicolson, optional
        A factored stepper for ``system`` (built if absent).

    Returns
    -------
    ImpulseResponse
    """
    if input not in ("w", "u"):
        raise ValueError(f"input={input!r} must be 'w' or 'u'")
    cfg, gp = system.cfg, system.grid
    K = int(round(gp.impulse_time / cfg.dt))
    if cache_dir is None:
        return _compute_impulse(system, input, K, None, progress, stepper)
    cache_dir = Path(cache_dir)
    cache_dir.mkdir(parents=True, exist_ok=True)
    name = f"blasius-impulse-{input}-{config_hash(system_key(cfg))}"
    final = cache_dir / name
    with FileLock(str(cache_dir / f"{name}.lock")):
        if not (final / "done.json").exists():
            part = cache_dir / f"{name}.partial"
            part.mkdir(exist_ok=True)
            _compute_impulse(system, input, K, part, progress, stepper)
            write_json_atomic(part / "done.json", system_key(cfg))
            os.replace(part, final)
    snaps = np.load(final / "snapshots.npy", mmap_mode="r")
    sig = np.load(final / "signals.npy")
    meta = json.loads((final / "done.json").read_text())
    return ImpulseResponse(np.asarray(snaps), sig, float(_tail_ratio(snaps, meta)))


def _tail_ratio(snaps: NDArray, _meta: object = None) -> float:
    K = snaps.shape[0] - 1
    k0 = max(1, int(0.95 * K))
    peak = max(float(np.abs(snaps[i]).max()) for i in range(0, K + 1, max(1, K // 200)))
    tail = max(float(np.abs(snaps[i]).max()) for i in range(k0, K + 1))
    return tail / peak if peak > 0 else 0.0


def _compute_impulse(system: BlasiusSystem, input: str, K: int, part: Path | None,
                     progress: bool, stepper: CrankNicolson | None) -> ImpulseResponse:
    cfg, gp = system.cfg, system.grid
    ns = system.snap_grid.n_space
    f = system.F_w if input == "w" else system.B_u
    if part is None:
        snaps = np.zeros((K + 1, ns))
        sig = np.zeros((len(system.sensor_names), K + 1))
        k0, psi = 0, np.zeros(system.n)
    else:
        fs, fg, ck = part / "snapshots.npy", part / "signals.npy", part / "checkpoint.npz"
        if ck.exists():
            snaps = np.load(fs, mmap_mode="r+")
            sig = np.load(fg, mmap_mode="r+")
            with np.load(ck) as c:
                k0, psi = int(c["k"]), c["psi"].copy()
            log.info("resuming impulse response at lag %d/%d", k0, K)
        else:
            snaps = np.lib.format.open_memmap(fs, mode="w+", dtype=np.float64, shape=(K + 1, ns))
            sig = np.lib.format.open_memmap(fg, mode="w+", dtype=np.float64,
                                            shape=(len(system.sensor_names), K + 1))
            k0, psi = 0, np.zeros(system.n)
    cn = stepper or CrankNicolson(system, gp.dt_internal)
    last = time.monotonic()
    with progress_bar(K, f"impulse response ({input})", unit="sample", enabled=progress,
                      initial=k0) as bar:
        for k in range(k0 + 1, K + 1):
            psi = cn.advance(psi, gp.substeps, f if k == 1 else None)
            snaps[k] = system.snapshot(psi)
            sig[:, k] = system.sensors(psi)
            bar.update(1)
            if part is not None and (time.monotonic() - last > cfg.checkpoint_seconds or k == K):
                snaps.flush(); sig.flush()
                save_npz_atomic(part / "checkpoint.npz", k=np.array(k), psi=psi)
                last = time.monotonic()
    if part is not None:
        snaps.flush(); sig.flush()
        (part / "checkpoint.npz").unlink(missing_ok=True)
    tail = _tail_ratio(snaps)
    if tail > TAIL_WARN:
        warnings.warn(f"impulse response not decayed: tail/peak = {tail:.2e} > {TAIL_WARN:g}; "
                      f"raise solver.impulse_time (now {gp.impulse_time})", RuntimeWarning,
                      stacklevel=3)
    return ImpulseResponse(np.asarray(snaps), np.asarray(sig), tail)


# ---------------------------------------------------------------------------
# open-loop simulation (the solver interface)
# ---------------------------------------------------------------------------

def _dataset_meta(cfg: Config, system: BlasiusSystem, extra: Mapping | None = None) -> dict:
    gp = system.grid
    meta = dict(solver="blasius", dt=cfg.dt, units="inlet displacement thickness, U_inf",
                config=config_dict(cfg), n_unknowns=system.n, dx=gp.dx, ny=gp.ny,
                dt_internal=gp.dt_internal, noise="zero-order hold on each sampling interval",
                sensors=list(system.sensor_names))
    meta.update(extra or {})
    return meta


def _impulse_cache_dir(cfg: Config, path: Path) -> Path | None:
    if cfg.impulse_cache == "":
        return None
    if cfg.impulse_cache == "auto":
        return Path(path).parent / "blasius-impulse"
    return Path(cfg.impulse_cache)


def simulate(cfg: Config, *, n_time: int, rng: np.random.Generator, path: Path | str,
             progress: bool = True, system: BlasiusSystem | None = None) -> None:
    """Forced simulation from rest, written as a dataset at ``path`` (solver interface).

    Parameters
    ----------
    cfg : Config
    n_time : int
        Samples t = 0, dt, ..., (n_time-1) dt.
    rng : numpy.random.Generator
        Source of w(n) and g(n) (see module docstring for the order).
    path : path
        Final dataset directory (must not exist). A ``<path>.partial`` left by a
        killed run with the same config and seed is resumed.
    progress : bool
        Show progress bars.
    system : BlasiusSystem, optional
        A prebuilt system for ``cfg``.

    Notes
    -----
    Writes signals ``s`` (with noise g), ``cp`` and the LSE sensors, snapshots (u, v)
    on the window with the weights of int (u^2+v^2) dx dy, and ``sensor_ops`` for
    ``s`` and ``cp`` (Eq. 4.5 of [1]).
    """
    validate(cfg)
    if n_time < 1:
        raise ValueError(f"n_time={n_time} must be >= 1")
    path = Path(path)
    w, g, n_spin = draw_noise(cfg, n_time, rng)
    system = system or build_system(cfg)
    names = system.sensor_names
    meta = _dataset_meta(cfg, system, dict(method=cfg.method, noise_sha=_sha(w, g)))
    with DatasetWriter(path, n_time=n_time, grid=system.snap_grid, weights=system.snap_weights,
                       signal_names=names[1:], sensor_ops=system.snap_ops, meta=meta,
                       keep_partial=True) as wr:
        ck = wr.partial / "checkpoint.npz"
        state = None
        if ck.exists():
            with np.load(ck) as c:
                state = {k: c[k] for k in c.files}
            if str(state["noise_sha"]) != meta["noise_sha"] or str(state["method"]) != cfg.method:
                raise ValueError(f"partial dataset {wr.partial} was written with another seed or "
                                 f"solver.method; delete it or use the same config and seed")
        if cfg.method == "impulse":
            ir = impulse_response(system, cache_dir=_impulse_cache_dir(cfg, path), progress=progress)
            wr.meta["impulse_tail_ratio"] = ir.tail_ratio
            _write_convolution(wr, ir, w, g, n_spin, n_time, names, cfg, state, progress)
        else:
            _write_direct(wr, system, w, g, n_spin, n_time, names, cfg, state, progress)


def _sha(*arrays: NDArray) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def _fft_conv(h: NDArray, wf: NDArray, nfft: int, n_spin: int, n_time: int) -> NDArray:
    """Causal convolution of kernels h (K+1, m) with the input whose rfft is ``wf``."""
    hf = sfft.rfft(h, n=nfft, axis=0, workers=1)
    hf *= wf[:, None]
    return sfft.irfft(hf, n=nfft, axis=0, workers=1)[n_spin:n_spin + n_time]


def _write_convolution(wr: DatasetWriter, ir: ImpulseResponse, w: NDArray, g: NDArray,
                       n_spin: int, n_time: int, names: tuple, cfg: Config,
                       state: dict | None, progress: bool) -> None:
    K = ir.snapshots.shape[0] - 1
    nfft = sfft.next_fast_len(len(w) + K + 1, real=True)
    wf = sfft.rfft(w, n=nfft)
    t = cfg.dt * np.arange(n_time)
    if state is None:  # signals first (cheap), then snapshot chunks
        sig = _fft_conv(ir.signals.T, wf, nfft, n_spin, n_time).T
        sig[0] += g  # sensor noise on s, Eq. (2.3)
        for j, nm in enumerate(("t",) + names):
            wr.signals[j] = t if nm == "t" else sig[j - 1]
        c0 = 0
    else:
        c0 = int(state["c0"])
    ns = ir.snapshots.shape[1]
    chunk = max(64, int(_CHUNK_BYTES // (16 * nfft)))
    last = time.monotonic()
    with progress_bar(ns, "snapshots (FFT convolution)", unit="entry", enabled=progress, initial=c0,
                      unit_scale=True) as bar:
        while c0 < ns:
            c1 = min(ns, c0 + chunk)
            wr.snapshots[:, c0:c1] = _fft_conv(ir.snapshots[:, c0:c1], wf, nfft, n_spin, n_time)
            bar.update(c1 - c0)
            c0 = c1
            if time.monotonic() - last > cfg.checkpoint_seconds and c0 < ns:
                wr.flush()
                save_npz_atomic(wr.partial / "checkpoint.npz", c0=np.array(c0),
                                 noise_sha=np.array(wr.meta["noise_sha"]), method=np.array(cfg.method))
                last = time.monotonic()


def _write_direct(wr: DatasetWriter, system: BlasiusSystem, w: NDArray, g: NDArray, n_spin: int,
                  n_time: int, names: tuple, cfg: Config, state: dict | None, progress: bool) -> None:
    gp = system.grid
    cn = CrankNicolson(system, gp.dt_internal)
    if state is None:
        psi = np.zeros(system.n)
        for m in range(n_spin):
            psi = cn.advance(psi, gp.substeps, system.F_w * w[m])
        n0 = 0
    else:
        n0, psi = int(state["n"]), state["psi"].copy()
    last = time.monotonic()
    buf = 32
    with progress_bar(n_time, "direct stepping", unit="sample", enabled=progress, initial=n0) as bar:
        n = n0
        while n < n_time:
            m = min(buf, n_time - n)
            snaps = np.empty((m, system.snap_grid.n_space), dtype=np.float32)
            sig = np.empty((len(names), m))
            for i in range(m):
                snaps[i] = system.snapshot(psi)
                sig[:, i] = system.sensors(psi)
                psi = cn.advance(psi, gp.substeps, system.F_w * w[n_spin + n + i])
            sig[0] += g[n:n + m]
            d = {nm: sig[j] for j, nm in enumerate(names)}
            d["t"] = cfg.dt * np.arange(n, n + m)
            wr.write(n, snaps, d)
            n += m
            bar.update(m)
            if time.monotonic() - last > cfg.checkpoint_seconds and n < n_time:
                wr.flush()
                save_npz_atomic(wr.partial / "checkpoint.npz", n=np.array(n), psi=psi,
                                 noise_sha=np.array(wr.meta["noise_sha"]), method=np.array(cfg.method))
                last = time.monotonic()


# ---------------------------------------------------------------------------
# closed loop (section 6 of [1])
# ---------------------------------------------------------------------------

Controller = Callable[[int, Mapping[str, NDArray]], float]


def simulate_closed_loop(cfg: Config, controller: Controller, *, n_time: int,
                         rng: np.random.Generator, path: Path | str | None = None,
                         progress: bool = True, system: BlasiusSystem | None = None,
                         stepper: CrankNicolson | None = None) -> dict[str, NDArray]:
    """Direct simulation with the actuator B_u driven by ``controller`` (section 6 of [1]).

    At each sampling instant n the sensors are measured (``s`` with noise g) and
    u(n) = ``controller(n, history)`` is held over [n dt, (n+1) dt), together with
    w(n). ``history`` maps ``"t"``, every sensor name and ``"u"`` to arrays of the
    samples 0..n (for ``"u"``: 0..n-1), read-only views.

    Parameters
    ----------
    cfg : Config
    controller : callable (n, history) -> float
    n_time : int
    rng : numpy.random.Generator
        Consumed exactly as by :func:`simulate` (same w, g for the same seed).
    path : path, optional
        If given, the run is also written as a dataset (signal ``u`` added). Closed
        loops are not checkpointed: the controller owns its state.
    progress : bool
    system, stepper : optional prebuilt objects for ``cfg``.

    Returns
    -------
    dict name -> (n_time,) ndarray
        ``t``, every sensor, ``u`` and the window energy ``energy`` = <V, V>.
    """
    validate(cfg)
    w, g, n_spin = draw_noise(cfg, n_time, rng)
    system = system or build_system(cfg)
    gp = system.grid
    cn = stepper or CrankNicolson(system, gp.dt_internal)
    names = system.sensor_names
    sig = np.zeros((len(names), n_time))
    u = np.zeros(n_time)
    energy = np.zeros(n_time)
    t = cfg.dt * np.arange(n_time)
    psi = np.zeros(system.n)
    for m in range(n_spin):
        psi = cn.advance(psi, gp.substeps, system.F_w * w[m])
    writer = None
    if path is not None:
        meta = _dataset_meta(cfg, system, dict(method="direct-closed-loop", noise_sha=_sha(w, g)))
        writer = DatasetWriter(Path(path), n_time=n_time, grid=system.snap_grid,
                               weights=system.snap_weights, signal_names=names[1:] + ("u",),
                               sensor_ops=system.snap_ops, meta=meta)
    try:
        bar = progress_bar(n_time, "closed loop", unit="sample", enabled=progress)
        for n in range(n_time):
            bar.update(1)
            sig[:, n] = system.sensors(psi)
            sig[0, n] += g[n]
            snap = system.snapshot(psi)
            energy[n] = float(system.snap_weights @ snap**2)
            if writer is not None:
                writer.snapshots[n] = snap
            hist = {"t": t[: n + 1], "u": u[:n]}
            hist.update({nm: sig[j, : n + 1] for j, nm in enumerate(names)})
            for a in hist.values():
                a.flags.writeable = False
            u[n] = float(controller(n, hist))
            psi = cn.advance(psi, gp.substeps, system.F_w * w[n_spin + n] + system.B_u * u[n])
        bar.close()
        out = {"t": t, **{nm: sig[j] for j, nm in enumerate(names)}, "u": u, "energy": energy}
        if writer is not None:
            writer.write(0, writer.snapshots[:n_time], out)
            writer.commit()
    except BaseException:
        if writer is not None:
            import shutil
            shutil.rmtree(writer.partial, ignore_errors=True)
        raise
    return out


# ---------------------------------------------------------------------------
# impulse response of the full state (the Galerkin model of section 3.1 of [1])
# ---------------------------------------------------------------------------

def impulse_response_state(system: BlasiusSystem, *, cache_dir: Path | None = None,
                           impulse_time: float | None = None, progress: bool = True,
                           stepper: CrankNicolson | None = None) -> NDArray:
    """The whole state psi(k dt), k = 0..K, after a unit w held on [0, dt).

    Unlike :func:`impulse_response` (snapshot window and sensors only) this keeps the
    streamfunction on the full computational domain, which the POD of the
    controllability Gramian and the Galerkin projection of section 3.1 of [1] need.

    Parameters
    ----------
    system : BlasiusSystem
    cache_dir : Path, optional
        If given, the response is stored in (and reused from) a subdirectory named by
        :func:`system_key` and the length; the computation resumes after a kill.
    impulse_time : float, optional
        Length K dt of the response; default the grid preset's ``impulse_time``.
    progress : bool
    stepper : CrankNicolson, optional

    Returns
    -------
    (K+1, n) ndarray
        Row k is psi(k dt) (row 0 is zero); a read-only memmap when cached.
    """
    cfg, gp = system.cfg, system.grid
    length = gp.impulse_time if impulse_time is None else float(impulse_time)
    K = int(round(length / cfg.dt))
    if K < 1:
        raise ValueError(f"impulse_time={length:g} must be at least one sampling interval solver.dt={cfg.dt:g}")
    cn = stepper
    if cache_dir is None:
        states = np.zeros((K + 1, system.n))
        _march_state(system, cn, states, 0, progress, None)
        return states
    key = {**system_key(cfg), "impulse_time": length, "what": "full state"}
    final = Path(cache_dir) / f"blasius-impulse-state-{config_hash(key)}"
    final.parent.mkdir(parents=True, exist_ok=True)
    part = final.with_name(final.name + ".partial")
    with FileLock(str(final) + ".lock"):
        if not (final / "done.json").exists():
            part.mkdir(exist_ok=True)
            f, ck = part / "states.npy", part / "checkpoint.json"
            if ck.exists() and f.exists():
                states = np.load(f, mmap_mode="r+")
                k0 = int(json.loads(ck.read_text())["k"])
                log.info("resuming the full-state impulse response at lag %d/%d", k0, K)
            else:
                states = np.lib.format.open_memmap(f, mode="w+", dtype=np.float64, shape=(K + 1, system.n))
                k0 = 0
            _march_state(system, cn, states, k0, progress, ck)
            states.flush()
            del states
            ck.unlink(missing_ok=True)
            write_json_atomic(part / "done.json", key)
            os.replace(part, final)
    return np.load(final / "states.npy", mmap_mode="r")


def _march_state(system: BlasiusSystem, cn: CrankNicolson | None, states: NDArray, k0: int,
                 progress: bool, checkpoint: Path | None) -> None:
    """Fill ``states[k0+1:]`` by Crank--Nicolson from ``states[k0]`` (F_w held on the first interval)."""
    gp = system.grid
    cn = cn or CrankNicolson(system, gp.dt_internal)
    K = states.shape[0] - 1
    psi = np.array(states[k0], dtype=float)
    last = time.monotonic()
    with progress_bar(K, "impulse response (full state)", unit="sample", enabled=progress, initial=k0) as bar:
        for k in range(k0 + 1, K + 1):
            psi = cn.advance(psi, gp.substeps, system.F_w if k == 1 else None)
            states[k] = psi
            bar.update(1)
            if checkpoint is not None and time.monotonic() - last > system.cfg.checkpoint_seconds:
                states.flush()
                write_json_atomic(checkpoint, {"k": k})
                last = time.monotonic()
