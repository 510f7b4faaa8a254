"""Impulse responses of the boundary layer: one Crank--Nicolson stepping for all of them.

Every dataset of the paper is a convolution with a sampled impulse response (the
``impulse`` method of :mod:`.run`): the response to the noise source F_w on the snapshot
window and at the sensors (the open-loop datasets, the Wiener oracle), the response to the
actuator B_u (§6 of [1]: the datasets with excitation, B̃_u) and the response of the whole
state to F_w (the Galerkin model of §3.1). They share the system and its factorisation, so
they come from one stepping: F_w and B_u are two right-hand sides of the same solves
(:meth:`~.stepper.BlockTridiagLU.solve` runs them column by column inside each block, so each
column's arithmetic is that of a solve on its own and the factor is read from memory once
for both), and the window and the sensors of w's response are read off the full state
that the stepping keeps. Each response stays a cache entry of its own (sealed, checked on
every read, rebuilt if damaged); the first request for any of them builds every one that is
missing, under one lock (:func:`dynobs.data.cached_entries`), checkpointed and resumed
bit-identically after a kill. A response is bitwise what a stepping of its input alone gives.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import logging
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from dynobs.data import cached_entries, config_hash, publish, save_npz_atomic, write_json_atomic
from dynobs.progress import progress as progress_bar

from .config import Config, config_dict, resolve_grid
from .operators import BlasiusSystem
from .stepper import CrankNicolson

log = logging.getLogger(__name__)

#: Fields of :class:`Config` that do not change the discrete system's impulse response.
_NON_SYSTEM_KEYS = ("W", "sensor_noise", "sensor_noise_seed", "method", "t_spinup", "checkpoint_seconds", "threads",
                    "impulse_cache", "name")
#: 2: stepped with the two-sided factorisation of :class:`~.stepper.BlockTridiagLU` (1: one-sided; the
#: responses differ by round-off, ~1e-13 of their size)
IMPULSE_FORMAT = 2
TAIL_WARN = 1e-4  # relative truncation of the impulse response tolerated silently
#: the responses one stepping gives: w and u on the snapshot window and at the sensors, w's full state
RESPONSES = ("w", "u", "state")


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
    content_id : str or None
        Content id of the cache entry it was read from (None if not cached).
    """

    snapshots: NDArray
    signals: NDArray
    tail_ratio: float
    content_id: str | None = None


def system_key(cfg: Config) -> dict:
    """The part of ``cfg`` that determines the discrete system (cache key)."""
    d = config_dict(cfg)
    for k in _NON_SYSTEM_KEYS:
        d.pop(k, None)
    g = resolve_grid(cfg)
    d.update(dx=g.dx, ny=g.ny, dt_internal=g.dt_internal, hyperviscosity=g.hyperviscosity,
             impulse_time=g.impulse_time, format=IMPULSE_FORMAT)
    return d


def state_key(cfg: Config, length: float) -> dict:
    """Cache key of the full-state response of w, ``length`` time units long."""
    return {**system_key(cfg), "impulse_time": float(length), "what": "full state"}


def entry_paths(cfg: Config, cache_dir: Path) -> dict[str, Path]:
    """Where each of :data:`RESPONSES` (at the preset's ``impulse_time``) is cached in ``cache_dir``."""
    h = config_hash(system_key(cfg))
    return {"w": cache_dir / f"blasius-impulse-w-{h}", "u": cache_dir / f"blasius-impulse-u-{h}",
            "state": cache_dir / f"blasius-impulse-state-{config_hash(state_key(cfg, resolve_grid(cfg).impulse_time))}"}


def impulse_cache_dir(cfg: Config, path: Path) -> Path | None:
    """The directory of the impulse responses for datasets cached at ``path`` (``solver.impulse_cache``)."""
    if cfg.impulse_cache == "":
        return None
    if cfg.impulse_cache == "auto":
        return Path(path).parent / "blasius-impulse"
    return Path(cfg.impulse_cache)


# ---------------------------------------------------------------------------
# the cached responses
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
        If given, the result is a cache entry in a subdirectory named by the hash of
        :func:`system_key`, built with every other missing response of :data:`RESPONSES`
        in one stepping (see the module docstring).
    progress : bool
    stepper : CrankNicolson, optional
        A factored stepper for ``system`` (built if absent).

    Returns
    -------
    ImpulseResponse
    """
    if input not in ("w", "u"):
        raise ValueError(f"input={input!r} must be 'w' or 'u'")
    K = int(round(system.grid.impulse_time / system.cfg.dt))
    if cache_dir is None:
        snaps, sig = np.zeros((K + 1, system.snap_grid.n_space)), np.zeros((len(system.sensor_names), K + 1))
        arrays = {"snapshots": {input: snaps}, "signals": {input: sig}, "state": None}
        _march(system, stepper, [input], arrays, 0, np.zeros((system.n, 1)), progress, None)
        return ImpulseResponse(snaps, sig, _warn_tail(snaps, input, system))
    final = _cached(system, Path(cache_dir), input, progress, stepper)
    snaps = np.load(final.path / "snapshots.npy", mmap_mode="r")
    sig = np.load(final.path / "signals.npy")
    return ImpulseResponse(np.asarray(snaps), sig, float(_tail_ratio(snaps)), final.content_id)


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
        The impulse responses' cache directory: at the preset's ``impulse_time`` the
        response is built with the others (module docstring); another length is an entry
        of its own.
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
    if cache_dir is None:
        states = np.zeros((K + 1, system.n))
        arrays = {"snapshots": {}, "signals": {}, "state": states}
        _march(system, stepper, ["w"], arrays, 0, np.zeros((system.n, 1)), progress, None)
        return states
    if length == gp.impulse_time:
        rec = _cached(system, Path(cache_dir), "state", progress, stepper)
    else:  # another length: an entry of its own
        key = state_key(cfg, length)
        path = Path(cache_dir) / f"blasius-impulse-state-{config_hash(key)}"
        rec = cached_entries({"state": path}, "state",
                             lambda names: _build(system, {"state": path}, {"state": key}, names, K, progress, stepper),
                             kind="impulse", what=_WHAT, key="solver.impulse_cache", lock=path)
    return np.load(rec.path / "states.npy", mmap_mode="r")


_WHAT = {"w": "impulse response (w)", "u": "impulse response (u)", "state": "full-state impulse response"}


def _cached(system: BlasiusSystem, cache_dir: Path, want: str, progress: bool, stepper: CrankNicolson | None):
    """The record of the cached response ``want``, every missing response built with it in one stepping."""
    cfg = system.cfg
    paths = entry_paths(cfg, cache_dir)
    keys = {"w": system_key(cfg), "u": system_key(cfg), "state": state_key(cfg, system.grid.impulse_time)}
    K = int(round(system.grid.impulse_time / cfg.dt))
    lock = cache_dir / f"blasius-impulse-set-{config_hash(system_key(cfg))}"
    rec = cached_entries(paths, want, lambda names: _build(system, paths, keys, names, K, progress, stepper),
                         kind="impulse", what=_WHAT, key="solver.impulse_cache", lock=lock)
    if not rec.finite:
        raise ValueError(f"impulse response {rec.path} holds NaN or Inf: the discrete system is unstable; "
                         "check solver.dt_internal, solver.dx and solver.hyperviscosity")
    return rec


def _build(system: BlasiusSystem, paths: dict[str, Path], keys: dict[str, dict], names: list[str], K: int,
           progress: bool, stepper: CrankNicolson | None) -> None:
    """Step the inputs the entries ``names`` need once, write each entry's ``.partial`` (its
    arrays and ``done.json``: its key in ``keys``) and publish it.

    The checkpoint (the lag, the state of every column and which entries it fills) is
    ``<first entry>.partial/checkpoint.npz``; a rerun resumes from it when it fills the
    same entries, else starts over.
    """
    inputs = [i for i in ("w", "u") if i in names or (i == "w" and "state" in names)]
    parts = {n: paths[n].with_name(paths[n].name + ".partial") for n in names}
    for p in parts.values():
        p.mkdir(parents=True, exist_ok=True)
    ck = parts[names[0]] / "checkpoint.npz"
    shapes = {"snapshots": (K + 1, system.snap_grid.n_space), "signals": (len(system.sensor_names), K + 1),
              "states": (K + 1, system.n)}
    window = [("snapshots.npy", "snapshots"), ("signals.npy", "signals")]
    files = {n: [("states.npy", "states")] if n == "state" else window for n in names}
    state = _load_checkpoint(ck) if ck.exists() else None
    arrays: dict = {}
    try:
        if state is None:
            raise FileNotFoundError("no checkpoint")
        if [str(x) for x in state["names"]] != names or state["psi"].shape != (system.n, len(inputs)):
            raise ValueError(f"it fills {list(state['names'])}, this run {names}")
        for n in names:
            for f, kind in files[n]:
                a = np.load(parts[n] / f, mmap_mode="r+")
                if a.shape != shapes[kind]:
                    raise ValueError(f"{parts[n] / f} has shape {a.shape}, expected {shapes[kind]}")
                arrays[n, kind] = a
        k0, psi = int(state["k"]), state["psi"].copy()
        log.info("resuming impulse response at lag %d/%d (%s)", k0, K, ", ".join(names))
    except (ValueError, OSError, EOFError, KeyError) as exc:
        if state is not None:
            log.warning("partial impulse responses %s cannot be resumed (%s); starting them over", ck, exc)
        arrays = {(n, kind): np.lib.format.open_memmap(parts[n] / f, mode="w+", dtype=np.float64, shape=shapes[kind])
                  for n in names for f, kind in files[n]}
        k0, psi = 0, np.zeros((system.n, len(inputs)))
    out = {"snapshots": {i: arrays[i, "snapshots"] for i in ("w", "u") if i in names},
           "signals": {i: arrays[i, "signals"] for i in ("w", "u") if i in names},
           "state": arrays.get(("state", "states"))}

    def checkpoint(k: int, psi: NDArray) -> None:
        for a in arrays.values():
            a.flush()
        save_npz_atomic(ck, k=np.array(k), psi=psi, names=np.array(names))

    _march(system, stepper, inputs, out, k0, psi, progress, checkpoint)
    for a in arrays.values():
        a.flush()
    for i in ("w", "u"):
        if i in names:
            _warn_tail(out["snapshots"][i], i, system)
    arrays.clear()  # the memmaps closed before the entries are sealed
    out.clear()
    for n in names:  # each entry as a separate stepping would have written it
        write_json_atomic(parts[n] / "done.json", keys[n])
        if n != names[0]:
            publish(parts[n], paths[n], "impulse")
    (parts[names[0]] / "checkpoint.npz").unlink(missing_ok=True)  # a kill from here on rebuilds the first entry
    publish(parts[names[0]], paths[names[0]], "impulse")


def _march(system: BlasiusSystem, cn: CrankNicolson | None, inputs: list[str], out: dict, k0: int,
           psi: NDArray, progress: bool, checkpoint) -> None:
    """Fill lags k0+1..K of ``out`` by Crank--Nicolson from ``psi`` (n, len(inputs)).

    Column j of ``psi`` is the response to ``inputs[j]`` (F_w or B_u held on the first
    interval); ``out["snapshots"][i]``, ``out["signals"][i]`` get the window and the sensors
    of input i, ``out["state"]`` (if not None) the full state of w.
    """
    gp = system.grid
    cn = cn or CrankNicolson(system, gp.dt_internal)
    force = np.stack([system.F_w if i == "w" else system.B_u for i in inputs], axis=1)
    K = next(iter(out["snapshots"].values())).shape[0] - 1 if out["snapshots"] else out["state"].shape[0] - 1
    last = time.monotonic()
    label = "impulse response" + (" (" + ", ".join(inputs + (["full state"] if out["state"] is not None else [])) + ")")
    with progress_bar(K, label, unit="sample", enabled=progress, initial=k0) as bar:
        for k in range(k0 + 1, K + 1):
            psi = cn.advance(psi, gp.substeps, force if k == 1 else None)
            for j, i in enumerate(inputs):
                col = psi[:, j]
                if i in out["snapshots"]:
                    out["snapshots"][i][k] = system.snapshot(col)
                    out["signals"][i][:, k] = system.sensors(col)
                if i == "w" and out["state"] is not None:
                    out["state"][k] = col
            bar.update(1)
            if checkpoint is not None and (time.monotonic() - last > system.cfg.checkpoint_seconds or k == K):
                checkpoint(k, psi)
                last = time.monotonic()


def _load_checkpoint(ck: Path) -> dict | None:
    """The arrays of a checkpoint, or None (with a warning) if it does not read back."""
    try:
        with np.load(ck) as c:
            return {k: c[k] for k in c.files}
    except (ValueError, OSError, EOFError) as exc:
        log.warning("checkpoint %s is unreadable (%s); starting that computation over", ck, exc)
        return None


def _tail_ratio(snaps: NDArray, _meta: object = None) -> float:
    K = snaps.shape[0] - 1
    k0 = max(1, int(0.95 * K))
    peak = max(float(np.abs(snaps[i]).max()) for i in range(0, K + 1, max(1, K // 200)))
    tail = max(float(np.abs(snaps[i]).max()) for i in range(k0, K + 1))
    return tail / peak if peak > 0 else 0.0


def _warn_tail(snaps: NDArray, input: str, system: BlasiusSystem) -> float:
    tail = _tail_ratio(snaps)
    if tail > TAIL_WARN:
        warnings.warn(f"impulse response not decayed ({input}): tail/peak = {tail:.2e} > {TAIL_WARN:g}; "
                      f"raise solver.impulse_time (now {system.grid.impulse_time})", RuntimeWarning,
                      stacklevel=4)
    return tail
