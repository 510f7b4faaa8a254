"""Running the solver: noise, the fast LTI path, direct stepping, datasets.

Data model (Eq. 3.2 of [1])
---------------------------
The noise w(t) is held constant on each sampling interval [n dt, (n+1) dt)
(zero-order hold) with w(n) ~ N(0, W) i.i.d. from the caller's generator, so that
the sampled system is exactly x(n+1) = A x(n) + B_w w(n) and no datum depends on
the internal step. The generator is consumed as: w for all intervals
(``t_spinup/dt + n_time`` values), then g (``n_time`` values), whatever the method.
Open-loop datasets have g = 0: the sensor noise of ``solver.sensor_noise`` is added to
``s`` after simulation by the pipeline, so that one cached dataset serves every noise
level; a closed loop (:func:`dynobs.solver.blasius.loops.simulate_closed_loop`) adds g(n) ~ N(0, G) to the ``s`` its
controller sees, G = sensor_noise * var(s) with var(s) from the impulse response.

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
import logging
import time
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import scipy.fft as sfft
from numpy.typing import NDArray

from dynobs.data import DatasetWriter, config_hash, save_npz_atomic
from dynobs.progress import progress as progress_bar
from dynobs.sources.base import NoiseResponse

from .config import Config, config_dict, signal_names, validate
from .operators import BlasiusSystem, build_system
from .responses import ImpulseResponse, _load_checkpoint, impulse_response, system_key
from .responses import impulse_cache_dir as _impulse_cache_dir
from .stepper import CrankNicolson, available_cores

log = logging.getLogger(__name__)

_CHUNK_BYTES = 2.0e8  # working-set bytes of one FFT-convolution chunk


def draw_noise(cfg: Config, n_time: int, rng: np.random.Generator,
               G: float = 0.0) -> tuple[NDArray, NDArray, int]:
    """w for every interval (spin-up first) and g of variance ``G`` for every sample; returns (w, g, n_spin)."""
    n_spin = int(round(cfg.t_spinup / cfg.dt))
    w = np.sqrt(cfg.W) * rng.standard_normal(n_spin + n_time)
    g = np.sqrt(G) * rng.standard_normal(n_time)
    return w, g, n_spin


def noise_response(cfg: Config, *, data_dir: Path | str, progress: bool = False):
    """Responses of s and of the snapshots to a unit pulse of w (for the Wiener oracle).

    The impulse response of the ``impulse`` method, from its cache next to the datasets in
    ``data_dir`` (``solver.impulse_cache``), computed (and cached) if absent.

    Returns
    -------
    dynobs.sources.base.NoiseResponse
        One noise input: s (1, K+1), snapshots ((K+1, n_space),), W, and every sensor of
        :func:`~.config.signal_names` (``s``, ``cp``, the arrays; the rows of the cached
        ``signals.npy``), each (1, K+1), and the spin-up of the datasets (``solver.t_spinup``).
    """
    validate(cfg)
    cache = _impulse_cache_dir(cfg, Path(data_dir) / "dataset")
    name = f"blasius-impulse-w-{config_hash(system_key(cfg))}"
    if cache is not None and (cache / name / "done.json").exists():
        final = cache / name
        ir = ImpulseResponse(np.load(final / "snapshots.npy", mmap_mode="r"), np.load(final / "signals.npy"), 0.0)
    else:
        log.info("computing the impulse response of the noise source for the oracle")
        ir = impulse_response(build_system(cfg), cache_dir=cache, progress=progress)
    names = signal_names(cfg)
    if len(names) != ir.signals.shape[0]:
        raise ValueError(f"the impulse response of w holds {ir.signals.shape[0]} sensor rows, expected "
                         f"{len(names)} (solver.sensor_arrays give {names}); clear solver.impulse_cache")
    sensors = {name: ir.signals[i : i + 1] for i, name in enumerate(names)}
    return NoiseResponse(ir.signals[:1], (ir.snapshots,), float(cfg.W), sensors,
                         spinup=int(round(cfg.t_spinup / cfg.dt)))  # the datasets start from rest (draw_noise)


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




def simulate(cfg: Config, *, n_time: int, rng: np.random.Generator, path: Path | str,
             progress: bool = True, system: BlasiusSystem | None = None,
             u: NDArray | None = None) -> None:
    """Forced simulation from rest, written as a dataset at ``path`` (solver interface).

    Parameters
    ----------
    cfg : Config
    n_time : int
        Samples t = 0, dt, ..., (n_time-1) dt.
    rng : numpy.random.Generator
        Source of w(n) and g(n) = 0 (see module docstring for the order).
    path : path
        Final dataset directory (must not exist). A ``<path>.partial`` left by a
        killed run with the same config and seed is resumed.
    progress : bool
        Show progress bars.
    system : BlasiusSystem, optional
        A prebuilt system for ``cfg``.
    u : (n_time,) ndarray, optional
        The actuator signal u(n) of section 6 of [1], held over [n dt, (n+1) dt) through
        B_u (zero during the spin-up); stored as the signal ``u``. With the ``impulse``
        method its response is the convolution with the actuator's impulse response
        (computed once and cached like the noise's).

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
    u_full = _actuator_input(u, n_spin, n_time)
    system = system or build_system(cfg)
    names = system.sensor_names
    sha = _sha(w, g) if u_full is None else _sha(w, g, u_full)
    meta = _dataset_meta(cfg, system, dict(method=cfg.method, noise_sha=sha))
    extra = () if u_full is None else ("u",)
    with DatasetWriter(path, n_time=n_time, grid=system.snap_grid, weights=system.snap_weights,
                       signal_names=names[1:] + extra, sensor_ops=system.snap_ops, meta=meta,
                       keep_partial=True) as wr:
        ck = wr.partial / "checkpoint.npz"
        state = _load_checkpoint(ck) if ck.exists() else None
        if state is not None:
            if str(state["noise_sha"]) != meta["noise_sha"] or str(state["method"]) != cfg.method:
                raise ValueError(f"partial dataset {wr.partial} was written with another seed or "
                                 f"solver.method; delete it or use the same config and seed")
        if cfg.method == "impulse":
            ir = impulse_response(system, cache_dir=_impulse_cache_dir(cfg, path), progress=progress)
            wr.meta["impulse_tail_ratio"] = ir.tail_ratio
            wr.meta["impulse_content_id"] = ir.content_id
            inputs = [(ir, w)]
            if u_full is not None:
                ir_u = impulse_response(system, input="u", cache_dir=_impulse_cache_dir(cfg, path),
                                        progress=progress)
                wr.meta["impulse_tail_ratio_u"] = ir_u.tail_ratio
                wr.meta["impulse_content_id_u"] = ir_u.content_id
                inputs.append((ir_u, u_full))
            _write_convolution(wr, inputs, g, n_spin, n_time, names, cfg, state, progress)
        else:
            _write_direct(wr, system, w, g, n_spin, n_time, names, cfg, state, progress, u_full)
        if u_full is not None:
            wr.signals[len(wr.signal_names) - 1] = u_full[n_spin:]


def _actuator_input(u: NDArray | None, n_spin: int, n_time: int) -> NDArray | None:
    """u on every interval, spin-up (zeros) first, like the noise w; None without an actuator."""
    if u is None:
        return None
    u = np.asarray(u, dtype=float)
    if u.shape != (n_time,):
        raise ValueError(f"the actuator signal u has shape {u.shape}, expected ({n_time},)")
    return np.concatenate([np.zeros(n_spin), u])


def _sha(*arrays: NDArray) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def fft_workers() -> int:
    """Threads of the FFT convolutions: the cores this process may use. Each column's transform
    is computed alone whatever the threads, so the datasets are bitwise the same for any count."""
    return available_cores()


def _fft_conv(h: NDArray, wf: NDArray, nfft: int, n_spin: int, n_time: int, workers: int = 1) -> NDArray:
    """Causal convolution of kernels h (K+1, m) with the input whose rfft is ``wf``."""
    hf = sfft.rfft(h, n=nfft, axis=0, workers=workers)
    hf *= wf[:, None]
    return sfft.irfft(hf, n=nfft, axis=0, workers=workers)[n_spin:n_spin + n_time]


def _write_convolution(wr: DatasetWriter, inputs: list[tuple[ImpulseResponse, NDArray]], g: NDArray,
                       n_spin: int, n_time: int, names: tuple, cfg: Config,
                       state: dict | None, progress: bool) -> None:
    """Sum over the inputs (noise w, actuator u) of their impulse responses convolved with them."""
    K = max(ir.snapshots.shape[0] - 1 for ir, _ in inputs)
    nfft = sfft.next_fast_len(len(inputs[0][1]) + K + 1, real=True)
    fts = [(ir, sfft.rfft(x, n=nfft)) for ir, x in inputs]
    t = cfg.dt * np.arange(n_time)
    if state is None:  # signals first (cheap), then snapshot chunks
        sig = sum(_fft_conv(ir.signals.T, xf, nfft, n_spin, n_time) for ir, xf in fts).T
        sig[0] += g  # sensor noise on s, Eq. (2.3)
        for j, nm in enumerate(("t",) + names):
            wr.signals[j] = t if nm == "t" else sig[j - 1]
        c0 = 0
    else:
        c0 = int(state["c0"])
    ns = inputs[0][0].snapshots.shape[1]
    workers = fft_workers()
    chunk = max(64, int(_CHUNK_BYTES // (16 * nfft)))
    last = time.monotonic()
    with progress_bar(ns, "snapshots (FFT convolution)", unit="entry", enabled=progress, initial=c0,
                      unit_scale=True) as bar:
        while c0 < ns:
            c1 = min(ns, c0 + chunk)
            wr.snapshots[:, c0:c1] = sum(_fft_conv(ir.snapshots[:, c0:c1], xf, nfft, n_spin, n_time, workers)
                                         for ir, xf in fts)
            bar.update(c1 - c0)
            c0 = c1
            if time.monotonic() - last > cfg.checkpoint_seconds and c0 < ns:
                wr.flush()
                save_npz_atomic(wr.partial / "checkpoint.npz", c0=np.array(c0),
                                 noise_sha=np.array(wr.meta["noise_sha"]), method=np.array(cfg.method))
                last = time.monotonic()


def _write_direct(wr: DatasetWriter, system: BlasiusSystem, w: NDArray, g: NDArray, n_spin: int,
                  n_time: int, names: tuple, cfg: Config, state: dict | None, progress: bool,
                  u: NDArray | None = None) -> None:
    gp = system.grid
    cn = CrankNicolson(system, gp.dt_internal)

    def force(m: int) -> NDArray:  # F_w w + B_u u held over interval m
        return system.F_w * w[m] if u is None else system.F_w * w[m] + system.B_u * u[m]

    if state is None:
        psi = np.zeros(system.n)
        for m in range(n_spin):
            psi = cn.advance(psi, gp.substeps, force(m))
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
                psi = cn.advance(psi, gp.substeps, force(n_spin + n + i))
            sig[0] += g[n:n + m]
            d = {nm: sig[j] for j, nm in enumerate(names)}
            if u is not None:
                d["u"] = u[n_spin + n:n_spin + n + m]
            d["t"] = cfg.dt * np.arange(n, n + m)
            wr.write(n, snaps, d)
            n += m
            bar.update(m)
            if time.monotonic() - last > cfg.checkpoint_seconds and n < n_time:
                wr.flush()
                save_npz_atomic(wr.partial / "checkpoint.npz", n=np.array(n), psi=psi,
                                 noise_sha=np.array(wr.meta["noise_sha"]), method=np.array(cfg.method))
                last = time.monotonic()
