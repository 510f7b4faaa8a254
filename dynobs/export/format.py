"""The observer and controller files: one netCDF-4 file each, written and read with xarray.

``observer.nc`` (``format = "dynobs-observer"``, ``format_version = 1``) holds the observer
(4.3) of [1] in POD coordinates and what it needs to be used elsewhere:

===============  ===================================  ===========================================
variable         dimensions                           meaning
===============  ===================================  ===========================================
``A_s``          (mode, mode_in)                      A~_s, the observer's evolution matrix (4.3)
``L``            (mode, sensor)                       L~, the observer gain (4.3)
``C``            (sensor, mode)                       C~ by least squares on the learning section (4.6)
``C_exact``      (sensor, mode), optional             C~_exact, the sensor functional on the modes (4.5)
``A_w``          (mode, mode_in)                      A~_w = A~_s + L~ C~, the flow's evolution matrix (4.8)
``modes``        (mode, component, *grid), optional   the POD modes Phi_i on the dataset's grid (4.2)
``weights``      (component, *grid), with ``modes``   quadrature weights of the energy inner product
``eigenvalues``  (pod_index), with ``modes``          POD eigenvalues lambda_i (all that were computed)
``sensor_x``     (sensor)                             streamwise position of each input sensor
===============  ===================================  ===========================================

Coordinates: ``mode`` and ``mode_in`` = 1..k, ``sensor`` = the sensor names (``"s"``),
``component`` = the field components (``"u", "v"`` or ``"re", "im"``) and one coordinate per
grid dimension, named and ordered as the dataset's :class:`~dynobs.data.SnapshotGrid` gives
them (``("y", "x")`` for the boundary layer, ``("x",)`` for Ginzburg–Landau). Attributes:
``format``, ``format_version``, ``dt`` (sampling interval of s), ``units``, ``solver``,
``config`` (the run's config as YAML), ``config_format``, ``learn_content_id`` and
``test_content_id`` (the datasets', :mod:`dynobs.data.integrity`), ``equation`` and
``convention`` (how the estimate pairs with the samples), ``created``.

``controller.nc`` (``format = "dynobs-controller"``, ``format_version = 1``) holds the observer
with the control term (6.1) and the LQR gain: ``A_s``, ``L`` (mode, sensor), ``B_u``
(mode, actuator), ``K`` (actuator, mode; u = K Y_e with the paper's sign), ``C``,
``C_p`` (downstream, mode; the downstream sensor c_p = C~_p Y by (4.6)), ``A_w``, and the
modes and weights on the control window; attributes as above plus ``objective`` and
``weight`` (the LQR's l).

A snapshot vector is laid out component-major, then the grid in C order, so
``modes.values.reshape(k, -1).T`` is the matrix Phi of (4.2b). ``modes``, ``weights``,
``eigenvalues`` and the component and grid coordinates are left out by runs with
``tracking.observer_modes=false`` (the sweeps: 71 MB per file at k = 90 on the paper grid).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dynobs.data.cache import atomic_path

OBSERVER_FORMAT = "dynobs-observer"
CONTROLLER_FORMAT = "dynobs-controller"
FORMAT_VERSION = 1
OBSERVER_FILE = "observer.nc"
CONTROLLER_FILE = "controller.nc"
ENGINE = "h5netcdf"  #: netCDF-4 through h5py

OBSERVER_EQUATION = ("Y_e(n+1) = A_s Y_e(n) + L s(n)  (Eq. 4.3); A_w = A_s + L C  (Eq. 4.8); "
                     "V_e(n) = Phi Y_e(n)  (Eq. 4.2b)")
CONTROLLER_EQUATION = ("u(n) = K Y_e(n); Y_e(n+1) = A_s Y_e(n) + L s(n) + B_u u(n)  (Eq. 6.1); "
                       "A_w = A_s + L C  (Eq. 4.8)")
CONVENTION = ("Y_e(n) is the estimate of Y(n) from s(n0), ..., s(n-1): the observer has no direct term; "
              "the run starts from Y_e(n0) = 0")


@dataclass(frozen=True)
class Basis:
    """POD modes on a grid, with the weights of the energy inner product.

    Attributes
    ----------
    modes : (n_space, k) ndarray
        Phi, snapshot vectors laid out component-major, then the grid in C order.
    weights : (n_space,) ndarray
    components : tuple of str
    shape : tuple of int
        Spatial shape of one component.
    coords : mapping of str to (n,) ndarray
        One coordinate per grid dimension, in the order of ``shape``.
    eigenvalues : (n,) ndarray or None
    """

    modes: np.ndarray
    weights: np.ndarray
    components: tuple[str, ...]
    shape: tuple[int, ...]
    coords: Mapping[str, np.ndarray]
    eigenvalues: np.ndarray | None = None

    @classmethod
    def from_grid(cls, modes: np.ndarray, weights: np.ndarray, grid: Any,
                  eigenvalues: np.ndarray | None = None) -> Basis:
        """From a :class:`dynobs.data.SnapshotGrid` (``components``, ``shape``, ``coords``)."""
        return cls(np.asarray(modes, float), np.asarray(weights, float), tuple(grid.components),
                   tuple(int(n) for n in grid.shape), {k: np.asarray(v) for k, v in grid.coords.items()},
                   None if eigenvalues is None else np.asarray(eigenvalues, float))

    @property
    def k(self) -> int:
        return int(self.modes.shape[1])

    @property
    def dims(self) -> tuple[str, ...]:
        return tuple(self.coords)


@dataclass(frozen=True)
class Contents:
    """What a file holds: named matrices, the basis, the names and the attributes.

    Attributes
    ----------
    kind : str
        ``OBSERVER_FORMAT`` or ``CONTROLLER_FORMAT``.
    matrices : mapping of str to ndarray
        ``A_s``, ``L``, ``C``, ``A_w`` (and ``C_exact``; ``B_u``, ``K``, ``C_p`` for a controller).
    basis : Basis or None
        None for a file written without the modes.
    dt : float
    names : mapping of str to list of str
        ``sensor`` (the inputs s), and for a controller ``actuator`` and ``downstream``.
    sensor_x : (n_sensor,) ndarray
    attrs : mapping
        Every other attribute (``config``, content ids, ...).
    """

    kind: str
    matrices: Mapping[str, np.ndarray]
    basis: Basis | None
    dt: float
    names: Mapping[str, list[str]]
    sensor_x: np.ndarray
    attrs: Mapping[str, Any] = field(default_factory=dict)


#: variable -> (dimensions with k standing for mode, required) of each format
_MATRIX_DIMS: dict[str, dict[str, tuple[tuple[str, str], bool]]] = {
    OBSERVER_FORMAT: {
        "A_s": (("mode", "mode_in"), True), "L": (("mode", "sensor"), True), "C": (("sensor", "mode"), True),
        "C_exact": (("sensor", "mode"), False), "A_w": (("mode", "mode_in"), True),
    },
    CONTROLLER_FORMAT: {
        "A_s": (("mode", "mode_in"), True), "L": (("mode", "sensor"), True), "B_u": (("mode", "actuator"), True),
        "K": (("actuator", "mode"), True), "C": (("sensor", "mode"), True), "C_p": (("downstream", "mode"), True),
        "A_w": (("mode", "mode_in"), True),
    },
}
_NAME_DIMS = {OBSERVER_FORMAT: ("sensor",), CONTROLLER_FORMAT: ("sensor", "actuator", "downstream")}


def to_xarray(c: Contents):
    """The :class:`xarray.Dataset` of ``c`` (the layout of the module docstring)."""
    import xarray as xr

    b = c.basis
    k = int(np.asarray(c.matrices["A_s"]).shape[0])
    coords: dict[str, Any] = {"mode": np.arange(1, k + 1), "mode_in": np.arange(1, k + 1)}
    coords.update({n: list(v) for n, v in c.names.items()})
    data: dict[str, Any] = {}
    for name, (mdims, required) in _MATRIX_DIMS[c.kind].items():
        if name in c.matrices and c.matrices[name] is not None:
            data[name] = (mdims, np.asarray(c.matrices[name], float))
        elif required:
            raise ValueError(f"{c.kind}: matrix {name!r} is required")
    if b is not None:
        if b.k != k:
            raise ValueError(f"{c.kind}: {b.k} POD modes for an observer of order {k}")
        coords["component"] = list(b.components)
        for name, v in b.coords.items():
            coords[name] = (name, np.asarray(v))
        grid_shape = (len(b.components), *b.shape)
        data["modes"] = (("mode", "component", *b.dims), np.ascontiguousarray(b.modes.T).reshape(k, *grid_shape))
        data["weights"] = (("component", *b.dims), b.weights.reshape(grid_shape))
        if b.eigenvalues is not None:
            data["eigenvalues"] = (("pod_index",), b.eigenvalues)
    data["sensor_x"] = (("sensor",), np.asarray(c.sensor_x, float))
    attrs = {"format": c.kind, "format_version": FORMAT_VERSION, "dt": float(c.dt),
             "equation": OBSERVER_EQUATION if c.kind == OBSERVER_FORMAT else CONTROLLER_EQUATION,
             "convention": CONVENTION, "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    attrs.update({key: _attr(v) for key, v in c.attrs.items()})
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _attr(v: Any) -> Any:
    """An attribute value netCDF can hold (None -> "", bool -> int)."""
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return int(v)
    return v


def warm_up() -> None:
    """Write a one-value file once, so that what :func:`write` imports on its first call is
    imported (the engine; xarray's first Dataset imports dask, when installed, to know its
    arrays, and its writer looks for dask's distributed scheduler): a sweep's worker, which
    forks a process per job, pays this once instead of in every job."""
    import tempfile

    import xarray as xr

    with tempfile.TemporaryDirectory(prefix="dynobs-warm-") as tmp:
        xr.Dataset({"warm": ("i", np.zeros(1))}).to_netcdf(Path(tmp) / "warm.nc", engine=ENGINE)


def write(c: Contents, path: Path | str) -> Path:
    """Write ``c`` to ``path`` atomically (a temporary name beside it, then a rename)."""
    path = Path(path)
    ds = to_xarray(c)
    with atomic_path(path, ".nc") as tmp:
        ds.to_netcdf(tmp, engine=ENGINE)
    return path


def read(path: Path | str, kind: str) -> Contents:
    """Read and check a file of format ``kind``; ``ValueError`` names the file, variable and problem."""
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    try:
        with xr.open_dataset(path, engine=ENGINE) as ds:
            ds = ds.load()
    except (OSError, ValueError) as exc:
        why = str(exc).splitlines()[0] if str(exc) else repr(exc)
        raise ValueError(f"{path}: not a readable netCDF-4 file ({why})") from None
    fmt = ds.attrs.get("format")
    if fmt != kind:
        raise ValueError(f"{path}: attribute 'format' is {fmt!r}, expected {kind!r}")
    version = int(ds.attrs.get("format_version", -1))
    if version != FORMAT_VERSION:
        raise ValueError(f"{path}: attribute 'format_version' is {version}, this dynobs reads {FORMAT_VERSION}")
    if "sensor_x" not in ds:
        raise ValueError(f"{path}: variable 'sensor_x' is missing")
    k = int(ds.sizes.get("mode", 0))
    if k < 1:
        raise ValueError(f"{path}: dimension 'mode' is missing or empty")
    matrices: dict[str, np.ndarray] = {}
    for name, (mdims, required) in _MATRIX_DIMS[kind].items():
        if name not in ds:
            if required:
                raise ValueError(f"{path}: variable {name!r} is missing")
            continue
        var = ds[name]
        if tuple(var.dims) != mdims:
            raise ValueError(f"{path}: variable {name!r} has dimensions {tuple(var.dims)}, expected {mdims}")
        arr = np.asarray(var.values, dtype=float)
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{path}: variable {name!r} holds NaN or Inf")
        matrices[name] = arr
    if matrices["A_s"].shape != (k, k):
        raise ValueError(f"{path}: variable 'A_s' has shape {matrices['A_s'].shape}, expected ({k}, {k})")
    basis = _read_basis(path, ds, k) if "modes" in ds else None
    names = {d: [str(v) for v in ds[d].values] for d in _NAME_DIMS[kind] if d in ds.coords}
    if "dt" not in ds.attrs or not float(ds.attrs["dt"]) > 0:
        raise ValueError(f"{path}: attribute 'dt' is missing or not > 0")
    skip = {"format", "format_version", "dt"}
    attrs = {key: _plain(v) for key, v in ds.attrs.items() if key not in skip}
    attrs["path"] = str(path)
    return Contents(kind, matrices, basis, float(ds.attrs["dt"]), names, np.asarray(ds["sensor_x"].values, float),
                    attrs)


def _read_basis(path: Path, ds, k: int) -> Basis:
    modes = ds["modes"]
    if "weights" not in ds:
        raise ValueError(f"{path}: variable 'weights' is missing (the file has 'modes')")
    if modes.dims[:2] != ("mode", "component"):
        raise ValueError(f"{path}: variable 'modes' has dimensions {modes.dims}, expected ('mode', 'component', *grid)")
    grid_dims = tuple(modes.dims[2:])
    if tuple(ds["weights"].dims) != ("component", *grid_dims):
        raise ValueError(f"{path}: variable 'weights' has dimensions {ds['weights'].dims}, "
                         f"expected {('component', *grid_dims)}")
    phi = np.asarray(modes.values, dtype=float).reshape(k, -1).T
    w = np.asarray(ds["weights"].values, dtype=float).ravel()
    if not (np.all(np.isfinite(phi)) and np.all(np.isfinite(w))):
        raise ValueError(f"{path}: variable 'modes' or 'weights' holds NaN or Inf")
    coords = {d: np.asarray(ds[d].values) for d in grid_dims}
    eig = np.asarray(ds["eigenvalues"].values, float) if "eigenvalues" in ds else None
    return Basis(phi, w, tuple(str(c) for c in ds["component"].values), tuple(modes.shape[2:]), coords, eig)


def _plain(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return v

