"""A dataset from a file as the flow (``solver=file``): snapshots and sensor signals, nothing else.

The observer of [1] needs only snapshots and wall signals (§1, §7), so a recorded flow (a
DNS written by another code, a PIV campaign with wall sensors) takes the place of the
built-in solvers once it is in the open dataset format (:mod:`dynobs.data.open_format`;
``python -m dynobs.data import FILE --to DATASET.zarr``)::

    python -m dynobs.run source=file source.path=DATASET.zarr source.sensor=NAME source.cp=NAME2

(``source=file source.KEY=...`` is ``solver=file solver.KEY=...``: ``conf/source/file.yaml``
composes this source and reads every ``solver.*`` key from ``source.*``.)

Learning and testing come from two datasets (``solver.path`` and ``solver.path_test``) or
from two parts of one record: the learning run from its start, the testing run from the
instant ``solver.split``. Each part's time axis starts at 0 (the plan counts samples from
the start of each run), and the run lengths are ``data.learn_duration`` and
``data.test_duration`` as for a simulation; a part shorter than asked fails before any
work, naming the key.

A file is a source that is read, not simulated (:data:`capabilities` is ``{"load"}``,
:mod:`dynobs.sources.base`): no noise responses (so no Wiener oracle and no
``solver.sensor_noise``, which is relative to the flow's stationary var(s)), no exact
system, no actuator response, no full state; a task that needs one fails before any
work, naming the capability and (:func:`why_missing`) what the file lacks. A file may hold
an actuator signal (capability ``actuator_signal``: :func:`capabilities_of` says so), but
not the flow's response to the actuator, which the control task closes its loop with: on
such a file the control task designs the controller (6.1) and its LQR and validates the
model on the testing record, without a closed loop (:mod:`dynobs.tasks.control_record`).
The comparison task runs the estimators
that need only data (the identified observer, LSE from any sensors of the file:
``experiment=compare_file``); the Galerkin-Kalman observer and the true system's Kalman
filter are refused, naming the capability.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..checks import require_finite
from ..data import Dataset

def _fmt():
    """:mod:`dynobs.data.open_format`, imported when a file is read: it imports xarray and zarr
    (about a second), which a run of another source, or the registration of this source's
    schema, must not wait for."""
    from ..data import open_format

    return open_format


#: what a file provides (:mod:`dynobs.sources.base`): its datasets are read, nothing else
capabilities: frozenset[str] = frozenset({"load"})
#: not the flow of [1]: no published numbers to compare with
paper_flow = False


@dataclass
class Config:
    """``solver.*`` of ``solver=file``: which dataset, which sensors, how learning and testing split."""

    name: str = "file"
    path: str = ""  #: the open-format dataset (``NAME.zarr``) of the learning run (and testing, with split)
    path_test: str = ""  #: a second dataset for the testing run ("" : split the first with ``split``)
    sensor: str = ""  #: the input sensor s ("" : the file's ``input_sensor`` attribute)
    cp: str = ""  #: the downstream sensor ("" : the file's ``downstream_sensor`` attribute)
    dt: float = 0.0  #: sampling interval; 0 takes the file's, any other value must equal it
    split: float = -1.0  #: instant of the record where the testing part starts (-1: use path_test)
    sensor_noise: float = 0.0  #: must stay 0: G / var(s) needs the flow's noise response
    sensor_noise_seed: int = 0  #: unused (kept so every source has the key)


def _open(path: str, key: str):
    if not str(path).strip():
        raise ValueError(f"solver.{key} is empty: give the open-format dataset, e.g. solver.{key}=DATASET.zarr "
                         "(python -m dynobs.data import FILE --to DATASET.zarr makes one)")
    p = Path(path)
    if not p.is_dir():
        raise ValueError(f"solver.{key}={path!r} does not exist (expected a DATASET.zarr directory)")
    try:
        xds, _ = _fmt().open_xarray(p, check=False)
    except (ValueError, OSError, KeyError) as exc:
        raise ValueError(f"solver.{key}={path!r} is not an open-format dataset: {exc}") from None
    return xds


def validate(cfg: Config) -> None:
    """Check the config against the file(s); fill ``cfg.dt`` from the file when it is 0.

    Raises ``ValueError`` naming the ``solver.*`` key: a missing file, a sensor it does not
    hold, a ``dt`` other than the file's, a split outside the record, sensor noise asked for.
    """
    require_finite(cfg, "solver")
    files = [("path", cfg.path)] + ([("path_test", cfg.path_test)] if cfg.path_test else [])
    dts = []
    for key, path in files:
        xds = _open(path, key)
        names = _fmt().sensor_names(xds)
        for k in ("sensor", "cp"):
            name = getattr(cfg, k) or xds.attrs.get("input_sensor" if k == "sensor" else "downstream_sensor")
            if not name:
                raise ValueError(f"solver.{k} is empty and {path} names no default; set solver.{k} to one of {names}")
            if name not in names:
                raise ValueError(f"solver.{k}={name!r} is not a sensor of {path}; it holds {names}")
        dts.append(float(xds.attrs["dt"]))
        if key == "path":
            n_all = int(xds.sizes["time"])
    if len(dts) == 2 and not math.isclose(dts[0], dts[1], rel_tol=1e-9):
        raise ValueError(f"solver.path has dt={dts[0]:g} but solver.path_test has dt={dts[1]:g}; "
                         "learning and testing must be sampled alike")
    if cfg.dt == 0:
        cfg.dt = dts[0]
    elif not math.isclose(cfg.dt, dts[0], rel_tol=1e-9):
        raise ValueError(f"solver.dt={cfg.dt:g} differs from the file's dt={dts[0]:g} ({cfg.path}); "
                         "set solver.dt=0 to take the file's")
    if cfg.path_test and cfg.split >= 0:
        raise ValueError(f"solver.split={cfg.split:g} and solver.path_test={cfg.path_test!r} are both set; "
                         "test on the second file (solver.split=-1) or on a part of the first (solver.path_test='')")
    if not cfg.path_test:
        if cfg.split < 0:
            raise ValueError("solver.path_test is empty and solver.split=-1: give a testing dataset or the instant "
                             "of the record where the testing part starts (solver.split=T)")
        if not 0 < cfg.split < (n_all - 1) * cfg.dt:
            raise ValueError(f"solver.split={cfg.split:g} lies outside the record, which covers "
                             f"[0, {(n_all - 1) * cfg.dt:g}]")
    if cfg.sensor_noise != 0:
        raise ValueError(f"solver.sensor_noise={cfg.sensor_noise} needs the flow's noise response (G is relative "
                         "to the stationary var(s)), which a file does not have; set solver.sensor_noise=0")


def capabilities_of(cfg: Config) -> frozenset[str]:
    """:data:`capabilities`, plus ``"actuator_signal"`` if the learning file holds an actuator signal
    (the signal only, never ``"actuator"``: closing the loop needs the flow's response to the
    actuator, which a recorded dataset does not hold)."""
    xds = _open(cfg.path, "path")
    return capabilities | ({"actuator_signal"} if "actuator" in xds else set())


def input_sensor_x(cfg: Config) -> float:
    """Streamwise position of the input sensor, from the file (NaN if it does not say)."""
    xds = _open(cfg.path, "path")
    name = cfg.sensor or xds.attrs.get("input_sensor")
    if "sensor_x" not in xds:
        return math.nan
    return float(dict(zip(_fmt().sensor_names(xds), xds["sensor_x"].values))[name])


def signal_names(cfg: Config) -> list[str]:
    """The sensor signals of the learning file, named as the datasets read from it name them: the
    input sensor ``s``, the downstream sensor ``cp``, the others by their names in the file."""
    xds = _open(cfg.path, "path")
    rename = {cfg.sensor or xds.attrs.get("input_sensor"): "s", cfg.cp or xds.attrs.get("downstream_sensor"): "cp"}
    return [rename.get(n, n) for n in _fmt().sensor_names(xds)]


def why_missing(cfg: Config, capability: str) -> str:
    """Why this file lacks ``capability`` (:func:`dynobs.sources.require` adds it to its one line)."""
    if capability == "actuator":
        if "actuator" in _open(cfg.path, "path"):
            return (f"{cfg.path} holds an actuator signal, but closing the loop needs the flow's response to "
                    "the actuator (its impulse response), which a recorded dataset does not hold")
        return f"{cfg.path} holds no actuator signal (variable 'actuator') and no response to one"
    if capability == "actuator_signal":
        return (f"{cfg.path} holds no actuator signal (variable 'actuator'; python -m dynobs.data import "
                "--actuator VAR puts one in)")
    return "a recorded dataset holds snapshots and sensor signals only"


def snapshot_x_range(cfg: Config) -> tuple[float, float]:
    """Streamwise extent of the file's snapshots (its ``x`` coordinate; NaN if it has none)."""
    xds = _open(cfg.path, "path")
    if "x" not in xds.coords:
        return math.nan, math.nan
    x = np.asarray(xds.coords["x"].values, dtype=float)
    return float(np.nanmin(x)), float(np.nanmax(x))


def sensor_words(cfg: Config) -> tuple[str, str]:
    """What the sensors s and cp are: their names and kinds in the file, with their positions."""
    xds = _open(cfg.path, "path")
    names = _fmt().sensor_names(xds)
    xs = dict(zip(names, xds["sensor_x"].values)) if "sensor_x" in xds else {}
    kinds = dict(zip(names, xds["sensor_kind"].values)) if "sensor_kind" in xds else {}

    def words(name: str) -> str:
        kind = str(kinds.get(name, "")).strip()
        at = f" at x = {float(xs[name]):g}" if name in xs and np.isfinite(float(xs[name])) else ""
        return f"{name}{f' ({kind})' if kind else ''}{at}"

    return (words(cfg.sensor or xds.attrs.get("input_sensor")), words(cfg.cp or xds.attrs.get("downstream_sensor")))


def load(cfg: Config, role: str, *, n_time: int) -> Dataset:
    """The learning (``role="learn"``) or testing (``"test"``) run: ``n_time`` samples of the file.

    Parameters
    ----------
    cfg : Config
        Validated (:func:`validate`).
    role : str
        ``learn...`` or ``test...``.
    n_time : int
        Samples the plan asks for (``data.learn_duration`` / ``data.test_duration`` over dt).

    Returns
    -------
    Dataset
        Time axis from 0; the input sensor in ``s``, the downstream one in ``cp``; a content id
        of the file and the part read (what the POD cache is keyed by).
    """
    test = not role.startswith("learn")
    path = cfg.path_test if (test and cfg.path_test) else cfg.path
    xds = _open(path, "path_test" if (test and cfg.path_test) else "path")
    n_all = int(xds.sizes["time"])
    i_split = int(round(cfg.split / cfg.dt)) if (not cfg.path_test and cfg.split >= 0) else None
    if test:
        i0, avail = (i_split, n_all - i_split) if i_split is not None else (0, n_all)
        key = "data.test_duration"
    else:
        i0, avail = 0, (i_split if i_split is not None else n_all)
        key = "data.learn_duration"
    if n_time > avail:
        where = f"{path} from sample {i0}" + ("" if i_split is None else f" (solver.split={cfg.split:g})")
        raise ValueError(f"{key} asks for {n_time} samples ({(n_time - 1) * cfg.dt:g} time units) but {where} holds "
                         f"{avail} ({(avail - 1) * cfg.dt:g}); lower {key}"
                         + ("" if i_split is None else " or move solver.split"))
    ds = _fmt().open_zarr(path, sensor=cfg.sensor or None, cp=cfg.cp or None, i0=i0, i1=i0 + n_time)
    t = ds.t - ds.t[0]
    if n_time > 1 and not np.allclose(np.diff(t), cfg.dt, rtol=1e-6, atol=0.0):
        raise ValueError(f"{path}: the time axis is not sampled every dt={cfg.dt:g} in samples {i0}..{i0 + n_time - 1} "
                         "(python -m dynobs.data check lists the gaps); resample the record before importing it")
    return Dataset(t, ds.s, ds.sensors, ds.snapshot_data, ds.weights, ds.grid, ds.sensor_ops,
                   {**ds.meta, "t_offset": float(ds.t[0])}, ds.path, ds.content_id)
