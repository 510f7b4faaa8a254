"""Runs of the LNS beyond the open-loop datasets: the closed loop and the actuator's response
(§6 of [1]), and the impulse response of the full state (the Galerkin model of §3.1).

Direct time stepping with the Crank--Nicolson stepper of :mod:`.stepper`; the noise is drawn
as by :func:`dynobs.solver.blasius.run.simulate` (same w and g for the same seed), and the
cached responses are sealed cache entries like the solver's other impulse responses.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from dynobs.data import DatasetWriter, cached_entry, config_hash, publish, write_json_atomic
from dynobs.progress import progress as progress_bar
from dynobs.sources.base import InputResponse

from .config import Config, validate
from .operators import BlasiusSystem, build_system
from .run import _dataset_meta, _impulse_cache_dir, _sha, draw_noise, impulse_response, system_key
from .stepper import CrankNicolson

log = logging.getLogger(__name__)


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
    system = system or build_system(cfg)
    G = 0.0
    if cfg.sensor_noise > 0:
        ir = impulse_response(system, cache_dir=None if path is None else _impulse_cache_dir(cfg, Path(path)),
                              progress=progress)
        G = cfg.sensor_noise * float(cfg.W * np.sum(ir.signals[0] ** 2))  # sensor_noise * var(s)
    w, g, n_spin = draw_noise(cfg, n_time, rng, G)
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
# the actuator's response (solver interface of section 6)
# ---------------------------------------------------------------------------

def actuator_response(cfg: Config, *, cache_dir: Path | str | None = None, progress: bool = True,
                      system: BlasiusSystem | None = None) -> InputResponse:
    """Response of snapshots, ``s`` and ``cp`` to a unit actuator pulse held on [0, dt) (solver interface).

    ``cache_dir`` is the datasets directory: the response is cached where
    :func:`simulate` caches the impulse responses (``solver.impulse_cache``).
    """
    validate(cfg)
    system = system or build_system(cfg)
    where = None if cache_dir is None else _impulse_cache_dir(cfg, Path(cache_dir) / "dataset")
    ir = impulse_response(system, input="u", cache_dir=where, progress=progress)
    names = system.sensor_names
    return InputResponse(ir.snapshots, {"s": ir.signals[names.index("s")], "cp": ir.signals[names.index("cp")]},
                         cfg.dt)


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
    name = f"blasius-impulse-state-{config_hash(key)}"
    final = Path(cache_dir) / name

    def build(path: Path) -> None:
        part = path.with_name(f"{name}.partial")
        part.mkdir(parents=True, exist_ok=True)
        f, ck = part / "states.npy", part / "checkpoint.json"
        if ck.exists() and f.exists():
            states = np.load(f, mmap_mode="r+")
            k0 = int(json.loads(ck.read_text(encoding="utf-8"))["k"])
            log.info("resuming the full-state impulse response at lag %d/%d", k0, K)
        else:
            states = np.lib.format.open_memmap(f, mode="w+", dtype=np.float64, shape=(K + 1, system.n))
            k0 = 0
        _march_state(system, cn, states, k0, progress, ck)
        states.flush()
        del states
        ck.unlink(missing_ok=True)
        write_json_atomic(part / "done.json", key)
        publish(part, path, "impulse")

    rec = cached_entry(final, build, kind="impulse", what="full-state impulse response", key="solver.impulse_cache")
    if not rec.finite:
        raise ValueError(f"impulse response {final} holds NaN or Inf: the discrete system is unstable; "
                         "check solver.dt_internal, solver.dx and solver.hyperviscosity")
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
