"""Importers: files that other codes wrote, turned into open-format datasets.

``python -m dynobs.data import FILE --to DATASET.zarr [--map roles.yaml] [role options]``.
The format is told by the file (suffix, HDF5 signature) or given with ``--format``:

=============  ===========================================  ====================================
format         reads                                        weights when the file has none
=============  ===========================================  ====================================
``netcdf``     ``.nc`` / ``.cdf`` through xarray            trapezoid on the grid
``hdf5``       ``.h5`` / ``.hdf5`` through h5py             trapezoid on the grid
``mat``        ``.mat`` v5 (SciPy) and v7.3 (HDF5)          trapezoid on the grid
``store``      a dynobs cache dataset (``meta.json``)       its own
``nek5000``    Nek5000 field files through pymech           the GLL mass matrix
``openfoam``   an OpenFOAM case through foamlib             the cell volumes (field ``V``)
``piv``        OpenPIV text, PIVlab ``.mat``, DaVis         trapezoid on the vector grid
               ``.vc7``/sets through pivpy and lvpyio
=============  ===========================================  ====================================

Writing is atomic (:func:`dynobs.data.open_format.write_zarr`): a failed import leaves
nothing at ``--to``. A file that cannot be imported raises :class:`ImportFailure`, whose
message is one line naming the file, the variable and the problem.
"""

from __future__ import annotations

import glob
import importlib
from collections.abc import Callable
from pathlib import Path

from ..integrity import Record
from ..open_format import write_zarr
from .build import ImportFailure, Source, assemble
from .roles import Roles

#: format -> "module:function" returning a Source, or an xarray Dataset already assembled
READERS: dict[str, str] = {
    "netcdf": "dynobs.data.importers.arrays:read_netcdf",
    "hdf5": "dynobs.data.importers.arrays:read_hdf5",
    "mat": "dynobs.data.importers.arrays:read_mat",
    "nek5000": "dynobs.data.importers.nek:read_nek",
    "openfoam": "dynobs.data.importers.openfoam:read_openfoam",
    "piv": "dynobs.data.importers.piv:read_piv",
}
SUFFIXES = {".nc": "netcdf", ".nc4": "netcdf", ".cdf": "netcdf", ".h5": "hdf5", ".hdf5": "hdf5", ".he5": "hdf5",
            ".mat": "mat", ".vc7": "piv", ".set": "piv", ".txt": "piv", ".vec": "piv", ".nek5000": "nek5000"}


def detect_format(path: Path) -> str:
    """The format of ``path`` from its suffix or contents; raises :class:`ImportFailure` if unknown."""
    path = Path(path)
    if path.is_dir():
        if (path / "meta.json").exists():
            return "store"
        if (path / "system").is_dir() or (path / "constant").is_dir():
            return "openfoam"
        return "piv"
    if any(c in path.name for c in "*?["):
        return detect_format(Path(sorted(glob.glob(str(path)))[0]))
    if path.suffix in SUFFIXES:
        return SUFFIXES[path.suffix]
    if path.suffix[:2] == ".f" and path.suffix[2:].isdigit():
        return "nek5000"
    raise ImportFailure(str(path), "-", f"unknown format (suffix {path.suffix!r}); give --format, one of "
                                        f"{sorted([*READERS, 'store'])}")


def reader(fmt: str) -> Callable:
    try:
        mod, fn = READERS[fmt].split(":")
    except KeyError:
        raise ValueError(f"--format={fmt!r} is not one of {sorted([*READERS, 'store'])}") from None
    return getattr(importlib.import_module(mod), fn)


def import_file(path: Path | str, to: Path | str, roles: Roles | None = None, *, fmt: str | None = None,
                report: Callable[[str], None] = print, overwrite: bool = False) -> Record:
    """Import ``path`` into the open-format dataset ``to``; returns its seal (content id).

    Raises
    ------
    ImportFailure
        The file, the variable and the problem, in one line; nothing is written at ``to``.
    """
    path, to = Path(path), Path(to)
    if not path.exists() and not glob.glob(str(path)):
        raise ImportFailure(str(path), "-", "no such file or directory")
    fmt = fmt or detect_format(path)
    roles = roles or Roles()
    if fmt == "store":
        from ..open_format import export_zarr
        from ..store import load_dataset

        return export_zarr(load_dataset(path), to, provenance={"file": str(path), "importer": "store"},
                           overwrite=overwrite)
    got = reader(fmt)(path, roles) if fmt in ("nek5000", "openfoam", "piv") else reader(fmt)(path)
    if isinstance(got, Source):
        got = assemble(got, roles, report=report)
    return write_zarr(got, to, overwrite=overwrite)


__all__ = ["ImportFailure", "Roles", "Source", "assemble", "detect_format", "import_file", "READERS"]
