"""``python -m dynobs.data check DATASET``: what would make a run on a dataset fail or lie.

One line per problem, each naming the dataset and the variable: a damaged or unsealed
dataset, non-uniform sampling, gaps in the time axis, NaN or Inf in signals or snapshots,
shapes that disagree, missing or non-positive weights, masked points, a sensor outside the
grid, and a learning record shorter than the convective delay of its sensor (the time a
perturbation seen at the input sensor takes to leave the snapshot window, at the group
velocity ``--velocity``; without it, the delay is not checked).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .integrity import DamagedEntry
from .open_format import BULK, grid_dims, open_xarray, sensor_names


def check_dataset(path: Path | str, *, velocity: float | None = None, full: bool = True) -> list[str]:
    """Problems of an open-format dataset, one line each (empty: nothing found).

    Parameters
    ----------
    path : path
        ``NAME.zarr``.
    velocity : float, optional
        Convective (group) velocity of the flow, for the record-length check.
    full : bool
        Hash the snapshot chunks too (checks the whole content id).
    """
    path = Path(path)
    out: list[str] = []
    try:
        xds, rec = open_xarray(path, full=full)
    except DamagedEntry as exc:
        return [f"{path}: {exc.file}: {exc.reason}"]
    except (ValueError, OSError, KeyError) as exc:
        return [f"{path}: -: not an open-format dataset ({exc})"]
    for var in ("snapshots", "weights", "signals", "time"):
        if var not in xds.variables:
            out.append(f"{path}: {var}: missing")
    if out:
        return out
    try:
        dims = grid_dims(xds)
    except ValueError as exc:
        return [f"{path}: weights: {exc}"]
    want = ("time", "component", *dims)
    if tuple(xds[BULK].dims) != want:
        out.append(f"{path}: snapshots: dims {xds[BULK].dims}, expected {want}")
    if tuple(xds["signals"].dims) != ("sensor", "time"):
        out.append(f"{path}: signals: dims {xds['signals'].dims}, expected ('sensor', 'time')")
    t = np.asarray(xds["time"].values, float)
    dt = float(xds.attrs.get("dt", math.nan))
    if not (math.isfinite(dt) and dt > 0):
        out.append(f"{path}: dt: attribute {dt}, expected a positive sampling interval")
    elif t.size > 1:
        d = np.diff(t)
        if not np.all(np.isfinite(t)):
            out.append(f"{path}: time: {int((~np.isfinite(t)).sum())} NaN/Inf instants")
        elif (d <= 0).any():
            out.append(f"{path}: time: not increasing at {int((d <= 0).sum())} samples")
        else:
            gaps = np.flatnonzero(d > 1.5 * dt)
            if gaps.size:
                out.append(f"{path}: time: {gaps.size} gaps (first at t={t[gaps[0]]:g}, {d[gaps[0]] / dt:.3g} dt)")
            bad = np.abs(d - dt) > 1e-6 * dt
            if bad.sum() > gaps.size:
                out.append(f"{path}: time: non-uniform sampling (spacing {d.min():g}..{d.max():g}, dt={dt:g})")
    w = np.asarray(xds["weights"].values, float)
    if not np.all(np.isfinite(w)):
        out.append(f"{path}: weights: NaN or Inf")
    elif (w < 0).any():
        out.append(f"{path}: weights: {int((w < 0).sum())} negative")
    elif not (w > 0).any():
        out.append(f"{path}: weights: all zero (missing weights)")
    if "masked" in xds:
        n = int(np.asarray(xds["masked"].values).sum())
        if n:
            out.append(f"{path}: masked: {n} of {w.size} points held NaN (zero weight, stored as 0)")
    sig = np.asarray(xds["signals"].values, float)
    names = sensor_names(xds)
    for name, s in zip(names, sig):
        if not np.all(np.isfinite(s)):
            out.append(f"{path}: signals[{name}]: {int((~np.isfinite(s)).sum())} NaN/Inf samples")
        elif np.std(s) == 0:
            out.append(f"{path}: signals[{name}]: constant (a dead sensor?)")
    if rec is not None and not rec.info.get("snapshots_finite", True):
        out.append(f"{path}: snapshots: NaN or Inf (re-import: masked vectors become zero-weight points)")
    inp = xds.attrs.get("input_sensor")
    if inp not in names:
        out.append(f"{path}: input_sensor: {inp!r} is not one of the sensors {names}")
    if "x" in xds.coords and "sensor_x" in xds:
        x = np.asarray(xds["x"].values, float)
        if velocity and inp in names and math.isfinite(dt):
            xs = float(np.asarray(xds["sensor_x"].values, float)[names.index(inp)])
            if math.isfinite(xs):
                delay = (x.max() - xs) / velocity
                if (t.size - 1) * dt < delay:
                    out.append(f"{path}: time: the record ({(t.size - 1) * dt:g}) is shorter than the convective "
                               f"delay of sensor {inp} to the end of the window ({delay:g} at velocity {velocity:g})")
            else:
                out.append(f"{path}: sensor_x[{inp}]: unknown position: the convective delay is not checked")
    return out
