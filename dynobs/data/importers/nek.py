"""Nek5000 field files (``case0.f00001`` ...) through pymech, with the GLL mass matrix as weights.

``FILE`` is one field file: every sibling of the same series (``case0.f?????``) is read, in
order, each one snapshot at the time written in its header. The grid is unstructured
(``point``: every GLL point of every element, the element-interface points once per element),
with coordinates ``x``, ``y`` (and ``z`` in 3-D) from the file's mesh (the first file must
hold it) and the weights of each element's GLL quadrature times its Jacobian (the diagonal
mass matrix B of Nek5000), so sum(B f) integrates f over the domain exactly for polynomials
of the element degree. The components are ``u``, ``v`` (, ``w``).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from .build import ImportFailure, Source
from .roles import Roles
from .weights import gll_element_weights


def series(path: Path) -> list[Path]:
    """The field files of the series ``path`` belongs to, in order."""
    m = re.match(r"^(.*\.f)(\d+)$", path.name)
    if not m:
        return [path]
    return sorted(p for p in path.parent.glob(m.group(1) + "*") if re.fullmatch(r"\d+", p.name[len(m.group(1)):]))


def read_nek(path: Path, roles: Roles) -> Source:
    """A Nek5000 field-file series as a :class:`Source` (``u``, ``v``[, ``w``], ``x``, ``y``[, ``z``], ``B``, ``time``)."""
    import pymech

    files = series(Path(path))
    comps, times, pos, B = [], [], None, None
    for f in files:
        try:
            h = pymech.readnek(str(f))
        except (OSError, ValueError, IndexError) as exc:
            raise ImportFailure(str(f), "-", f"pymech cannot read it as a Nek5000 field file ({exc})") from None
        if h is None or not hasattr(h, "elem"):
            raise ImportFailure(str(f), "-", "pymech cannot read it as a Nek5000 field file")
        dim = int(h.ndim)
        if pos is None:
            if h.var[0] < dim:
                raise ImportFailure(str(f), "mesh", "the first file of the series holds no mesh coordinates")
            pos = np.stack([np.asarray(e.pos[:dim]) for e in h.elem])  # (nel, dim, lz, ly, lx)
            geo = pos[:, :, 0] if dim == 2 else pos  # 2-D: lz = 1
            B = np.stack([gll_element_weights(g) for g in geo])
        if h.var[1] < dim:
            raise ImportFailure(str(f), "velocity", "the file holds no velocity field")
        comps.append(np.stack([np.asarray(e.vel[:dim]) for e in h.elem]).transpose(1, 0, 2, 3, 4)
                     .reshape(dim, -1))
        times.append(float(h.time))
    names = ["u", "v", "w"][:dim]
    vel = np.stack(comps, axis=0)  # (n_time, dim, n_point)
    arrays = {n: vel[:, i] for i, n in enumerate(names)}
    arrays.update({c: pos[:, i].reshape(-1) for i, c in enumerate("xyz"[:dim])})
    arrays["B"] = B.reshape(-1)
    arrays["time"] = np.array(times)
    if not roles.components:
        roles.components = names
    if not roles.grid:
        roles.grid = {c: c for c in "xyz"[:dim]}
    roles.weights = roles.weights or "B"
    if roles.time is None and roles.dt is None:
        roles.time = "time"
    dims = {**{n: ("time", "point") for n in names}, "time": ("time",)}
    return Source(str(path), "nek5000", arrays, dims, {"files": [str(f) for f in files]})
