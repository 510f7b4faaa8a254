"""PIV vector fields: OpenPIV text, PIVlab ``.mat`` and LaVision DaVis (``.vc7``), one file a frame.

DaVis frames (and other formats pivpy knows) are read with pivpy (``pivpy.io.read_piv``;
DaVis through LaVision's lvpyio); OpenPIV text frames and PIVlab's MATLAB export
(``u_original``/``v_original`` cell arrays with ``typevector``) directly, with NumPy and SciPy
(pivpy's readers would turn their NaN and flags into zeros). ``FILE`` is one frame, a directory or a glob pattern; the frames are taken in
name order, sampled every ``dt`` (``--dt``; PIV files carry no common time axis). A vector
flagged invalid (pivpy's ``chc = 0``, DaVis's mask or disabled flag, PIVlab's
``typevector = 0``, or NaN) becomes NaN, so that :func:`~dynobs.data.importers.build.assemble`
gives its grid point zero weight and reports it: nothing is interpolated. The components
are ``u`` and ``v``, the grid ``(y, x)`` from the vector positions.
"""

from __future__ import annotations

import glob
from pathlib import Path

import numpy as np

from .build import ImportFailure, Source
from .roles import Roles

PIV_SUFFIXES = (".vc7", ".txt", ".vec", ".mat")


def _frames(path: Path) -> list[Path]:
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.suffix.lower() in PIV_SUFFIXES)
    elif any(c in str(path) for c in "*?["):
        files = sorted(Path(p) for p in glob.glob(str(path)))
    else:
        files = [path]
    if not files:
        raise ImportFailure(str(path), "-", f"no PIV frames ({', '.join(PIV_SUFFIXES)}) found")
    return files


def _pivlab_v5(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """(x, y, u (ny, nx, n), v) of a PIVlab export (cell arrays), or None if the file is not one."""
    import scipy.io

    try:
        m = scipy.io.loadmat(path, squeeze_me=False)
    except (ValueError, OSError, NotImplementedError):
        return None
    key = "u_filtered" if "u_filtered" in m else "u_original"
    if key not in m or "x" not in m:
        return None
    cells = lambda name: [np.asarray(c, float) for c in m[name].flat]
    u = np.stack(cells(key), axis=-1)
    v = np.stack(cells(key.replace("u_", "v_")), axis=-1)
    if "typevector_original" in m or "typevector_filtered" in m:
        tv = np.stack(cells("typevector_filtered" if "typevector_filtered" in m else "typevector_original"), -1)
        u[tv == 0] = np.nan
        v[tv == 0] = np.nan
    x2, y2 = cells("x")[0], cells("y")[0]
    return x2[0, :], y2[:, 0], u, v


def _openpiv_txt(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, u, v, invalid) of an OpenPIV text frame: columns x y u v [flags [mask]].

    OpenPIV's ``tools.save`` writes ``flags`` = 1 for a vector replaced after validation and
    ``mask`` = 1 inside the mask: both are invalid here, as are NaN (pivpy's reader would turn
    NaN into 0 and read the flags as a validity flag, hence this reader).
    """
    try:
        a = np.loadtxt(path, comments="#", ndmin=2)
    except ValueError as exc:
        raise ImportFailure(str(path), "-", f"not an OpenPIV text frame ({exc})") from None
    if a.shape[1] < 4:
        raise ImportFailure(str(path), "-", f"{a.shape[1]} columns, an OpenPIV frame has x y u v [flags mask]")
    xs, ix = np.unique(a[:, 0], return_inverse=True)
    ys, iy = np.unique(a[:, 1], return_inverse=True)
    if xs.size * ys.size != a.shape[0]:
        raise ImportFailure(str(path), "x,y", f"{a.shape[0]} vectors do not fill a {ys.size} x {xs.size} grid")
    u, v = np.full((ys.size, xs.size), np.nan), np.full((ys.size, xs.size), np.nan)
    u[iy, ix], v[iy, ix] = a[:, 2], a[:, 3]
    bad = np.zeros_like(u, bool)
    for col in (4, 5):
        if a.shape[1] > col:
            bad[iy, ix] |= a[:, col] != 0
    return xs, ys, u, v, bad


def read_piv(path: Path, roles: Roles) -> Source:
    """The frames at ``path`` as a :class:`Source` with ``u``, ``v`` (y, x, time), ``x``, ``y``."""
    path = Path(path)
    default_roles(roles)
    files = _frames(path)
    if len(files) == 1 and files[0].suffix.lower() == ".mat":
        got = _pivlab_v5(files[0])
        if got is not None:
            x, y, u, v = got
            return _source(str(path), "piv-pivlab", x, y, u, v)
    import pivpy.io as pio

    us, vs, x, y = [], [], None, None
    for f in files:
        if f.suffix.lower() == ".txt":
            xf, yf, uf, vf, bad = _openpiv_txt(f)
        else:
            try:
                d = pio.read_piv(f)
                d = (d.isel(t=0) if "t" in d.dims else d).transpose("y", "x")
            except (ValueError, OSError, KeyError, ImportError) as exc:
                raise ImportFailure(str(f), "-", f"pivpy cannot read it as a PIV frame ({exc})") from None
            bad = np.asarray(d["chc"].values == 0) if "chc" in d else np.zeros(d["u"].shape, bool)
            uf, vf = np.asarray(d["u"].values, float), np.asarray(d["v"].values, float)
            xf, yf = np.asarray(d["x"].values, float), np.asarray(d["y"].values, float)
        for a, out in ((uf, us), (vf, vs)):
            a = a.reshape(bad.shape).copy()
            a[bad] = np.nan
            out.append(a[..., None])
        if x is None:
            x, y = xf, yf
        elif xf.shape != x.shape or yf.shape != y.shape or not (np.allclose(xf, x) and np.allclose(yf, y)):
            raise ImportFailure(str(f), "x,y", "the vector grid differs from the first frame's")
    fmt = "piv-" + ("davis" if files[0].suffix.lower() == ".vc7" else "openpiv")
    return _source(str(path), fmt, x, y, np.concatenate(us, axis=-1), np.concatenate(vs, axis=-1),
                   files=[str(f) for f in files])


def _source(file: str, fmt: str, x, y, u, v, files=None) -> Source:
    arrays = {"u": u, "v": v, "x": np.asarray(x, float), "y": np.asarray(y, float)}
    dims = {"u": ("y", "x", "frame"), "v": ("y", "x", "frame"), "x": ("x",), "y": ("y",)}
    return Source(file, fmt, arrays, dims, {"frames": files or [file]})


def default_roles(roles: Roles) -> Roles:
    """PIV defaults: components u, v on the grid (y, x), time the last axis."""
    if not roles.components:
        roles.components = ["u", "v"]
    if not roles.grid:
        roles.grid = {"y": "y", "x": "x"}
    if roles.time_axis is None and roles.time is None:
        roles.time_axis = -1
    return roles
