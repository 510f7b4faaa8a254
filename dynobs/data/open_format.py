"""The open dataset format: an xarray ``Dataset`` stored as zarr v3, and its reader and writer.

A dataset in the open format is a zarr v3 group (a directory ``NAME.zarr``) that any
xarray user reads with ``xarray.open_zarr(path, consolidated=False)``. Every variable,
its dimensions, units and which are optional are listed in ``docs/dataset.md``; in short:

``snapshots`` (time, component, *grid)
    float32 velocity snapshots, chunked along time, compressed (Blosc/LZ4, byte shuffle);
    the grid is ``(x)``, ``(y, x)``, ``(z, y, x)`` or unstructured ``(point)``.
``weights`` (component, *grid)
    quadrature weights of the energy inner product, <a, b> = sum(weights a b).
``signals`` (sensor, time)
    float64 sensor signals; ``sensor_x``, ``sensor_y``, ``sensor_kind`` (sensor) say where and
    what each sensor is; ``attrs["input_sensor"]`` names the input sensor s of Eq. (2.3) of [1].
``sensor_ops`` (sensor_op, component, *grid), optional
    sensors written as linear functionals of a snapshot (needed for C~_exact, Eq. 4.5).
``actuator`` (time), optional; ``masked`` (component, *grid), optional
    the actuator signal u(n) of §6 of [1]; points that held NaN (masked PIV vectors), stored as 0
    with zero weight.

The attributes hold ``format`` (:data:`FORMAT_NAME`), ``format_version``, ``dt``, ``units``
and ``provenance`` (JSON text). The writer (:func:`write_zarr`) fills ``NAME.zarr.partial``
and renames it into place once sealed: the attributes of the subgroup ``dynobs_content``
(written last) list every file with its size and hash and give the dataset's content id (the same record as a cache
entry's, :mod:`dynobs.data.integrity`), so a half-written or damaged dataset is never read.
:func:`open_zarr` checks a dataset against its content id (the snapshot chunks by size and
time stamps, in full with ``full=True``) and returns the :class:`dynobs.data.Dataset` every
stage reads, with the sensor chosen as input in ``s``.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014), "A dynamic observer to capture and
    control perturbation energy in noise amplifiers".
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
import zarr
from numcodecs import blosc
from zarr.codecs import BloscCodec

from .cache import write_json_atomic
from .integrity import CONTENT_FORMAT, DamagedEntry, Record, _content_id, _stamp
from .store import Dataset, SnapshotGrid

FORMAT_NAME = "dynobs-dataset"
FORMAT_VERSION = 1
#: grid dimension names, in the order they appear after ``component``
GRID_DIMS = (("x",), ("y", "x"), ("z", "y", "x"), ("point",))
#: the bulk array: its chunk files are checked by size and time stamps between full checks
BULK = "snapshots"
#: the content record (``content.json`` of a cache entry) as the attributes of a zarr subgroup, so that
#: zarr and xarray see a valid hierarchy; written last
RECORD = "dynobs_content/zarr.json"
CHUNK_BYTES = 1 << 23  #: target size of one snapshot chunk (8 MiB of float32)
_READ = 1 << 24


def compressor() -> BloscCodec:
    """The snapshots' codec: Blosc LZ4 with byte shuffle (fast enough to stream GB/s on 2 cores)."""
    return BloscCodec(cname="lz4", clevel=5, shuffle="shuffle")


def time_chunk(n_space: int) -> int:
    """Snapshots per chunk: about :data:`CHUNK_BYTES` of float32."""
    return max(1, CHUNK_BYTES // (4 * max(1, n_space)))


def grid_dims(ds: xr.Dataset | xr.DataArray) -> tuple[str, ...]:
    """The grid dimensions of ``weights`` (everything after ``component``)."""
    dims = tuple(ds["weights"].dims if isinstance(ds, xr.Dataset) else ds.dims)
    if dims[:1] != ("component",) or dims[1:] not in GRID_DIMS:
        raise ValueError(f"weights have dims {dims}, expected ('component', *grid) with grid one of {GRID_DIMS}")
    return dims[1:]


# ---- writing -------------------------------------------------------------------------------------


def dataset_to_xarray(ds: Dataset, *, provenance: Mapping[str, Any] | None = None,
                      with_snapshots: bool = True) -> xr.Dataset:
    """A :class:`dynobs.data.Dataset` as an open-format xarray ``Dataset``.

    The input sensor is stored as ``s``, the other sensors under their names, the sensor
    functionals as ``sensor_ops``. ``with_snapshots=False`` leaves the snapshots out (the
    writer streams them from ``ds.snapshot_data``).
    """
    g = ds.grid
    dims = tuple(g.coords)[: len(g.shape)] if len(g.coords) >= len(g.shape) else ("point",)
    if dims not in GRID_DIMS:
        dims = ("point",)
    shape = (len(g.components), *g.shape)
    coords: dict[str, Any] = {"time": ("time", np.asarray(ds.t, float)),
                              "component": ("component", np.array(g.components, dtype=object))}
    for d in dims:
        if d in g.coords:
            coords[d] = (d, np.asarray(g.coords[d], float))
    names = ["s", *(k for k in ds.sensors if k != "u")]  # u, the actuator signal of §6, is ``actuator``
    sig = np.stack([np.asarray(ds.s, float), *[np.asarray(ds.sensors[k], float) for k in names[1:]]])
    meta = dict(ds.meta)
    pos = meta.get("sensor_x", {})
    kinds = meta.get("sensor_kind", {})
    coords["sensor"] = ("sensor", np.array(names, dtype=object))
    coords["sensor_x"] = ("sensor", np.array([float(pos.get(n, np.nan)) for n in names]))
    coords["sensor_kind"] = ("sensor", np.array([str(kinds.get(n, "")) for n in names], dtype=object))
    data = {"weights": (("component", *dims), np.asarray(ds.weights, float).reshape(shape)),
            "signals": (("sensor", "time"), sig)}
    if ds.sensor_ops:
        coords["sensor_op"] = ("sensor_op", np.array(list(ds.sensor_ops), dtype=object))
        data["sensor_ops"] = (("sensor_op", "component", *dims),
                              np.stack([np.asarray(v, float).reshape(shape) for v in ds.sensor_ops.values()]))
    if "u" in ds.sensors:
        data["actuator"] = (("time",), np.asarray(ds.sensors["u"], float))
    if with_snapshots:
        data["snapshots"] = (("time", "component", *dims),
                             np.asarray(ds.snapshot_data).reshape((ds.n_time, *shape)))
    keep = {k: v for k, v in meta.items() if k not in ("sensor_x", "sensor_kind")}
    attrs = {"dt": float(ds.dt), "input_sensor": "s",
             "units": json.dumps(meta.get("units", "")),
             "provenance": json.dumps({"source": "dynobs", "meta": keep, **dict(provenance or {})},
                                      sort_keys=True, default=str)}
    if "cp" in ds.sensors:
        attrs["downstream_sensor"] = "cp"
    return xr.Dataset(data, coords=coords, attrs=attrs)


def write_zarr(xds: xr.Dataset, path: Path | str, *, snapshots: Any = None, overwrite: bool = False) -> Record:
    """Write an open-format dataset atomically: ``<path>.partial``, sealed, then renamed to ``path``.

    Parameters
    ----------
    xds : xarray.Dataset
        The variables and attributes of the format (``snapshots`` may be left out and given as
        ``snapshots``); ``dt`` is required in its attributes.
    path : path
        ``NAME.zarr``; must not exist unless ``overwrite``.
    snapshots : array-like (n_time, n_space) or (n_time, n_comp, *grid), optional
        Streamed to disk one time chunk at a time (a memmap is never read whole).
    overwrite : bool
        Replace an existing dataset at ``path`` (only once the new one is sealed).

    Returns
    -------
    Record
        The seal: content id and files.
    """
    path = Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path} already exists; choose another name or remove it")
    if "dt" not in xds.attrs:
        raise ValueError("the dataset has no 'dt' attribute (the sampling interval)")
    dims = grid_dims(xds)
    n_time = int(xds.sizes["time"])
    shape = (int(xds.sizes["component"]), *(int(xds.sizes[d]) for d in dims))
    n_space = int(np.prod(shape))
    if snapshots is None:
        snapshots = xds["snapshots"].data
        meta_ds = xds.drop_vars("snapshots")
    else:
        meta_ds = xds.drop_vars("snapshots", errors="ignore")
    if tuple(np.shape(snapshots)) not in ((n_time, n_space), (n_time, *shape)):
        raise ValueError(f"snapshots have shape {np.shape(snapshots)}, expected {(n_time, *shape)} "
                         f"(time, component, {', '.join(dims)})")
    partial = path.with_name(path.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    attrs = {**meta_ds.attrs, "format": FORMAT_NAME, "format_version": FORMAT_VERSION}
    meta_ds = meta_ds.assign_attrs(attrs)
    try:
        meta_ds.to_zarr(partial, mode="w", zarr_format=3, consolidated=False)
        group = zarr.open_group(partial, mode="r+", zarr_format=3)
        ct = time_chunk(n_space)
        arr = group.create_array(BULK, shape=(n_time, *shape), chunks=(ct, *shape), dtype="float32",
                                 compressors=[compressor()], dimension_names=["time", "component", *dims],
                                 fill_value=0.0)
        finite = True
        for i0 in range(0, n_time, ct):
            block = np.asarray(snapshots[i0 : i0 + ct], dtype=np.float32).reshape((-1, *shape))
            finite = finite and bool(np.isfinite(block).all())
            arr[i0 : i0 + block.shape[0]] = block
        record = seal_zarr(partial, info={"snapshots_finite": finite, "n_time": n_time, "n_space": n_space})
        if path.exists():
            aside = path.with_name(path.name + ".replaced")
            shutil.rmtree(aside, ignore_errors=True)
            os.replace(path, aside)
            os.replace(partial, path)
            shutil.rmtree(aside, ignore_errors=True)
        else:
            os.replace(partial, path)
    except BaseException:
        shutil.rmtree(partial, ignore_errors=True)
        raise
    return Record(path, record.kind, record.content_id, record.files, record.info)


def export_zarr(ds: Dataset, path: Path | str, *, provenance: Mapping[str, Any] | None = None,
                overwrite: bool = False) -> Record:
    """Write a :class:`dynobs.data.Dataset` in the open format (snapshots streamed from its memmap)."""
    xds = dataset_to_xarray(ds, provenance=provenance, with_snapshots=False)
    return write_zarr(xds, path, snapshots=ds.snapshot_data, overwrite=overwrite)


# ---- content id --------------------------------------------------------------------------------------


def _files(root: Path) -> list[str]:
    out = []
    for dirpath, _, names in os.walk(root):
        for n in names:
            rel = os.path.relpath(os.path.join(dirpath, n), root)
            if rel.replace(os.sep, "/") != RECORD and ".tmp" not in n:
                out.append(rel.replace(os.sep, "/"))
    return sorted(out)


def _hash_file(p: Path) -> str:
    h = hashlib.blake2b(digest_size=16)
    with open(p, "rb") as f:
        while buf := f.read(_READ):
            h.update(buf)
    return h.hexdigest()


def _is_bulk(rel: str) -> bool:
    return rel.startswith(f"{BULK}/c/")


def seal_zarr(root: Path | str, info: Mapping[str, Any] | None = None) -> Record:
    """Hash every file of a zarr dataset and write ``content.json`` (the content id) last."""
    root = Path(root)
    files = {rel: {"hash": _hash_file(root / rel), "finite": True, **_stamp(root / rel)} for rel in _files(root)}
    if info and not info.get("snapshots_finite", True):
        files[f"{BULK}/zarr.json"]["finite"] = False
    cid = _content_id("dataset", files)
    rec = {"format": CONTENT_FORMAT, "kind": "dataset", "content_id": cid, "files": files,
           "info": {"format": FORMAT_NAME, **dict(info or {})}}
    (root / RECORD).parent.mkdir(exist_ok=True)
    write_json_atomic(root / RECORD, {"zarr_format": 3, "node_type": "group", "attributes": rec})
    return Record(root, "dataset", cid, files, rec["info"])


def check_zarr(path: Path | str, *, full: bool = False) -> Record:
    """Check a zarr dataset against its content id; raises :class:`DamagedEntry` naming the file at fault.

    Metadata and every small array are hashed again on each call; the snapshot chunks are
    hashed when their size or time stamps changed, and always with ``full=True``. A file that
    is not in the record (a chunk added by hand) is reported too.
    """
    path = Path(path)
    if not path.is_dir():
        raise FileNotFoundError(f"{path} is not an open-format dataset (no such directory)")
    cfile = path / RECORD
    if not cfile.exists():
        raise DamagedEntry(path, RECORD, "missing: the dataset has no content id (not sealed: an interrupted "
                                         "write, or not written by dynobs)")
    try:
        rec = json.loads(cfile.read_text())["attributes"]
        files = rec["files"]
        ok = rec.get("format") == CONTENT_FORMAT and rec.get("content_id") == _content_id(rec["kind"], files)
    except (ValueError, KeyError, TypeError, OSError) as exc:
        raise DamagedEntry(path, RECORD, f"unreadable ({exc})") from None
    if not ok:
        raise DamagedEntry(path, RECORD, "does not match its own content id (edited or damaged)")
    extra = sorted(set(_files(path)) - set(files))
    if extra:
        raise DamagedEntry(path, extra[0], "is not part of the sealed dataset (added after it was written)")
    for rel, want in files.items():
        p = path / rel
        try:
            stamp = _stamp(p)
        except FileNotFoundError:
            raise DamagedEntry(path, rel, "missing (deleted?)") from None
        if stamp["size"] != want["size"]:
            raise DamagedEntry(path, rel, f"{stamp['size']} bytes, {want['size']} when it was sealed")
        changed = stamp["mtime_ns"] != want["mtime_ns"] or stamp["ctime_ns"] != want["ctime_ns"]
        if _is_bulk(rel) and not full and not changed:
            continue
        if _hash_file(p) != want["hash"]:
            raise DamagedEntry(path, rel, "content differs from its content id (overwritten or damaged)")
    return Record(path, "dataset", rec["content_id"], files, dict(rec.get("info") or {}))


def is_dataset_dir(path: Path | str) -> bool:
    """Whether ``path`` is an open-format dataset (a zarr group of this format, sealed or not)."""
    path = Path(path)
    if (path / RECORD).exists():
        return True
    try:
        attrs = json.loads((path / "zarr.json").read_text(encoding="utf-8")).get("attributes") or {}
    except (OSError, ValueError, AttributeError):
        return False
    return attrs.get("format") == FORMAT_NAME


def find_datasets(root: Path | str) -> list[Path]:
    """Open-format datasets at or below ``root`` (``.partial`` writes excluded; nothing inside a dataset)."""
    root = Path(root)
    if root.is_dir() and is_dataset_dir(root):
        return [root]
    out = []
    for dirpath, dirnames, _ in os.walk(root):
        keep = []
        for d in sorted(dirnames):
            p = Path(dirpath) / d
            if ".partial" in d or ".discarded" in d or ".replaced" in d:
                continue
            if is_dataset_dir(p):
                out.append(p)
            else:
                keep.append(d)
        dirnames[:] = keep  # never walk into a dataset's chunk directories
    return sorted(out)


# ---- reading -------------------------------------------------------------------------------------


def open_xarray(path: Path | str, *, check: bool = True, full: bool = False) -> tuple[xr.Dataset, Record | None]:
    """The dataset as a lazy xarray ``Dataset`` (checked against its content id unless ``check=False``)."""
    path = Path(path)
    rec = check_zarr(path, full=full) if check else None
    xds = xr.open_zarr(path, consolidated=False, zarr_format=3)
    if xds.attrs.get("format") != FORMAT_NAME:
        raise ValueError(f"{path}: attribute format={xds.attrs.get('format')!r}, expected {FORMAT_NAME!r} "
                         "(import the file first: python -m dynobs.data import FILE --to DATASET.zarr)")
    if int(xds.attrs.get("format_version", -1)) > FORMAT_VERSION:
        raise ValueError(f"{path}: format_version={xds.attrs['format_version']} is newer than this dynobs "
                         f"reads ({FORMAT_VERSION})")
    return xds, rec


def sensor_names(xds: xr.Dataset) -> list[str]:
    return [str(n) for n in xds["sensor"].values]


def _written_layout(meta: Mapping[str, Any]) -> bool:
    """Whether the bulk array is laid out as :func:`write_zarr` writes it: float32, regular chunks along
    time only, default ``/`` chunk keys, the ``bytes`` (little-endian) then one ``blosc`` codec."""
    try:
        codecs = meta["codecs"]
        grid = meta["chunk_grid"]
        return (meta["data_type"] == "float32" and grid["name"] == "regular"
                and list(grid["configuration"]["chunk_shape"][1:]) == list(meta["shape"][1:])
                and meta["chunk_key_encoding"] == {"name": "default", "configuration": {"separator": "/"}}
                and len(codecs) == 2 and codecs[0] == {"name": "bytes", "configuration": {"endian": "little"}}
                and codecs[1]["name"] == "blosc" and not meta.get("storage_transformers"))
    except (KeyError, TypeError, IndexError):
        return False


def read_snapshots(path: Path | str, i0: int = 0, i1: int | None = None) -> np.ndarray:
    """Snapshots ``i0 .. i1-1`` as a float32 ``(n, n_space)`` array (decompressed chunk by chunk).

    On the layout :func:`write_zarr` writes (:func:`_written_layout`) each chunk file is
    decompressed by Blosc straight into its rows of the result (zarr's own pipeline costs
    about twice the decompression: ``benchmarks/bench_dataset.py``); any other layout is read
    through zarr.
    """
    path = Path(path)
    meta = json.loads((path / BULK / "zarr.json").read_text(encoding="utf-8"))
    shape = [int(n) for n in meta["shape"]]
    i1 = shape[0] if i1 is None else int(i1)
    if not _written_layout(meta) or sys.byteorder != "little":
        block = zarr.open_array(path / BULK, mode="r", zarr_format=3)[i0:i1]
        return block.reshape((block.shape[0], -1))
    ct = int(meta["chunk_grid"]["configuration"]["chunk_shape"][0])
    n_space = int(np.prod(shape[1:]))
    out = np.empty((i1 - i0, n_space), dtype=np.float32)
    tail = "/".join("0" * (len(shape) - 1))
    for c in range(i0 // ct, -(-i1 // ct)):
        a = c * ct  # the chunk's first sample; zarr writes whole chunks, the last one padded
        lo, hi = max(a, i0), min(a + ct, i1)
        try:
            raw = (path / BULK / "c" / str(c) / tail).read_bytes()
        except FileNotFoundError:  # a chunk never written holds the fill value
            out[lo - i0 : hi - i0] = float(meta.get("fill_value") or 0.0)
            continue
        if (lo, hi) == (a, a + ct):
            blosc.decompress(raw, out[lo - i0 : hi - i0])
        else:
            block = np.frombuffer(blosc.decompress(raw), dtype=np.float32).reshape(ct, n_space)
            out[lo - i0 : hi - i0] = block[lo - a : hi - a]
    return out


def open_zarr(path: Path | str, *, sensor: str | None = None, cp: str | None = None, i0: int = 0,
              i1: int | None = None, full: bool = False) -> Dataset:
    """Read an open-format dataset (or samples ``i0 .. i1-1`` of it) as a :class:`dynobs.data.Dataset`.

    Parameters
    ----------
    path : path
        ``NAME.zarr``.
    sensor : str, optional
        The input sensor, returned as ``s`` (default: the ``input_sensor`` attribute).
    cp : str, optional
        The downstream sensor, returned as ``cp`` (default: the ``downstream_sensor`` attribute,
        if any); the other sensors keep their names.
    i0, i1 : int
        Samples read; the time axis keeps the file's instants.
    full : bool
        Hash the snapshot chunks too.

    Returns
    -------
    Dataset
        Snapshots in memory, ``content_id`` that of the file (suffixed with the sample range
        and the sensors chosen, when they are not the whole file and its defaults).

    Raises
    ------
    DamagedEntry
        If the dataset does not match its content id.
    ValueError
        If ``sensor``/``cp`` is not in the file, or the dataset holds NaN.
    """
    path = Path(path)
    xds, rec = open_xarray(path, full=full)
    names = sensor_names(xds)
    sensor = sensor or xds.attrs.get("input_sensor")
    cp = cp or xds.attrs.get("downstream_sensor")
    for key, name in (("sensor", sensor), ("cp", cp)):
        if name is not None and name not in names:
            raise ValueError(f"solver.{key}={name!r} is not a sensor of {path}; it holds {names}")
    if sensor is None:
        raise ValueError(f"{path} names no input sensor; set solver.sensor to one of {names}")
    if rec is not None and not rec.info.get("snapshots_finite", True):
        raise ValueError(f"{path}: the snapshots hold NaN or Inf; re-import the file (masked vectors become "
                         "zero-weight points) or run python -m dynobs.data check on it")
    n_all = int(xds.sizes["time"])
    i1 = n_all if i1 is None else int(i1)
    if not 0 <= i0 < i1 <= n_all:
        raise ValueError(f"samples {i0}..{i1 - 1} lie outside {path}, which holds {n_all}")
    dims = grid_dims(xds)
    comps = tuple(str(c) for c in xds["component"].values)
    coords = {d: np.asarray(xds[d].values, float) for d in ("x", "y", "z") if d in xds.coords}
    if dims != ("point",):
        missing = [d for d in dims if d not in coords]
        if missing:
            raise ValueError(f"{path}: the grid dimension(s) {missing} have no coordinate variable")
        coords = {d: coords[d] for d in dims}
    grid = SnapshotGrid(comps, tuple(int(xds.sizes[d]) for d in dims), coords)
    sig = np.asarray(xds["signals"].values, float)[:, i0:i1]
    by_name = dict(zip(names, sig))
    s = by_name.pop(sensor)
    sensors = {("cp" if n == cp else n): v for n, v in by_name.items()}
    ops = {}
    if "sensor_ops" in xds:
        for n, op in zip(xds["sensor_op"].values, xds["sensor_ops"].values):
            n = str(n)
            ops[{sensor: "s", cp: "cp"}.get(n, n)] = np.asarray(op, float).ravel()
    units = xds.attrs.get("units", "")
    try:
        units = json.loads(units)
    except (TypeError, ValueError):
        pass
    x_pos = dict(zip(names, np.asarray(xds["sensor_x"].values, float))) if "sensor_x" in xds else {}
    meta = {"dt": float(xds.attrs["dt"]), "units": units, "solver": "file", "source_path": str(path),
            "input_sensor": sensor, "downstream_sensor": cp, "sensor_x": x_pos,
            "sensor_kind": dict(zip(names, (str(k) for k in xds["sensor_kind"].values)))
            if "sensor_kind" in xds else {},
            "provenance": xds.attrs.get("provenance", ""), "has_actuator": "actuator" in xds}
    if "actuator" in xds:
        sensors["u"] = np.asarray(xds["actuator"].values, float)[i0:i1]
    snaps = read_snapshots(path, i0, i1)
    snaps.setflags(write=False)
    cid = None
    if rec is not None:
        cid = rec.content_id
        if (i0, i1) != (0, n_all) or sensor != xds.attrs.get("input_sensor") or cp != xds.attrs.get(
                "downstream_sensor"):
            cid = hashlib.blake2b(f"{cid}:{i0}:{i1}:{sensor}:{cp}".encode(), digest_size=16).hexdigest()
    weights = np.asarray(xds["weights"].values, float).ravel()
    t = np.asarray(xds["time"].values, float)[i0:i1]
    return Dataset(t, s, sensors, snaps, weights, grid, ops, meta, path, cid)
