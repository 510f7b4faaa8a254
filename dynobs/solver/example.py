"""An example recorded flow: the Ginzburg–Landau amplifier written in the open dataset format.

``python -m dynobs.solver.example --to DIR`` writes ``DIR/learn.zarr`` and ``DIR/test.zarr``
(two runs of the built-in amplifier, noise seeds 1 and 2, sampled every 0.5, the time
scales of ``conf/solver/file.yaml``)::

    python -m dynobs.run source=file source.path=DIR/learn.zarr source.path_test=DIR/test.zarr \\
        source.sensor=s source.cp=cp

``--netcdf`` writes instead ``DIR/run.nc``: one record of the amplifier as another code would
write it (plain netCDF, no dynobs attributes), so that the two commands of the README (import,
run) can be tried on a file without a file of one's own::

    python -m dynobs.data import DIR/run.nc --to DIR/run.zarr --time t --components ur,ui --grid x \\
        --weights w --sensor s=s@-7 --sensor cp=cp@12
    python -m dynobs.run source=file source.path=DIR/run.zarr source.sensor=s source.cp=cp source.split=3650

``--netcdf --actuator`` drives that record with a white actuator signal u as well (the
frequency-rich excitation of §6; the variable ``u`` (t)), for the control task on a file,
which designs the controller only (a record holds u, not the flow's response to it)::

    python -m dynobs.data import DIR/run.nc --to DIR/run_u.zarr --time t --components ur,ui --grid x \\
        --weights w --sensor s=s@-7 --sensor cp=cp@12 --actuator u
    python -m dynobs.run source=file source.path=DIR/run_u.zarr source.sensor=s source.cp=cp source.split=3650 \\
        experiment=control

The snapshots, weights and sensors are those of ``solver=ginzburg_landau``, so the run
identifies the same observer as the built-in flow.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import tempfile
from pathlib import Path

import numpy as np
import xarray as xr

from ..data import load_dataset
from ..data.open_format import export_zarr
from . import ginzburg_landau as gl

#: (file name, seed, duration) of the example runs: the ``data.*`` defaults of conf/solver/file.yaml
RUNS = (("learn.zarr", 1, 3600.0), ("test.zarr", 2, 1100.0))
#: (file name, seed, duration) of the netCDF example: learning (3600) and testing (1100) parts after
#: the split at 3650 (the README's source.split=3650)
RECORD = ("run.nc", 1, 4800.0)
#: seed of the white actuator signal of ``--actuator`` (unit standard deviation, a new value every sample)
ACTUATOR_SEED = 11


def write_example(directory: Path | str, *, runs=RUNS, cfg: gl.Config | None = None,
                  progress: bool = False) -> list[Path]:
    """Simulate the example runs and write them in the open format under ``directory``.

    Parameters
    ----------
    directory : path
        Created if absent; existing datasets in it are replaced.
    runs : sequence of (name, seed, duration)
    cfg : ginzburg_landau.Config, optional
        The amplifier (default: the built-in one).

    Returns
    -------
    list of Path
        The datasets written.
    """
    cfg = cfg or gl.Config()
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    out = []
    for name, seed, duration in runs:
        n_time = int(round(duration / cfg.dt)) + 1
        with tempfile.TemporaryDirectory(dir=directory) as tmp:
            store = Path(tmp) / "run"
            gl.simulate(cfg, n_time=n_time, rng=np.random.default_rng(seed), path=store, progress=progress)
            ds = load_dataset(store)
            meta = {**ds.meta, "sensor_x": {"s": cfg.x_s, "cp": cfg.x_cp},
                    "sensor_kind": {"s": "gaussian_probe", "cp": "gaussian_probe"}}
            ds = dataclasses.replace(ds, meta=meta)
            prov = {"example": "Ginzburg–Landau amplifier", "seed": seed, "config": dataclasses.asdict(cfg)}
            export_zarr(ds, directory / name, provenance=prov, overwrite=True)
        out.append(directory / name)
    return out


def write_example_netcdf(directory: Path | str, *, record=RECORD, cfg: gl.Config | None = None,
                         progress: bool = False, actuator: bool = False) -> Path:
    """Simulate one run of the amplifier and write it as a plain netCDF file under ``directory``.

    The file holds what a user's own code would: the real and imaginary parts ``ur``, ``ui``
    (t, x), the quadrature weights ``w`` (x), the sensor signals ``s`` and ``cp`` (t) and the
    coordinates ``t``, ``x``; it is imported with ``python -m dynobs.data import`` (module
    docstring).

    Parameters
    ----------
    directory : path
        Created if absent; an existing file of that name is replaced.
    record : (name, seed, duration)
    cfg : ginzburg_landau.Config, optional
        The amplifier (default: the built-in one).
    actuator : bool
        Drive the record with a white actuator signal u(n) ~ N(0, 1) as well (seed
        :data:`ACTUATOR_SEED`), written as the variable ``u`` (t).

    Returns
    -------
    Path
        The file written.
    """
    cfg = cfg or gl.Config()
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    name, seed, duration = record
    n_time = int(round(duration / cfg.dt)) + 1
    with tempfile.TemporaryDirectory(dir=directory) as tmp:
        store = Path(tmp) / "run"
        kw = {"u": np.random.default_rng(ACTUATOR_SEED).standard_normal(n_time)} if actuator else {}
        gl.simulate(cfg, n_time=n_time, rng=np.random.default_rng(seed), path=store, progress=progress, **kw)
        ds = load_dataset(store)
        ur, ui = ds.grid.to_fields(np.asarray(ds.snapshot_data).T)  # (component, x, t)
        w = ds.grid.to_fields(ds.weights[:, None])[0, :, 0]
        xds = xr.Dataset({"ur": (("t", "x"), ur.T), "ui": (("t", "x"), ui.T), "w": (("x",), w),
                          "s": (("t",), ds.s), "cp": (("t",), ds.sensors["cp"]),
                          **({"u": (("t",), ds.sensors["u"])} if actuator else {})},
                         coords={"t": ds.t, "x": ds.grid.coords["x"]},
                         attrs={"title": f"Ginzburg-Landau amplifier, noise seed {seed}"})
        tmp_file = Path(tmp) / name
        xds.to_netcdf(tmp_file)
        out = directory / name
        os.replace(tmp_file, out)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m dynobs.solver.example", description=__doc__.split("\n\n")[0])
    ap.add_argument("--to", type=Path, required=True, help="directory of the example datasets")
    ap.add_argument("--netcdf", action="store_true", help="write one record as plain netCDF (run.nc) instead")
    ap.add_argument("--actuator", action="store_true",
                    help="with --netcdf: drive the record with a white actuator signal u too (the variable u)")
    args = ap.parse_args(argv)
    if args.actuator and not args.netcdf:
        ap.error("--actuator needs --netcdf (the record with an actuator signal is the netCDF example)")
    for p in ([write_example_netcdf(args.to, actuator=args.actuator)] if args.netcdf else write_example(args.to)):
        print(p)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
