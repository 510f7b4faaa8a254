"""The paper-grid observer from the native store and through files: the same FIT_E.

The learning and testing datasets of the paper grid (read from ``--cache``, never written:
this script links them into its own cache under ``--out``) are exported, and the stages of
the observer task (POD, identification, validation on the testing run; the oracle is left
out: it needs the flow's noise responses, which a file does not have) run natively through
``stages.get_datasets`` and through the file source (``solver=file``) on each export:

* ``zarr``: the open format itself (``export_zarr``);
* ``netcdf``: a plain netCDF file as another code writes it (xarray, streamed from the memmap
  by dask): ``u``, ``v`` (t, y, x) float32, the weights ``w`` (y, x), the sensors ``s`` and
  ``cp`` (t), the coordinates ``t``, ``y``, ``x``; imported again by ``import_file``
  (``python -m dynobs.data import``) with its roles;
* ``hdf5``: the same arrays as HDF5 datasets (h5py, written one block of snapshots at a time).

Prints each FIT_E, its difference from the native one (the target is 1e-10), and the export,
import and run times with the load average.

    nice -n 10 python benchmarks/paper_roundtrip.py [--cache outputs/cache] [--out outputs/bench]
        [--formats zarr,netcdf,hdf5]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import shutil
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import dask.array  # noqa: E402
import h5py  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from dynobs import observer as obs  # noqa: E402
from dynobs import stages as P  # noqa: E402
from dynobs import validation as val  # noqa: E402
from dynobs.config import make_plan  # noqa: E402
from dynobs.data.importers import import_file  # noqa: E402
from dynobs.data.importers.roles import Roles, Sensor  # noqa: E402
from dynobs.data.open_format import export_zarr  # noqa: E402
from dynobs.solver import file as file_source  # noqa: E402

from _paper_data import paper_config, scratch_cache  # noqa: E402



def fit(cfg, cache: Path) -> float:
    plan = make_plan(cfg)
    learn, test = P.get_datasets(cfg, plan, cache)
    pr = P.get_pod(cfg, plan, learn, test, cache)
    model, observer = P.identify_observer(cfg, plan, learn, pr)
    y = pr.Y_learn[:, plan.section]
    C_p = obs.c_least_squares(learn.sensors["cp"][plan.section], y)
    v = val.validate_observer(observer, test.t, test.s, pr.Y_test, test.sensors["cp"], C_p, plan.val_i0,
                              plan.window, cfg.validation.transient_window)
    return float(v.metrics["fit_energy"]), learn, test


#: the roles of the netCDF and HDF5 exports' names (``python -m dynobs.data import ... --time t ...``)
ROLES = Roles(components=["u", "v"], time="t", grid=["y", "x"], weights="w",
              sensors={"s": Sensor(var="s"), "cp": Sensor(var="cp")}, input_sensor="s", downstream_sensor="cp")
BLOCK = 500  #: snapshots written at a time (HDF5)


def _arrays(ds) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """u, v as (t, y, x) views of the memmap, and the weights (y, x) (the same for u and v)."""
    g = ds.grid
    V = ds.snapshot_data.reshape((ds.n_time, len(g.components), *g.shape))  # a view of the memmap
    w = ds.weights.reshape((2, *g.shape))
    assert np.array_equal(w[0], w[1]), "u and v weights differ: export them per component"
    return V[:, 0], V[:, 1], w[0]


def write_netcdf(ds, path: Path) -> None:
    """The dataset as a plain netCDF file, streamed from the memmap (dask), written to a temporary name."""
    u, v, w = _arrays(ds)
    chunks = (BLOCK, *u.shape[1:])
    xds = xr.Dataset({"u": (("t", "y", "x"), dask.array.from_array(u, chunks=chunks)),
                      "v": (("t", "y", "x"), dask.array.from_array(v, chunks=chunks)),
                      "w": (("y", "x"), w), "s": (("t",), ds.s), "cp": (("t",), ds.sensors["cp"])},
                     coords={"t": ds.t, "y": ds.grid.coords["y"], "x": ds.grid.coords["x"]})
    tmp = path.with_name(path.name + ".tmp")
    with dask.config.set(scheduler="synchronous"):
        xds.to_netcdf(tmp)
    os.replace(tmp, path)


def write_hdf5(ds, path: Path) -> None:
    """The dataset as HDF5 datasets (h5py), one block of snapshots at a time, written to a temporary name."""
    u, v, w = _arrays(ds)
    tmp = path.with_name(path.name + ".tmp")
    with h5py.File(tmp, "w") as h:
        for name, a in (("u", u), ("v", v)):
            d = h.create_dataset(name, shape=a.shape, dtype="float32", chunks=(50, *a.shape[1:]))
            for i in range(0, a.shape[0], BLOCK):
                d[i : i + BLOCK] = a[i : i + BLOCK]
        for name, a in (("w", w), ("s", ds.s), ("cp", ds.sensors["cp"]), ("t", ds.t), ("y", ds.grid.coords["y"]),
                        ("x", ds.grid.coords["x"])):
            h.create_dataset(name, data=np.asarray(a))
    os.replace(tmp, path)


def _clock(what: str):
    class C:
        def __enter__(self):
            self.t = time.perf_counter()

        def __exit__(self, *exc):
            if exc[0] is None:
                print(f"  {what}: {time.perf_counter() - self.t:.0f} s (load {os.getloadavg()[0]:.1f})", flush=True)

    return C()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cache", type=Path, default=Path("outputs/cache"),
                    help="a cache holding the paper-grid datasets (python -m dynobs.run fills outputs/cache)")
    ap.add_argument("--out", type=Path, default=Path("outputs/bench"))
    ap.add_argument("--formats", default="zarr,netcdf,hdf5", help="comma-separated: zarr, netcdf, hdf5")
    args = ap.parse_args()
    formats = [f.strip() for f in args.formats.split(",") if f.strip()]
    out = (args.out / "paper_roundtrip").resolve()
    cfg = paper_config(scratch_cache(args.cache, out))
    t = time.perf_counter()
    fit_native, learn, test = fit(cfg, out / "cache")
    print(f"native: FIT_E = {fit_native:.12f} ({time.perf_counter() - t:.0f} s)", flush=True)
    rows = [("native", fit_native)]
    for fmt in formats:
        print(f"{fmt}:", flush=True)
        for name, ds in (("learn", learn), ("test", test)):
            target = out / f"{name}-{fmt}.zarr"
            if fmt == "zarr":
                with _clock(f"export {name} ({ds.n_time} x {ds.grid.n_space}) to zarr"):
                    export_zarr(ds, target)
                continue
            path = out / f"{name}.{'nc' if fmt == 'netcdf' else 'h5'}"
            with _clock(f"export {name} ({ds.n_time} x {ds.grid.n_space}) to {path.name}"):
                (write_netcdf if fmt == "netcdf" else write_hdf5)(ds, path)
            with _clock(f"import {path.name} -> {target.name}"):
                import_file(path, target, ROLES, fmt=fmt)
            path.unlink()
        fcfg = file_source.Config(path=str(out / f"learn-{fmt}.zarr"), path_test=str(out / f"test-{fmt}.zarr"),
                                  sensor="s", cp="cp")
        t = time.perf_counter()
        fit_file, _, _ = fit(dataclasses.replace(cfg, solver=fcfg), out / "cache")
        print(f"  file source: FIT_E = {fit_file:.12f} ({time.perf_counter() - t:.0f} s)", flush=True)
        rows.append((fmt, fit_file))
        for name in ("learn", "test"):
            shutil.rmtree(out / f"{name}-{fmt}.zarr", ignore_errors=True)
    print(f"\n{'path':<8} {'FIT_E':>18} {'|FIT_E - native|':>18}")
    for name, f in rows:
        print(f"{name:<8} {f:18.12f} {abs(f - fit_native):18.3e}")
    print(f"load average at end: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    np.seterr(all="warn")
    main()
