"""Readers of array files: netCDF (xarray), HDF5 (h5py), MATLAB ``.mat`` v5 (SciPy) and v7.3 (HDF5)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .build import ImportFailure, Source


def read_netcdf(path: Path) -> Source:
    """A netCDF (or any file xarray opens) with its dimension names; variables read lazily."""
    import xarray as xr

    try:
        ds = xr.open_dataset(path)
    except (OSError, ValueError) as exc:
        raise ImportFailure(str(path), "-", f"not a readable netCDF file ({exc})") from None
    names = list(ds.variables)
    return Source(str(path), "netcdf", {n: (lambda n=n: ds[n].values) for n in names},
                  {n: tuple(ds[n].dims) for n in names}, {"units": {n: ds[n].attrs.get("units", "") for n in names
                                                                    if ds[n].attrs.get("units")}})


def _h5_datasets(f, transpose: bool) -> dict:
    import h5py

    out: dict = {}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset) and obj.dtype.kind in "biuf":
            out[name] = (lambda obj=obj: (obj[()].T if transpose else obj[()]))
    f.visititems(visit)
    return out


def read_hdf5(path: Path) -> Source:
    """An HDF5 file (h5py): every numeric dataset by its path (``group/name``); dims from dimension scales."""
    import h5py

    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise ImportFailure(str(path), "-", f"not a readable HDF5 file ({exc})") from None
    arrays = _h5_datasets(f, transpose=False)
    dims = {}
    for name in arrays:
        ds = f[name]
        labels = [ds.dims[i][0].name.lstrip("/") if len(ds.dims[i]) else "" for i in range(ds.ndim)]
        if all(labels):
            dims[name] = tuple(labels)
    return Source(str(path), "hdf5", arrays, dims)


def read_mat(path: Path) -> Source:
    """A MATLAB ``.mat`` file: v5 through ``scipy.io.loadmat``, v7.3 (HDF5) through h5py.

    Arrays keep MATLAB's axis order in both (v7.3 stores them transposed; they are turned
    back). Fields of structs read as ``struct.field``.
    """
    import h5py

    if h5py.is_hdf5(path):
        f = h5py.File(path, "r")
        arrays = {k: v for k, v in _h5_datasets(f, transpose=True).items() if not k.startswith("#")}
        return Source(str(path), "mat-v7.3", arrays)
    import scipy.io

    try:
        m = scipy.io.loadmat(path, squeeze_me=False, struct_as_record=True)
    except (ValueError, OSError, NotImplementedError) as exc:
        raise ImportFailure(str(path), "-", f"not a readable MATLAB file ({exc})") from None
    arrays: dict = {}

    def add(prefix: str, v) -> None:
        if isinstance(v, np.ndarray) and v.dtype.names:
            for fld in v.dtype.names:
                if v.size == 1:
                    add(f"{prefix}.{fld}", v[fld].item() if v[fld].dtype == object else v[fld])
        elif isinstance(v, np.ndarray) and v.dtype.kind in "biuf":
            arrays[prefix] = v
        elif isinstance(v, np.ndarray) and v.dtype == object and v.size and all(
                isinstance(e, np.ndarray) and e.dtype.kind in "biuf" for e in v.flat):
            shapes = {e.shape for e in v.flat}
            if len(shapes) == 1:  # a cell array of equal frames (PIVlab's u_original{n}): stack along a last axis
                arrays[prefix] = np.stack([e for e in v.flat], axis=-1)
    for k, v in m.items():
        if not k.startswith("__"):
            add(k, v)
    return Source(str(path), "mat-v5", arrays)
