"""A sensor record from a file (CSV, netCDF, HDF5), checked, for a saved observer.

Every problem raises ``ValueError`` with one line naming the file, the variable and what is wrong.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

CSV_SUFFIXES = (".csv", ".txt", ".tsv", ".dat")
NETCDF_SUFFIXES = (".nc", ".nc4", ".cdf", ".netcdf")
HDF5_SUFFIXES = (".h5", ".hdf5", ".hdf", ".he5")
TIME_NAMES = ("t", "time")


@dataclass(frozen=True)
class Record:
    """One sensor signal read from a file.

    Attributes
    ----------
    s : (n_time,) ndarray
    t : (n_time,) ndarray or None
        Its sampling times, if the file has them.
    variable : str
        The column, variable or HDF5 dataset it came from.
    path : Path
    """

    s: np.ndarray
    t: np.ndarray | None
    variable: str
    path: Path


def read_signal(path: Path | str, variable: str | None = None, time: str | None = None,
                default_names: tuple[str, ...] = ("s",)) -> Record:
    """Read one sensor signal from a CSV, netCDF or HDF5 file (by the suffix).

    Parameters
    ----------
    path : path
    variable : str, optional
        Column (CSV), variable (netCDF) or dataset path (HDF5) holding the signal; by default
        the first of ``default_names`` present, else the only candidate.
    time : str, optional
        Column, variable or dataset of the sampling times; by default ``t`` or ``time`` if
        present (for netCDF also the signal's own dimension coordinate).
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    suffix = path.suffix.lower()
    if suffix in CSV_SUFFIXES:
        rec = _read_csv(path, variable, time, default_names)
    elif suffix in NETCDF_SUFFIXES:
        rec = _read_netcdf(path, variable, time, default_names)
    elif suffix in HDF5_SUFFIXES:
        rec = _read_hdf5(path, variable, time, default_names)
    else:
        raise ValueError(f"{path}: unknown file type {suffix!r}; expected one of "
                         f"{', '.join(CSV_SUFFIXES + NETCDF_SUFFIXES + HDF5_SUFFIXES)}")
    return _checked(rec)


def _pick(path: Path, names: list[str], variable: str | None, time: str | None,
          default_names: tuple[str, ...], what: str) -> str:
    if variable is not None:
        if variable not in names:
            raise ValueError(f"{path}: {what} {variable!r} not found; the file has {sorted(names)}")
        return variable
    for n in default_names:
        if n in names:
            return n
    rest = [n for n in names if n != time and n not in TIME_NAMES]
    if len(rest) == 1:
        return rest[0]
    raise ValueError(f"{path}: which {what} is the sensor? found {sorted(rest)}; choose one with --var")


def _time_name(path: Path, names: list[str], time: str | None, what: str) -> str | None:
    if time is not None:
        if time not in names:
            raise ValueError(f"{path}: time {what} {time!r} not found; the file has {sorted(names)}")
        return time
    return next((n for n in TIME_NAMES if n in names), None)


def _read_csv(path: Path, variable, time, default_names) -> Record:
    import pandas as pd

    try:
        df = pd.read_csv(path, sep=None, engine="python", comment="#")
    except (ValueError, pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not a readable CSV table ({str(exc).splitlines()[0]})") from None
    names = [str(c).strip() for c in df.columns]
    df.columns = names
    tname = _time_name(path, names, time, "column")
    name = _pick(path, names, variable, tname, default_names, "column")
    return Record(_numeric(path, name, df[name].to_numpy()), None if tname is None else
                  _numeric(path, tname, df[tname].to_numpy()), name, path)


def _read_netcdf(path: Path, variable, time, default_names) -> Record:
    import xarray as xr

    try:
        ds = xr.open_dataset(path)
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: not a readable netCDF file ({str(exc).splitlines()[0]})") from None
    with ds:
        names = [str(v) for v in ds.data_vars] + [str(c) for c in ds.coords]
        tname = _time_name(path, names, time, "variable")
        name = _pick(path, [str(v) for v in ds.data_vars], variable, tname, default_names, "variable")
        var = ds[name]
        if var.ndim != 1:
            raise ValueError(f"{path}: variable {name!r} has dimensions {var.dims}, expected one (time)")
        if tname is None and var.dims[0] in ds.coords:
            tname = str(var.dims[0])
        t = None
        if tname is not None:
            tv = ds[tname]
            if np.issubdtype(tv.dtype, np.datetime64):
                t = (tv.values - tv.values[0]) / np.timedelta64(1, "s")
            else:
                t = _numeric(path, tname, tv.values)
        return Record(_numeric(path, name, var.values), t, name, path)


def _read_hdf5(path: Path, variable, time, default_names) -> Record:
    import h5py

    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise ValueError(f"{path}: not a readable HDF5 file ({str(exc).splitlines()[0]})") from None
    with f:
        names: list[str] = []
        f.visititems(lambda n, obj: names.append(n) if isinstance(obj, h5py.Dataset) else None)
        tname = _time_name(path, names, time, "dataset")
        name = _pick(path, names, variable, tname, default_names, "dataset")
        s = np.squeeze(f[name][()])
        if s.ndim != 1:
            raise ValueError(f"{path}: dataset {name!r} has shape {f[name].shape}, expected one signal (n_time,)")
        t = None if tname is None else np.squeeze(f[tname][()])
        return Record(_numeric(path, name, s), None if t is None else _numeric(path, tname, t), name, path)


def _numeric(path: Path, name: str, values) -> np.ndarray:
    try:
        return np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{path}: {name!r} is not numeric") from None


def _checked(rec: Record) -> Record:
    p, name, s = rec.path, rec.variable, rec.s
    if s.ndim != 1 or s.size < 1:
        raise ValueError(f"{p}: {name!r} has shape {s.shape}, expected a non-empty signal (n_time,)")
    bad = np.flatnonzero(~np.isfinite(s))
    if bad.size:
        raise ValueError(f"{p}: {name!r} holds NaN or Inf at {bad.size} samples (first at index {bad[0]}); "
                         "fill or cut the gaps before estimating")
    if rec.t is not None:
        if rec.t.shape != s.shape:
            raise ValueError(f"{p}: the time axis has shape {rec.t.shape}, the signal {name!r} {s.shape}")
        if not np.all(np.isfinite(rec.t)):
            raise ValueError(f"{p}: the time axis of {name!r} holds NaN or Inf")
    return rec


def check_sampling(rec: Record, dt: float, *, rtol: float = 1e-6) -> float:
    """The record's first time; ``ValueError`` if its sampling is not uniform at ``dt`` (the observer's)."""
    if rec.t is None or rec.t.size < 2:
        return 0.0 if rec.t is None else float(rec.t[0])
    d = np.diff(rec.t)
    if np.any(np.abs(d - dt) > rtol * dt):
        i = int(np.argmax(np.abs(d - dt)))
        raise ValueError(f"{rec.path}: {rec.variable!r} is not sampled every dt = {dt:g} of the observer "
                         f"(t[{i + 1}] - t[{i}] = {d[i]:g}); resample the record at dt = {dt:g}")
    return float(rec.t[0])
