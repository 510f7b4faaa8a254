"""FIT_E of the observer on a PIV-like view of the paper-grid snapshots, against the PIV noise level.

What a PIV campaign with a wall sensor would hand to dynobs, made from the paper grid's learning
and testing datasets (read from ``--cache``, never written):

* interrogation windows: each vector the mean of 4 x 4 grid points (60 x 800 points of the
  snapshot window -> 15 x 200 vectors of u and v; the last grid column is dropped);
* measurement noise: independent Gaussian noise on every vector of every snapshot, of standard
  deviation ``level`` times the r.m.s. of that component over the learning record (seeded);
* a masked patch: the vectors of a rectangle near the wall (x in [600, 650], the two windows
  nearest the wall: a laser reflection) are NaN in every snapshot.

Each view is written as a plain netCDF file (u, v (t, y, x) with the NaN; no weights: the
importer makes trapezoid weights on the window centres and gives the masked vectors zero
weight, reported), imported (``import_file``, as ``python -m dynobs.data import``) and run
through the file source: POD (k = 90), identification, validation on the testing view, with the
wall sensor s (x = 200) and c_p as they are. Two FIT_E (Eq. 4.9) per level: against the energy
of the noisy testing view (what the experiment can measure) and against the noise-free view
projected on the same POD basis (the flow's).

    nice -n 10 python benchmarks/piv_view.py [--cache outputs/cache] [--out outputs/bench]
        [--levels 0,0.02,0.05,0.1,0.2,0.5,1] [--noise-models auto,none]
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

import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from dynobs import observer as obs  # noqa: E402
from dynobs import pod as pod_mod  # noqa: E402
from dynobs import stages as P  # noqa: E402
from dynobs import validation as val  # noqa: E402
from dynobs.config import make_plan  # noqa: E402
from dynobs.data.importers import import_file  # noqa: E402
from dynobs.data.importers.roles import Roles, Sensor  # noqa: E402
from dynobs.solver import file as file_source  # noqa: E402

from _paper_data import paper_config, scratch_cache  # noqa: E402

WIN = 4  #: grid points per interrogation window along y and x
MASK_X = (600.0, 650.0)  #: streamwise extent of the masked patch
MASK_NY = 2  #: windows nearest the wall in the masked patch
BLOCK = 500  #: snapshots averaged at a time
ROLES = Roles(components=["u", "v"], time="t", grid=["y", "x"],
              sensors={"s": Sensor(var="s", x=200.0, kind="wall_shear"), "cp": Sensor(var="cp")},
              input_sensor="s", downstream_sensor="cp")


def piv_view(ds) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The windowed snapshots (n_time, 2, ny/4, nx/4) float32 and the window centres (y, x)."""
    ny, nx = ds.grid.shape
    my, mx = ny // WIN, nx // WIN
    V = ds.snapshot_data.reshape((ds.n_time, 2, ny, nx))
    out = np.empty((ds.n_time, 2, my, mx), dtype=np.float32)
    for i in range(0, ds.n_time, BLOCK):
        b = np.asarray(V[i : i + BLOCK, :, : my * WIN, : mx * WIN], dtype=np.float64)
        out[i : i + BLOCK] = b.reshape((b.shape[0], 2, my, WIN, mx, WIN)).mean(axis=(3, 5))
    y = ds.grid.coords["y"][: my * WIN].reshape(my, WIN).mean(axis=1)
    x = ds.grid.coords["x"][: mx * WIN].reshape(mx, WIN).mean(axis=1)
    return out, y, x


def mask_of(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """(ny, nx) True on the masked patch."""
    m = np.zeros((y.size, x.size), dtype=bool)
    m[np.argsort(y)[:MASK_NY][:, None], np.flatnonzero((x >= MASK_X[0]) & (x <= MASK_X[1]))[None, :]] = True
    return m


def write_view(path: Path, V: np.ndarray, y, x, ds) -> None:
    xds = xr.Dataset({"u": (("t", "y", "x"), V[:, 0]), "v": (("t", "y", "x"), V[:, 1]),
                      "s": (("t",), ds.s), "cp": (("t",), ds.sensors["cp"])},
                     coords={"t": ds.t, "y": y, "x": x})
    tmp = path.with_name(path.name + ".tmp")
    xds.to_netcdf(tmp)
    os.replace(tmp, path)


def fits(cfg, cache: Path, clean_test: np.ndarray) -> tuple[float, float, int]:
    """FIT_E against the noisy testing view and against the clean one on the same POD basis."""
    plan = make_plan(cfg)
    learn, test = P.get_datasets(cfg, plan, cache)
    pr = P.get_pod(cfg, plan, learn, test, cache)
    model, observer = P.identify_observer(cfg, plan, learn, pr)
    print(f"    ident.noise_model={cfg.ident.noise_model}: noise_modelled {model.info.get('noise_modelled')}, "
          f"colour {model.info.get('noise_colour', float('nan')):.3g}, "
          f"explained {model.info.get('noise_explained', float('nan')):.3g}", flush=True)
    C_p = obs.c_least_squares(learn.sensors["cp"][plan.section], pr.Y_learn[:, plan.section])
    out = []
    for Y in (pr.Y_test, pod_mod.project(pr.pod, clean_test.T)):
        v = val.validate_observer(observer, test.t, test.s, Y, test.sensors["cp"], C_p, plan.val_i0, plan.window,
                                  cfg.validation.transient_window)
        out.append(float(v.metrics["fit_energy"]))
    return out[0], out[1], int(np.sum(test.weights == 0))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cache", type=Path, default=Path("outputs/cache"),
                    help="a cache holding the paper-grid datasets (python -m dynobs.run fills outputs/cache)")
    ap.add_argument("--out", type=Path, default=Path("outputs/bench"))
    ap.add_argument("--levels", default="0,0.02,0.05,0.1,0.2,0.5,1")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--noise-models", default="auto", help="ident.noise_model values to run at each level")
    args = ap.parse_args()
    levels = [float(v) for v in args.levels.split(",")]
    out = (args.out / "piv_view").resolve()
    cfg = paper_config(scratch_cache(args.cache, out))
    plan = make_plan(cfg)
    t0 = time.perf_counter()
    learn, test = P.get_datasets(cfg, plan, out / "cache")
    (Vl, y, x), (Vt, _, _) = piv_view(learn), piv_view(test)
    mask = mask_of(y, x)
    rms = np.sqrt(np.mean(Vl.astype(np.float64) ** 2, axis=(0, 2, 3)))  # per component, learning record
    print(f"PIV view: {Vl.shape[2]} x {Vl.shape[3]} vectors of (u, v) from windows of {WIN} x {WIN} points, "
          f"{int(mask.sum())} masked; r.m.s. u {rms[0]:.3g}, v {rms[1]:.3g} ({time.perf_counter() - t0:.0f} s)",
          flush=True)
    clean_test = np.where(mask[None, None], 0.0, Vt).reshape(test.n_time, -1)  # masked points: 0, zero weight
    rows = []
    for level in levels:
        t = time.perf_counter()
        rng = np.random.default_rng([args.seed, int(round(level * 1e6))])
        for name, V, ds in (("learn", Vl, learn), ("test", Vt, test)):
            W = V + (level * rms[None, :, None, None] * rng.standard_normal(V.shape)).astype(np.float32)
            W[:, :, mask] = np.nan
            write_view(out / f"{name}.nc", W, y, x, ds)
            del W
            import_file(out / f"{name}.nc", out / f"{name}-{level:g}.zarr", ROLES, fmt="netcdf",
                        report=lambda line: None)
            (out / f"{name}.nc").unlink()
        fcfg = file_source.Config(path=str(out / f"learn-{level:g}.zarr"), path_test=str(out / f"test-{level:g}.zarr"),
                                  sensor="s", cp="cp")
        for nm in args.noise_models.split(","):
            c = dataclasses.replace(cfg, solver=fcfg, ident=dataclasses.replace(cfg.ident, noise_model=nm))
            f_noisy, f_clean, n_zero = fits(c, out / "cache", clean_test)
            rows.append((f"{level:g} {nm}", f_noisy, f_clean, n_zero, time.perf_counter() - t))
            print(f"  level {level:g} ({nm}): FIT_E {f_noisy:.3f} (noisy view), {f_clean:.3f} (clean view), "
                  f"{time.perf_counter() - t:.0f} s, load {os.getloadavg()[0]:.1f}", flush=True)
        for name in ("learn", "test"):
            shutil.rmtree(out / f"{name}-{level:g}.zarr", ignore_errors=True)
    print(f"\n{'noise / rms, model':>18} {'FIT_E noisy view':>17} {'FIT_E clean view':>17} {'zero-weight pts':>16} {'s':>5}")
    for level, f_noisy, f_clean, n_zero, sec in rows:
        print(f"{level:>18} {f_noisy:17.3f} {f_clean:17.3f} {n_zero:16d} {sec:5.0f}")
    print(f"k = {cfg.pod.k}, N_snap = {cfg.ident.n_snap}, ident.method = {cfg.ident.method}; "
          f"load average at end: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
