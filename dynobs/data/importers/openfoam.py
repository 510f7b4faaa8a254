"""OpenFOAM cases through foamlib: the cell velocities of every time directory, the cell volumes as weights.

``FILE`` is the case directory. Every time directory that holds ``U`` is one snapshot (the
initial ``0`` directory is skipped unless it is the only one with cell values), at the time its
name says. The grid is unstructured (``point``: the cells), at the cell centres ``C`` and
weighted by the cell volumes ``V``: both are written by OpenFOAM's
``postProcess -func writeCellCentres`` and ``-func writeCellVolumes`` into the time
directories (or ``constant/``); a case without them fails with a line saying so. The
components are ``Ux``, ``Uy`` (and ``Uz`` if it varies).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .build import ImportFailure, Source
from .roles import Roles


def _field(case_dir: Path, dirs: list[Path], name: str, what: str) -> np.ndarray:
    from foamlib import FoamFieldFile

    for d in [*dirs, case_dir / "constant"]:
        if (d / name).exists():
            try:
                return np.asarray(FoamFieldFile(d / name).internal_field, float)
            except (ValueError, OSError) as exc:
                raise ImportFailure(str(d / name), name, f"foamlib cannot read it ({exc})") from None
    raise ImportFailure(str(case_dir), name, f"no {what} field {name!r} in the time directories or constant/; "
                                             f"run postProcess -func write{'CellCentres' if name == 'C' else 'CellVolumes'}")


def read_openfoam(path: Path, roles: Roles) -> Source:
    """The case at ``path`` as a :class:`Source` (``Ux``, ``Uy``[, ``Uz``], ``x``, ``y``, ``z``, ``V``, ``time``)."""
    from foamlib import FoamFieldFile

    case = Path(path)
    dirs = []
    for d in case.iterdir():
        try:
            t = float(d.name)
        except ValueError:
            continue
        if d.is_dir() and (d / "U").exists():
            dirs.append((t, d))
    dirs.sort()
    if len(dirs) > 1 and dirs[0][0] == 0.0:
        dirs = dirs[1:]  # the initial condition, usually uniform
    if not dirs:
        raise ImportFailure(str(case), "U", "no time directory holds a velocity field U")
    snaps = []
    for t, d in dirs:
        try:
            U = np.asarray(FoamFieldFile(d / "U").internal_field, float)
        except (ValueError, OSError) as exc:
            raise ImportFailure(str(d / "U"), "U", f"foamlib cannot read it ({exc})") from None
        if U.ndim != 2 or U.shape[1] != 3:
            raise ImportFailure(str(d / "U"), "U", f"internal field of shape {U.shape}, expected (n_cells, 3) "
                                                   "(a uniform field has no cell values)")
        snaps.append(U)
    shapes = {u.shape for u in snaps}
    if len(shapes) > 1:
        raise ImportFailure(str(case), "U", f"the time directories hold different cell counts {sorted(shapes)}")
    U = np.stack(snaps)  # (n_time, n_cells, 3)
    tdirs = [d for _, d in dirs]
    C = _field(case, tdirs, "C", "cell-centre")
    V = _field(case, tdirs, "V", "cell-volume")
    if C.shape != (U.shape[1], 3) or V.shape != (U.shape[1],):
        raise ImportFailure(str(case), "C,V", f"cell centres {C.shape} / volumes {V.shape} for {U.shape[1]} cells")
    names = ["Ux", "Uy", "Uz"]
    arrays = {n: U[:, :, i] for i, n in enumerate(names)}
    arrays.update({"x": C[:, 0], "y": C[:, 1], "z": C[:, 2], "V": V, "time": np.array([t for t, _ in dirs])})
    if not roles.components:
        roles.components = names if np.ptp(U[:, :, 2]) > 0 else names[:2]
    if not roles.grid:
        roles.grid = {"x": "x", "y": "y"} if np.ptp(C[:, 2]) == 0 else {"x": "x", "y": "y", "z": "z"}
    roles.weights = roles.weights or "V"
    if roles.time is None and roles.dt is None:
        roles.time = "time"
    dims = {**{n: ("time", "point") for n in names}, "time": ("time",)}
    return Source(str(case), "openfoam", arrays, dims, {"times": [str(d) for d in tdirs]})
