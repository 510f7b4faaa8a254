"""Datasets: what a solver produces and what every later stage reads.

A dataset is one simulated (or measured) run: the sampling times, the input
sensor signal ``s(n)`` of Eq. (2.3) of [1], other sensor signals (the
downstream friction sensor ``cp``, sensor arrays for LSE), velocity snapshots
on a window with the quadrature weights of the energy inner product, and
metadata. On disk it is a directory::

    meta.json        solver name, dt, units, seed, config, shapes
    signals.npz      t, s and every other sensor signal, float64
    grid.npz         weights, coordinates, sensor functionals on the snapshot vector
    snapshots.npy    (n_time, n_space) float32, time-major so that snapshots
                     stream to disk one after the other; read as a memmap
    key.json         what determined the data (cache entries only)
    content.json     sizes, hashes and finiteness of the files above, and the
                     dataset's content id (:mod:`dynobs.data.integrity`), written last

Conventions (stated once, used everywhere): signals are ``(n_time,)`` arrays
or ``(n_signals, n_time)`` with time last; the snapshot matrix handed to the
numerics is ``(n_space, n_time)`` (:attr:`Dataset.snapshots` is a transposed
view of the memmap: no copy, nothing loaded); a snapshot vector is laid out
component-major, then the spatial grid in C order, i.e. it reshapes to
``(n_components, *grid_shape)``.

Writing is atomic: a :class:`DatasetWriter` fills ``<name>.partial/``, seals it
(hashes every file, checks the arrays finite, writes ``content.json`` last) and
renames it to ``<name>/`` only when complete, so a reader never sees a
half-written dataset; :func:`load_dataset` checks a dataset against its content id
every time it opens it (cheaply: see :func:`dynobs.data.integrity.check_entry`).
:func:`cached_dataset` content-addresses simulated datasets by their solver config,
seed and length under ``outputs/cache`` and serialises concurrent requests for the
same dataset with a file lock, so two parallel sweep jobs simulate it once.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014), "A dynamic observer to
    capture and control perturbation energy in noise amplifiers".
"""

from __future__ import annotations

import json
import logging
import os
import shutil
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .atomic import write_json_atomic
from .integrity import CONTENT_FILE, Record, check_entry, seal

log = logging.getLogger(__name__)

FORMAT_VERSION = 2  # 2: sealed with a content id


@dataclass(frozen=True)
class SnapshotGrid:
    """Layout of a snapshot vector.

    Attributes
    ----------
    components : tuple of str
        Names of the field components, e.g. ``("u", "v")``.
    shape : tuple of int
        Spatial shape of one component, e.g. ``(ny, nx)`` or ``(nx,)``.
    coords : mapping of str to ndarray
        1-D coordinate arrays, one per spatial axis, in the order of ``shape``
        (e.g. ``{"y": (ny,), "x": (nx,)}``).
    """

    components: tuple[str, ...]
    shape: tuple[int, ...]
    coords: Mapping[str, np.ndarray]

    @property
    def n_space(self) -> int:
        return len(self.components) * int(np.prod(self.shape))

    def to_fields(self, v: np.ndarray) -> np.ndarray:
        """Reshape snapshot vector(s) ``(n_space, ...)`` to ``(n_comp, *shape, ...)``."""
        v = np.asarray(v)
        return v.reshape((len(self.components), *self.shape, *v.shape[1:]))


@dataclass(frozen=True)
class Dataset:
    """One run of a noise amplifier, sampled every ``dt``.

    Attributes
    ----------
    t : ndarray, shape (n_time,)
        Sampling instants.
    s : ndarray, shape (n_time,)
        The input sensor signal s(n) (Eq. 2.3 of [1]), fluctuating part.
    sensors : mapping of str to ndarray (n_time,)
        Other sensor signals, e.g. ``"cp"`` (the downstream friction sensor)
        or ``"lse_10_500_950/3"``.
    snapshot_data : ndarray, shape (n_time, n_space)
        Time-major snapshots as stored (usually a read-only float32 memmap).
    weights : ndarray, shape (n_space,)
        Quadrature weights of the energy inner product,
        <a, b> = sum(weights * a * b) ~ int (u_a u_b + v_a v_b) dx dy.
    grid : SnapshotGrid
        How a snapshot vector maps onto fields.
    sensor_ops : mapping of str to ndarray (n_space,)
        Sensors written as linear functionals of the snapshot vector,
        s(n) = sensor_ops["s"] @ V(n) (needed for C~_exact, Eq. 4.5), for the
        sensors whose support lies inside the snapshot window.
    meta : mapping
        ``dt``, ``units``, ``seed``, ``solver`` and solver-specific entries.
    path : Path or None
        Directory the dataset was read from.
    content_id : str or None
        Content id of the files it was read from (:mod:`dynobs.data.integrity`);
        what caches derived from the dataset are keyed by.
    """

    t: np.ndarray
    s: np.ndarray
    sensors: Mapping[str, np.ndarray]
    snapshot_data: np.ndarray
    weights: np.ndarray
    grid: SnapshotGrid
    sensor_ops: Mapping[str, np.ndarray] = field(default_factory=dict)
    meta: Mapping[str, Any] = field(default_factory=dict)
    path: Path | None = None
    content_id: str | None = None

    @property
    def dt(self) -> float:
        return float(self.meta["dt"])

    @property
    def n_time(self) -> int:
        return int(self.t.shape[0])

    @property
    def snapshots(self) -> np.ndarray:
        """Snapshot matrix ``(n_space, n_time)`` (a view; nothing is loaded)."""
        return self.snapshot_data.T

    def index_of(self, t: float, *, key: str = "t") -> int:
        """Index of the sample at time ``t``; raises if ``t`` is outside the run.

        ``key`` names the config entry that asked, for the error message.
        """
        n = int(round((t - float(self.t[0])) / self.dt))
        if n < 0 or n >= self.n_time:
            raise ValueError(
                f"{key}={t:g} lies outside the dataset, which covers "
                f"t in [{self.t[0]:g}, {self.t[-1]:g}] (dt={self.dt:g}); "
                f"change {key} or simulate a longer run"
            )
        return n

    def check_finite(self, *, key: str = "data") -> None:
        """Raise ``ValueError`` naming ``key`` if any signal or snapshot is NaN/Inf."""
        for name, sig in {"s": self.s, **self.sensors}.items():
            if not np.all(np.isfinite(sig)):
                raise ValueError(f"{key}: sensor signal {name!r} contains NaN or Inf")
        chunk = 512
        for i in range(0, self.n_time, chunk):
            if not np.all(np.isfinite(self.snapshot_data[i : i + chunk])):
                raise ValueError(
                    f"{key}: snapshots {i}..{min(i + chunk, self.n_time) - 1} contain NaN or Inf"
                )


def reserve_space(path: Path) -> None:
    """Allocate the blocks of ``path`` at its size now (``posix_fallocate``), so that writing it cannot fail.

    A sparse file mapped in memory gets its blocks when the pages are written; on a full
    disk that is a SIGBUS that kills the process with no message. Reserved up front, a
    full disk is an ``OSError`` (ENOSPC) before the simulation starts.
    """
    size = os.path.getsize(path)
    fd = os.open(path, os.O_RDWR)
    try:
        if hasattr(os, "posix_fallocate"):
            os.posix_fallocate(fd, 0, size)
        else:  # pragma: no cover - no posix_fallocate (macOS): check the free space instead
            free = os.statvfs(path).f_bavail * os.statvfs(path).f_frsize
            if free < size:
                raise OSError(28, f"{size / 2**30:.2f} GiB needed, {free / 2**30:.2f} GiB free", str(path))
    except OSError as exc:
        amount = f"{size / 2**30:.2f} GiB" if size >= 2**28 else f"{size / 2**20:.1f} MiB"
        raise OSError(exc.errno, f"{exc.strerror or exc} (reserving {amount} for {path.name})",
                      str(path)) from None
    finally:
        os.close(fd)


class DatasetWriter:
    """Write a dataset atomically, snapshot chunks streamed to disk.

    Use as a context manager; :meth:`commit` (called on a clean exit) seals
    ``<path>.partial`` (content id written last) and renames it to ``<path>``. On an
    exception the partial directory is kept only if ``keep_partial`` (a resumable
    solver checkpoints into it) and is otherwise removed. Only a ``keep_partial``
    writer resumes into an existing partial directory, and only if its arrays read
    back with the right shape; otherwise it starts over (with a warning).

    Parameters
    ----------
    path : Path
        Final dataset directory; must not exist.
    n_time : int
        Number of samples that will be written.
    grid : SnapshotGrid
    weights : ndarray (n_space,)
    signal_names : sequence of str
        Names of the sensor signals besides ``s``.
    sensor_ops : mapping, optional
    meta : mapping
        Must contain ``dt``.
    keep_partial : bool
        Keep ``<path>.partial`` after a failure so a resumable solver can go on.
    """

    def __init__(
        self,
        path: Path,
        *,
        n_time: int,
        grid: SnapshotGrid,
        weights: np.ndarray,
        signal_names: tuple[str, ...] | list[str] = (),
        sensor_ops: Mapping[str, np.ndarray] | None = None,
        meta: Mapping[str, Any],
        keep_partial: bool = False,
    ) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f"dataset {self.path} already exists")
        if "dt" not in meta:
            raise ValueError("meta must contain 'dt'")
        self.partial = self.path.with_name(self.path.name + ".partial")
        self.n_time = int(n_time)
        self.grid = grid
        self.keep_partial = keep_partial
        self.meta = dict(meta)
        weights = np.asarray(weights, dtype=float)
        if weights.shape != (grid.n_space,):
            raise ValueError(f"weights have shape {weights.shape}, expected ({grid.n_space},)")
        self.partial.mkdir(parents=True, exist_ok=True)
        grid_arrays = {"weights": weights}
        grid_arrays.update({f"coord_{k}": np.asarray(v) for k, v in grid.coords.items()})
        grid_arrays.update({f"op_{k}": np.asarray(v, float) for k, v in (sensor_ops or {}).items()})
        np.savez(self.partial / "grid.npz", **grid_arrays)
        self.signal_names = ("t", "s", *signal_names)
        shape = (self.n_time, grid.n_space)
        sig_shape = (len(self.signal_names), self.n_time)
        snap_file, sig_file = self.partial / "snapshots.npy", self.partial / "signals_partial.npy"
        resumed = keep_partial and snap_file.exists() and self._resume(snap_file, sig_file, shape, sig_shape)
        if not resumed:
            for f in self.partial.glob("checkpoint*"):  # it belongs to discarded arrays
                f.unlink()
            self.snapshots = np.lib.format.open_memmap(snap_file, mode="w+", dtype=np.float32, shape=shape)
            self.signals = np.lib.format.open_memmap(sig_file, mode="w+", dtype=np.float64, shape=sig_shape)
        for f in (snap_file, sig_file):  # a memory map on a full disk dies of SIGBUS; an OSError says why
            reserve_space(f)

    def _resume(self, snap_file: Path, sig_file: Path, shape: tuple, sig_shape: tuple) -> bool:
        """Open the arrays of an interrupted write; False (with a warning) if they do not read back."""
        try:
            self.snapshots = np.load(snap_file, mmap_mode="r+")
            self.signals = np.load(sig_file, mmap_mode="r+")
            got = (self.snapshots.shape, self.snapshots.dtype, self.signals.shape, self.signals.dtype)
            if got != (shape, np.float32, sig_shape, np.float64):
                raise ValueError(f"arrays of shape {got[0]}, {got[2]}, expected {shape}, {sig_shape}")
        except (ValueError, OSError, EOFError) as exc:
            log.warning("partial dataset %s cannot be resumed (%s); starting it over", self.partial, exc)
            self.__dict__.pop("snapshots", None)
            self.__dict__.pop("signals", None)
            return False
        return True

    def write(self, i0: int, snapshots: np.ndarray, signals: Mapping[str, np.ndarray]) -> None:
        """Write samples ``i0 .. i0+m-1``.

        Parameters
        ----------
        snapshots : ndarray (m, n_space)
            Time-major chunk.
        signals : mapping name -> (m,)
            Must contain ``t``, ``s`` and every name given at construction.
        """
        snapshots = np.asarray(snapshots)
        m = snapshots.shape[0]
        if i0 < 0 or i0 + m > self.n_time:
            raise IndexError(f"chunk {i0}..{i0 + m - 1} outside 0..{self.n_time - 1}")
        self.snapshots[i0 : i0 + m] = snapshots
        for j, name in enumerate(self.signal_names):
            self.signals[j, i0 : i0 + m] = signals[name]

    def flush(self) -> None:
        """Flush written chunks to disk (call before writing a checkpoint)."""
        self.snapshots.flush()
        self.signals.flush()

    def commit(self) -> Path:
        self.flush()
        sig = {name: np.array(self.signals[j]) for j, name in enumerate(self.signal_names)}
        np.savez(self.partial / "signals.npz", **sig)
        del self.snapshots, self.signals
        meta = {
            **self.meta,
            "format_version": FORMAT_VERSION,
            "n_time": self.n_time,
            "n_space": self.grid.n_space,
            "components": list(self.grid.components),
            "grid_shape": list(self.grid.shape),
            "coord_names": list(self.grid.coords),
            "signal_names": list(self.signal_names[2:]),
        }
        write_json_atomic(self.partial / "meta.json", meta)
        (self.partial / CONTENT_FILE).unlink(missing_ok=True)
        seal(self.partial, "dataset")  # content id written last; the resume state is not content
        os.replace(self.partial, self.path)
        for f in (self.path / "signals_partial.npy", *self.path.glob("checkpoint*")):  # kept until now: a
            f.unlink(missing_ok=True)  # kill while sealing resumes instead of starting over
        return self.path

    def __enter__(self) -> DatasetWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.commit()
        elif not self.keep_partial or issubclass(exc_type, OSError):  # a full disk: nothing worth resuming
            self.__dict__.pop("snapshots", None)
            self.__dict__.pop("signals", None)
            shutil.rmtree(self.partial, ignore_errors=True)


def load_dataset(path: Path | str, *, record: Record | None = None, full: bool = False) -> Dataset:
    """Open a dataset directory (snapshots memory-mapped, read-only), checked against its content id.

    Parameters
    ----------
    path : path
    record : Record, optional
        The result of a check just made by the caller (the check is not repeated).
    full : bool
        Check the snapshots in full (they are otherwise checked by size and time stamps).

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    dynobs.data.integrity.DamagedEntry
        Naming the file at fault if the dataset is damaged, incomplete or has no content id.
    """
    path = Path(path)
    if record is None:
        record = check_entry(path, "dataset", full=full)
        if record is None:
            raise FileNotFoundError(f"{path} is not a dataset (it does not exist)")
    meta = json.loads((path / "meta.json").read_text(encoding="utf-8"))
    with np.load(path / "signals.npz") as f:
        sig = {k: f[k] for k in f.files}
    with np.load(path / "grid.npz") as f:
        g = {k: f[k] for k in f.files}
    coords = {name: g[f"coord_{name}"] for name in meta["coord_names"]}
    grid = SnapshotGrid(tuple(meta["components"]), tuple(meta["grid_shape"]), coords)
    ops = {k[3:]: v for k, v in g.items() if k.startswith("op_")}
    snaps = np.load(path / "snapshots.npy", mmap_mode="r")
    t = sig.pop("t")
    s = sig.pop("s")
    return Dataset(t, s, sig, snaps, g["weights"], grid, ops, meta, path, record.content_id)
