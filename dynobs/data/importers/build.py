"""From the arrays of a file and their roles to an open-format dataset.

Every importer hands a :class:`Source` (names -> arrays, with their dimension names when the
format has them) and the :class:`~dynobs.data.importers.roles.Roles` to :func:`assemble`,
which finds the time axis, orders the grid as ``(z, y, x)`` (or keeps it unstructured as
``point``), makes the weights when the file has none (trapezoid on rectilinear grids,
non-uniform ones included), gives zero weight to points that hold NaN (masked PIV vectors;
stored as 0, reported, never interpolated), turns probes of the fields into sensor signals
and sensor functionals, and returns the xarray ``Dataset`` that
:func:`dynobs.data.open_format.write_zarr` writes.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import xarray as xr

from .roles import Roles, Sensor
from .weights import trapezoid, trapezoid_1d

SPATIAL = ("z", "y", "x")


class ImportFailure(ValueError):
    """A file that cannot be imported: the message is one line naming the file, the variable and the problem."""

    def __init__(self, file: str, var: str, problem: str) -> None:
        self.file, self.var, self.problem = file, var, problem
        super().__init__(f"{file}: {var}: {problem}")


@dataclass
class Source:
    """What an importer read: arrays by name, with dimension names where the format has them.

    ``arrays`` maps a name to an array or to a zero-argument callable that reads it (lazy).
    """

    file: str
    fmt: str
    arrays: dict[str, Any]
    dims: dict[str, tuple[str, ...]] = field(default_factory=dict)
    attrs: dict[str, Any] = field(default_factory=dict)

    def get(self, name: str) -> np.ndarray:
        if name not in self.arrays:
            close = sorted(self.arrays)[:20]
            raise ImportFailure(self.file, name, f"no such variable (the file holds {close})")
        a = self.arrays[name]
        try:
            a = a() if callable(a) else a
            a = np.asarray(a)
        except (OSError, ValueError, TypeError, KeyError) as exc:
            raise ImportFailure(self.file, name, f"cannot be read ({exc})") from None
        if a.dtype.kind not in "biuf":
            raise ImportFailure(self.file, name, f"holds {a.dtype} values, not real numbers")
        return a


def _vector(src: Source, name: str, what: str) -> np.ndarray:
    a = src.get(name)
    if sum(n > 1 for n in a.shape) > 1:
        raise ImportFailure(src.file, name, f"is the {what} but has shape {a.shape}, expected a vector")
    return a.ravel().astype(float)


def _time_axis(src: Source, roles: Roles, name: str, shape: tuple[int, ...], n_time: int | None) -> int:
    if roles.time_axis is not None:
        return roles.time_axis % len(shape)
    tdims = src.dims.get(roles.time) if roles.time else None
    cdims = src.dims.get(name)
    if tdims and cdims and tdims[0] in cdims:
        return cdims.index(tdims[0])
    if n_time is None:
        raise ImportFailure(src.file, name, "the time axis cannot be found without a time variable: give "
                                            "time_axis (the position of time in the array) or --time")
    axes = [i for i, n in enumerate(shape) if n == n_time]
    if len(axes) != 1:
        raise ImportFailure(src.file, name, f"shape {shape}: {'no' if not axes else 'several'} axis of the time "
                                            f"length {n_time}; give time_axis")
    return axes[0]


def _grid_roles(roles: Roles) -> dict[str, str]:
    """dim (x, y, z) -> coordinate variable."""
    g = roles.grid
    if isinstance(g, dict):
        return {str(k): str(v) for k, v in g.items()}
    out = {}
    for v in g:
        d = str(v).lower().split("/")[-1][:1]
        if d not in SPATIAL or d in out:
            raise ValueError(f"grid: cannot tell which axis the coordinate {v!r} is; give grid as a mapping "
                             "{x: NAME, y: NAME}")
        out[d] = str(v)
    return out


def _coords(src: Source, roles: Roles, space_shape: tuple[int, ...]) -> tuple[tuple[str, ...], dict, list[int]]:
    """(grid dims, coords, permutation of the spatial axes into the dims' order)."""
    gmap = _grid_roles(roles)
    if not gmap:
        raise ImportFailure(src.file, ",".join(roles.components), "no grid coordinates given (grid: [y, x])")
    raw = {d: src.get(v).astype(float) for d, v in gmap.items()}
    if len(space_shape) == 1 and all(c.size == space_shape[0] for c in raw.values()) and len(raw) > 1:
        return ("point",), {d: c.ravel() for d, c in raw.items()}, [0]
    axis_of: dict[str, int] = {}
    coords: dict[str, np.ndarray] = {}
    for d, c in raw.items():
        if sum(n > 1 for n in c.shape) > 1:  # a meshgrid-like coordinate of the snapshots' spatial shape
            if c.shape != space_shape:
                raise ImportFailure(src.file, gmap[d], f"a {c.shape} coordinate for snapshots of spatial shape "
                                                       f"{space_shape}")
            varying = [a for a in range(c.ndim) if np.ptp(c, axis=a).max() > 0]
            if len(varying) != 1:
                raise ImportFailure(src.file, gmap[d], f"a {c.shape} coordinate that is not rectilinear "
                                                       "(it varies along several axes); give 1-D coordinates")
            axis_of[d] = varying[0]
            coords[d] = np.moveaxis(c, varying[0], 0).reshape(c.shape[varying[0]], -1)[:, 0].copy()
        else:
            coords[d] = c.ravel()
    free = [a for a in range(len(space_shape)) if a not in axis_of.values()]
    for d in [d for d in SPATIAL if d in coords and d not in axis_of]:
        match = [a for a in free if space_shape[a] == coords[d].size]
        if not match:
            raise ImportFailure(src.file, gmap[d], f"{coords[d].size} values, but no axis of the snapshots "
                                                   f"{space_shape} has that length")
        axis_of[d] = match[0]
        free.remove(match[0])
    if free or len(axis_of) != len(space_shape):
        raise ImportFailure(src.file, ",".join(roles.components), f"spatial shape {space_shape} but "
                                                                  f"coordinates for {sorted(axis_of)} only")
    dims = tuple(d for d in SPATIAL if d in axis_of)
    return dims, {d: coords[d] for d in dims}, [axis_of[d] for d in dims]


def _probe(src: Source, name: str, spec: Sensor, comps: list[str], dims: tuple[str, ...], coords: dict,
           shape: tuple[int, ...]) -> np.ndarray:
    """The probe as a functional on a snapshot, shape (n_comp, *grid)."""
    p = dict(spec.probe or {})
    comp = p.pop("component", None)
    if comp not in comps:
        raise ImportFailure(src.file, f"sensors.{name}", f"probe component {comp!r} is not one of {comps}")
    op = np.zeros(shape)
    if dims == ("point",):
        at = p.get("at") or p
        d2 = sum((coords[d] - float(v)) ** 2 for d, v in at.items() if d in coords)
        op[comps.index(comp)].flat[int(np.argmin(d2))] = 1.0
        return op
    at = p.pop("at", None)
    sel: list[Any] = []
    wts: list[np.ndarray] = []
    spec_axes = at if at is not None else p
    unknown = set(spec_axes) - set(dims)
    if unknown:
        raise ImportFailure(src.file, f"sensors.{name}", f"probe axes {sorted(unknown)} not in the grid {dims}")
    for d in dims:
        c = coords[d]
        v = spec_axes.get(d)
        if v is None and at is None:
            raise ImportFailure(src.file, f"sensors.{name}", f"a line probe needs a value or a range for {d}")
        if isinstance(v, (list, tuple)):
            idx = np.flatnonzero((c >= min(v)) & (c <= max(v)))
            if idx.size == 0:
                raise ImportFailure(src.file, f"sensors.{name}", f"no grid point with {v[0]} <= {d} <= {v[1]}")
            w = trapezoid_1d(c[idx]) if idx.size > 1 else np.ones(1)
            sel.append(idx)
            wts.append(w / w.sum())
        else:
            sel.append(np.array([int(np.argmin(np.abs(c - float(v or 0))))]))
            wts.append(np.ones(1))
    block = np.ones(())
    for w in wts:
        block = np.multiply.outer(block, w)
    op[(comps.index(comp), *np.ix_(*sel))] = block
    return op


def assemble(src: Source, roles: Roles, *, report: Callable[[str], None] = print) -> xr.Dataset:
    """The open-format dataset of ``src`` under ``roles`` (snapshots in memory as float32).

    Raises
    ------
    ImportFailure
        One line naming the file, the variable and the problem.
    """
    f = src.file
    try:
        roles.check(f)
    except ValueError as exc:
        raise ImportFailure(f, "mapping", str(exc)) from None
    t = _vector(src, roles.time, "time axis") if roles.time else None
    n_time = None if t is None else t.size
    comps = list(roles.components)
    blocks = []
    for c in comps:
        a = src.get(c)
        ax = _time_axis(src, roles, c, a.shape, n_time)
        a = np.moveaxis(a, ax, 0)
        if n_time is None:
            n_time = a.shape[0]
        if a.shape[0] != n_time:
            raise ImportFailure(f, c, f"{a.shape[0]} samples in time, the time axis has {n_time}")
        if blocks and a.shape != blocks[0].shape:
            raise ImportFailure(f, c, f"shape {a.shape} differs from {comps[0]}'s {blocks[0].shape}")
        blocks.append(a)
    space_shape = blocks[0].shape[1:]
    try:
        dims, coords, perm = _coords(src, roles, space_shape)
    except ImportFailure:
        raise
    except ValueError as exc:
        raise ImportFailure(f, "grid", str(exc)) from None
    snaps = np.stack([np.transpose(b, (0, *(p + 1 for p in perm))) for b in blocks], axis=1).astype(np.float32)
    del blocks
    shape = snaps.shape[1:]
    if np.isinf(snaps).any():
        raise ImportFailure(f, ",".join(comps), "holds Inf values")
    if t is None:
        t = float(roles.dt) * np.arange(n_time)
    dt = float(roles.dt) if roles.dt else float(np.median(np.diff(t)))
    if roles.weights:
        w = src.get(roles.weights).astype(float)
        try:
            w = np.broadcast_to(np.transpose(w.reshape(space_shape), perm) if w.size == np.prod(space_shape)
                                else w.reshape(shape), shape).copy()
        except ValueError:
            raise ImportFailure(f, roles.weights, f"weights of shape {w.shape}, expected {space_shape} or "
                                                  f"{(len(comps), *space_shape)}") from None
        if not np.all(np.isfinite(w)) or (w < 0).any():
            raise ImportFailure(f, roles.weights, "weights must be finite and >= 0")
    elif dims == ("point",):
        raise ImportFailure(f, "weights", "an unstructured grid needs its quadrature weights (cell volumes, "
                                          "mass matrix): give weights: NAME")
    else:
        try:
            w = np.broadcast_to(trapezoid([coords[d] for d in dims]), shape).copy()
        except ValueError as exc:
            raise ImportFailure(f, "grid", str(exc)) from None
    nan = np.isnan(snaps)
    masked = nan.any(axis=0)
    if masked.any():
        n_m, n_all = int(masked.sum()), masked.size
        report(f"{f}: {','.join(comps)}: {n_m} of {n_all} points hold NaN in {int(nan.any(axis=tuple(range(1, nan.ndim))).sum())} "
               f"snapshots (masked vectors): given zero weight and stored as 0, not interpolated")
        snaps[:, masked] = 0.0
        w[masked] = 0.0
    del nan
    names, sigs, xs, kinds, ops = [], [], [], [], {}
    for name, spec in roles.sensors.items():
        if spec.var is not None:
            sig = _vector(src, spec.var, f"signal of sensor {name}")
            if sig.size != n_time:
                raise ImportFailure(f, spec.var, f"sensor {name}: {sig.size} samples, the snapshots have {n_time}")
            if not np.all(np.isfinite(sig)):
                raise ImportFailure(f, spec.var, f"sensor {name}: {int((~np.isfinite(sig)).sum())} NaN/Inf samples")
        else:
            op = _probe(src, name, spec, comps, dims, coords, shape)
            if (op != 0)[masked].any():
                raise ImportFailure(f, f"sensors.{name}", "the probe touches masked (NaN) points; move it")
            ops[name] = op
            sig = np.einsum("tk,k->t", snaps.reshape(n_time, -1), op.ravel().astype(np.float32),
                            dtype=np.float64)
        names.append(name)
        sigs.append(sig)
        x = spec.x
        if x is None and spec.probe is not None:
            at = spec.probe.get("at") or spec.probe
            x = at.get("x") if not isinstance(at.get("x"), list) else None
        xs.append(np.nan if x is None else float(x))
        kinds.append(spec.kind or ("probe" if spec.probe else "signal"))
    if not names:
        raise ImportFailure(f, "sensors", "no sensor given: a signal of the file (--sensor NAME=VAR) or a probe "
                                          "of the fields (--probe NAME=COMP@x=..,y=..)")
    data: dict[str, Any] = {"weights": (("component", *dims), w),
                            "signals": (("sensor", "time"), np.stack(sigs))}
    if masked.any():
        data["masked"] = (("component", *dims), masked)
    cds: dict[str, Any] = {"time": ("time", t), "component": ("component", np.array(comps, dtype=object)),
                           "sensor": ("sensor", np.array(names, dtype=object)),
                           "sensor_x": ("sensor", np.array(xs)),
                           "sensor_kind": ("sensor", np.array(kinds, dtype=object))}
    for d, c in coords.items():
        cds[d] = ("point" if dims == ("point",) else d, c)
    if ops:
        cds["sensor_op"] = ("sensor_op", np.array(list(ops), dtype=object))
        data["sensor_ops"] = (("sensor_op", "component", *dims), np.stack(list(ops.values())))
    if roles.actuator:
        u = _vector(src, roles.actuator, "actuator signal")
        if u.size != n_time:
            raise ImportFailure(f, roles.actuator, f"actuator: {u.size} samples, the snapshots have {n_time}")
        data["actuator"] = (("time",), u)
    data["snapshots"] = (("time", "component", *dims), snaps)
    attrs = {"dt": dt, "input_sensor": roles.input_sensor or names[0],
             "units": json.dumps(roles.units or src.attrs.get("units", "")),
             "provenance": json.dumps({"file": f, "importer": src.fmt, "roles": dataclasses.asdict(roles),
                                       **{k: v for k, v in src.attrs.items() if k != "units"}},
                                      sort_keys=True, default=str)}
    if roles.downstream_sensor:
        if roles.downstream_sensor not in names:
            raise ImportFailure(f, "downstream_sensor", f"{roles.downstream_sensor!r} is not one of {names}")
        attrs["downstream_sensor"] = roles.downstream_sensor
    return xr.Dataset(data, coords=cds, attrs=attrs)
