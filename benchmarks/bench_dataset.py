"""Open dataset format on the paper's grid: import time, and POD from zarr against POD from the memmap.

Rows (each timed on this machine, single BLAS thread):

* ``import``: the paper-grid learning dataset of the cache (9,000 snapshots x 96,120 values,
  3.5 GB float32, a ``dynobs.data.store`` directory) written as open-format zarr v3
  (``python -m dynobs.data import DIR --to X.zarr``: streamed one time chunk at a time,
  Blosc LZ4, sealed with its content id);
* ``pod memmap``: the POD stage as ``stages.get_pod`` runs it on today's store: the 1500
  snapshots of the basis gathered from the memmap, ``compute_pod`` (k = 90, 100 kept), and the
  projection of all 9,000 learning snapshots (Eq. 4.2a);
* ``pod zarr``: the same from the zarr dataset read by ``open_zarr`` (every chunk decompressed
  by Blosc straight into its rows of the record in memory, ``open_format.read_snapshots``, then
  the same numerics);
* ``pod zarr (zarr reader)``: the same with the record read through zarr's own pipeline
  (``zarr.open_array(...)[:]``: what the reader did before, and does for layouts it does not know);
* ``pod zarr (streamed)``: the basis snapshots read by orthogonal selection and the projection
  done one decompressed chunk at a time (what a reader that never holds the record would do).

Each POD row is run twice in alternation (the second run sees a warm page cache, as a sweep's
jobs do). Usage::

    python benchmarks/bench_dataset.py [--learn /work/cache/datasets/blasius-learn-*] [--out outputs/bench]
"""

from __future__ import annotations

import argparse
import glob
import os
import platform
import shutil
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import zarr  # noqa: E402

from dynobs import pod as pod_mod  # noqa: E402
from dynobs.data import load_dataset  # noqa: E402
from dynobs.data.importers import import_file  # noqa: E402
from dynobs.data.open_format import BULK, open_zarr  # noqa: E402

N_SNAP_POD, STRIDE, I0, K, N_KEEP, CHUNK = 1500, 1, 500, 90, 100, 8192  # pod.dt = dt = 5, t_start = 2500


class Clock:
    """Wall and CPU seconds (all threads of the process) of a block: on a shared machine the CPU
    time is the comparable figure, the wall time depends on the load."""

    def __enter__(self):
        self.w, self.c = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc):
        self.wall, self.cpu = time.perf_counter() - self.w, time.process_time() - self.c


def pod_stage(snapshot_data: np.ndarray, weights: np.ndarray) -> np.ndarray:
    idx = I0 + STRIDE * np.arange(N_SNAP_POD)
    X = np.asarray(snapshot_data[idx]).T
    basis = pod_mod.compute_pod(X, weights, K, chunk=CHUNK, n_keep=N_KEEP)
    del X
    return pod_mod.project(basis, snapshot_data.T)


def pod_zarr_streamed(path: Path, weights: np.ndarray) -> np.ndarray:
    arr = zarr.open_array(path / BULK, mode="r")
    idx = I0 + STRIDE * np.arange(N_SNAP_POD)
    X = arr.get_orthogonal_selection((idx,)).reshape(N_SNAP_POD, -1).T
    basis = pod_mod.compute_pod(X, weights, K, chunk=CHUNK, n_keep=N_KEEP)
    del X
    ct = arr.chunks[0]
    blocks = []
    for i in range(0, arr.shape[0], ct):
        block = arr[i : i + ct]
        blocks.append(pod_mod.project(basis, block.reshape(block.shape[0], -1).T))
    return np.concatenate(blocks, axis=1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--learn", default=None, help="the paper-grid learning dataset (a store directory)")
    ap.add_argument("--out", default="outputs/bench", type=Path)
    ap.add_argument("--keep", action="store_true", help="keep the zarr dataset written")
    args = ap.parse_args()
    learn = Path(args.learn or [p for p in sorted(glob.glob("/work/cache/datasets/blasius-learn-*")) if os.path.isdir(p)][0])
    out = args.out / "bench_dataset"
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    print(f"machine: {platform.node()}, {os.cpu_count()} cores, {platform.processor() or platform.machine()}, "
          f"OMP_NUM_THREADS={os.environ['OMP_NUM_THREADS']}")
    ds = load_dataset(learn)
    nbytes = ds.snapshot_data.nbytes
    print(f"dataset: {learn} ({ds.n_time} x {ds.grid.n_space} float32, {nbytes / 1e9:.2f} GB)")
    print(f"load average at start: {os.getloadavg()[0]:.1f} (the machine is shared: compare CPU seconds)")
    rows = []
    with Clock() as c:
        rec = import_file(learn, out / "learn.zarr")
    size = sum(f.stat().st_size for f in (out / "learn.zarr").rglob("*") if f.is_file())
    rows.append(("import store -> zarr", c.wall, c.cpu, f"{size / 1e9:.2f} GB on disk ({size / nbytes:.2f} of raw), "
                                                        f"content id {rec.content_id[:12]}"))
    times: dict[str, list[tuple[float, float]]] = {"pod memmap": [], "pod zarr": [], "pod zarr (zarr reader)": [],
                                                    "pod zarr (streamed)": []}
    for _ in range(2):
        with Clock() as c:
            Y_ref = pod_stage(ds.snapshot_data, ds.weights)
        times["pod memmap"].append((c.wall, c.cpu))
        with Clock() as c:
            zds = open_zarr(out / "learn.zarr")
            Y = pod_stage(zds.snapshot_data, zds.weights)
        times["pod zarr"].append((c.wall, c.cpu))
        assert np.array_equal(Y, Y_ref), "POD from zarr differs from POD from the memmap"
        del zds
        with Clock() as c:
            arr = zarr.open_array(out / "learn.zarr" / BULK, mode="r")[:]
            Y = pod_stage(arr.reshape(arr.shape[0], -1), ds.weights)
        times["pod zarr (zarr reader)"].append((c.wall, c.cpu))
        assert np.array_equal(Y, Y_ref), "POD through zarr's reader differs from POD from the memmap"
        del arr
        with Clock() as c:
            Y = pod_zarr_streamed(out / "learn.zarr", ds.weights)
        times["pod zarr (streamed)"].append((c.wall, c.cpu))
        assert np.allclose(Y, Y_ref, rtol=1e-6, atol=1e-6 * np.abs(Y_ref).max())
    base = min(cpu for _, cpu in times["pod memmap"])
    base_wall = min(w for w, _ in times["pod memmap"])
    for name, ts in times.items():
        best = min(ts, key=lambda x: x[1])
        rows.append((name, best[0], best[1], f"runs (wall/cpu) {', '.join(f'{w:.1f}/{c:.1f}' for w, c in ts)} s; "
                                             f"cpu / memmap cpu = {best[1] / base:.2f}, best wall / memmap wall = "
                                             f"{min(w for w, _ in ts) / base_wall:.2f}"))
    print(f"\n{'row':<26} {'wall s':>8} {'cpu s':>8}  notes")
    for name, wall, cpu, note in rows:
        print(f"{name:<26} {wall:8.1f} {cpu:8.1f}  {note}")
    print(f"load average at end: {os.getloadavg()[0]:.1f}")
    if not args.keep:
        shutil.rmtree(out, ignore_errors=True)


if __name__ == "__main__":
    main()
