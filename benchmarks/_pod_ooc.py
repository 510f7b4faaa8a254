"""Out-of-core POD benchmark (``python benchmarks/bench_pod.py --out-of-core``).

A synthetic 3-D flow: 2 velocity components on an (nz, ny, nx) grid, x and z periodic,
y stretched (tanh) with trapezoidal weights: n_space = 2 nz ny nx values per snapshot
(1.6e6 by default: 50 x 80 x 200), n_time snapshots (3,000) over one period T of a
travelling wave packet

    u(x, y, z, t) = sum_{kappa=1}^{R} A_kappa f_kappa(c, y, z) cos(kappa (x - 2 pi t / T) + phi_kappa),

A_kappa a Gaussian packet spectrum, f_kappa a wall-normal profile that depends on the
wavenumber. Its POD spectrum is known: each wavenumber is a pair of modes (cos and sin
in x times f_kappa) of eigenvalue A_kappa^2 L_x S_kappa / 4, S_kappa the weighted sum of
f_kappa^2 over (c, y, z); the field has rank 2R (R = 52: 104 modes), stored float32 as a
zarr v3 array (n_time, n_space), chunks (n_time, block), uncompressed, under
``outputs/bench/ooc/`` (float32 rounding adds a floor ~1e-17 of the largest eigenvalue).

Measured, each in its own process (peak RSS = ``ru_maxrss`` of that process):

* ``inmem``: ``dynobs.pod.compute_pod`` on a smaller case held in RAM (the first
  ``--inmem-blocks`` space blocks, float32, as ``pipeline.get_pod`` hands it over): the
  in-memory path's flop rate, with the same 8192-point chunks (dsyrk 8192 x m);
* ``exact``: ``dynobs.pod_chunked.compute_pod_chunked`` on the zarr store, dask threaded
  scheduler with 2 threads, k = 100;
* ``randomized``: ``dynobs.pod_chunked.randomized_pod`` (k = 100, oversampling 10,
  ``--power-iterations``), same store and scheduler.

Flops counted for the exact POD: n_space m^2 (K by syrk) + 2 n_space m k (modes); the
eigen-decomposition of K (m x m) is not counted but is in the time.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

for _k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_k, "1")

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common as cm  # noqa: E402

SCRIPT = Path(__file__).resolve()


@dataclass(frozen=True)
class Case:
    nx: int = 200
    ny: int = 80
    nz: int = 50
    n_time: int = 3000
    n_waves: int = 52  #: R wavenumbers: 2R POD modes
    k: int = 100
    block: int = 16384  #: grid points per zarr chunk and per dask task

    @property
    def n_space(self) -> int:
        return 2 * self.nz * self.ny * self.nx


def grid(case: Case):
    """Coordinates and the weights (c, z, y, x) flattened: dx * dz * trapezoid(y)."""
    x = 2 * np.pi * np.arange(case.nx) / case.nx
    z = np.pi * np.arange(case.nz) / case.nz  # L_z = pi
    s = np.linspace(0.0, 1.0, case.ny)
    y = 1 + np.tanh(2.0 * (s - 1)) / np.tanh(2.0)  # clustered at y = 0
    wy = np.zeros(case.ny)
    wy[1:] += np.diff(y) / 2
    wy[:-1] += np.diff(y) / 2
    w3 = (2 * np.pi / case.nx) * (np.pi / case.nz) * wy[:, None] * np.ones(case.nx)  # (y, x)
    w = np.broadcast_to(w3, (2, case.nz, case.ny, case.nx)).reshape(-1)
    return x, y, z, np.ascontiguousarray(w)


def profiles(case: Case, y, z, kappa):
    """f_kappa(c, z, y): a wall mode whose height shrinks with the wavenumber, modulated in z."""
    h = 0.6 / np.sqrt(kappa)
    zz, yy = np.meshgrid(z, y, indexing="ij")  # (z, y)
    u = (yy / h) * np.exp(-yy / h) * (1 + 0.4 * np.cos(2 * zz + 0.1 * kappa))
    v = 0.3 * (yy / h) ** 2 * np.exp(-yy / h) * np.sin(2 * zz + 0.2 * kappa)
    return np.stack([u, v])  # (2, z, y)


def spectrum(case: Case):
    kap = np.arange(1, case.n_waves + 1)
    A = np.exp(-((kap - 16.0) ** 2) / (2 * 14.0**2))
    return kap, A, 0.7 * kap + 0.3  # wavenumbers, packet amplitudes, phases


def make_store(case: Case, root: Path) -> tuple[Path, Path, Path]:
    """Write the zarr store, the weights and the analytic eigenvalues (reused if present)."""
    import zarr

    path, wpath, lpath = root / "snapshots.zarr", root / "weights.npy", root / "eigenvalues_exact.npy"
    if not 2 * case.n_waves < case.nx:
        raise ValueError(f"--nx {case.nx} aliases the wavenumbers up to {case.n_waves} (needs nx > {2 * case.n_waves})")
    if (root / "done.json").exists() and json.loads((root / "done.json").read_text()) == asdict(case):
        return path, wpath, lpath
    shutil.rmtree(root, ignore_errors=True)
    root.mkdir(parents=True)
    x, y, z, w = grid(case)
    kap, A, phase = spectrum(case)
    t = np.arange(case.n_time) / case.n_time  # t / T over one period
    # temporal factors (2R, n_time) with the amplitudes: cos / sin (kappa 2 pi t)
    Psi = np.concatenate([A[:, None] * np.cos(2 * np.pi * kap[:, None] * t),
                          A[:, None] * np.sin(2 * np.pi * kap[:, None] * t)])
    F = np.stack([profiles(case, y, z, kk) for kk in kap])  # (R, 2, z, y)
    wyz = w.reshape(2, case.nz, case.ny, case.nx)[..., 0] / (2 * np.pi / case.nx)  # dz * wy per (c, z, y)
    S = np.einsum("kczy,czy->k", F**2, wyz)
    lam = np.sort(np.repeat(A**2 * (2 * np.pi) * S / 4, 2))[::-1]
    np.save(lpath, lam)
    np.save(wpath, w)
    za = zarr.create_array(str(path), shape=(case.n_time, case.n_space), chunks=(case.n_time, case.block),
                           dtype="float32", compressors=None, fill_value=0.0)

    def write(i0: int) -> None:
        idx = np.arange(i0, min(i0 + case.block, case.n_space))
        c, zi, yi, xi = np.unravel_index(idx, (2, case.nz, case.ny, case.nx))
        f = F[:, c, zi, yi]  # (R, n)
        arg = kap[:, None] * x[xi] + phase[:, None]
        Phi = np.concatenate([f * np.cos(arg), f * np.sin(arg)])  # (2R, n)
        za[:, i0 : i0 + len(idx)] = (Psi.T @ Phi).astype(np.float32)

    with ThreadPoolExecutor(2) as ex:
        list(ex.map(write, range(0, case.n_space, case.block)))
    (root / "done.json").write_text(json.dumps(asdict(case)))
    return path, wpath, lpath


class Columns:
    """The first ``n`` columns (grid points) of a store, as a sliceable array."""

    def __init__(self, z, n: int) -> None:
        self.z, self.shape, self.dtype, self.ndim = z, (z.shape[0], n), z.dtype, 2

    def __getitem__(self, key):
        rows, cols = key
        assert cols.stop <= self.shape[1]
        return self.z[rows, cols]


def flops_exact(n_space: int, m: int, k: int) -> float:
    return n_space * m * m + 2.0 * n_space * m * k


def worker(name: str, store: str, wpath: str, opts: dict, result: str) -> None:
    import zarr

    from dynobs.pod import compute_pod
    from dynobs.pod_chunked import compute_pod_chunked, randomized_pod
    from dynobs.pod_dask import DaskRunner

    z = zarr.open_array(store, mode="r")
    w = np.load(wpath)
    k, block = opts["k"], opts["block"]
    out: dict = {"status": "ok"}
    cpu0 = time.process_time()
    if name == "inmem":
        n = opts["inmem_blocks"] * block
        X = np.asarray(z[:, :n])  # float32 in RAM, (m, n)
        t0 = time.perf_counter()
        pod = compute_pod(X.T, w[:n], k, chunk=8192)
        out["seconds"] = time.perf_counter() - t0
        out["n_space"] = n
    else:
        if opts.get("space_blocks"):
            z = Columns(z, min(z.shape[1], opts["space_blocks"] * block))
            w = w[: z.shape[1]]
        runner = DaskRunner("threads", opts["workers"])
        t0 = time.perf_counter()
        if name == "exact":
            pod = compute_pod_chunked(z, w, k, block=block, chunk=8192, runner=runner)
        else:
            pod = randomized_pod(z, w, k, rng=np.random.default_rng(0), oversampling=opts["oversampling"],
                                 power_iterations=opts["power_iterations"], block=block, runner=runner)
        out["seconds"] = time.perf_counter() - t0
        out["n_space"] = z.shape[1]
        mp = Path(result).with_suffix(".modes.npy")
        np.save(mp, pod.modes[:, :k])
        out["modes_path"] = str(mp)
    out["cpu_seconds"] = time.process_time() - cpu0  # all threads of the process
    out["m"] = z.shape[0]
    out["eigenvalues"] = pod.eigenvalues[: k + 10].tolist()
    out["load_avg"] = os.getloadavg()[0]
    Path(result).write_text(json.dumps(out))
    (cm.OUT / "ooc_results").mkdir(parents=True, exist_ok=True)
    (cm.OUT / "ooc_results" / f"{name}.json").write_text(json.dumps(out))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description="out-of-core POD benchmark")
    ap.add_argument("--nx", type=int, default=Case.nx)
    ap.add_argument("--n-time", type=int, default=Case.n_time)
    ap.add_argument("--inmem-blocks", type=int, default=8, help="space blocks of the in-memory case")
    ap.add_argument("--space-blocks", type=int, default=0,
                    help="exact and randomized on the first N space blocks of the store only (0: all)")
    ap.add_argument("--power-iterations", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--skip", default="")
    ap.add_argument("--keep", action="store_true", help="keep the store (deleted at the end otherwise)")
    ap.add_argument("--worker")
    ap.add_argument("--store")
    ap.add_argument("--weights")
    ap.add_argument("--opts", default="{}")
    ap.add_argument("--result")
    a = ap.parse_args(argv)
    if a.worker:
        return worker(a.worker, a.store, a.weights, json.loads(a.opts), a.result)
    case = Case(nx=a.nx, n_time=a.n_time)
    root = cm.OUT / "ooc"
    load0 = os.getloadavg()
    print(f"shared machine: 2 cores shared with other agents; uptime: {os.popen('uptime').read().strip()}")
    t = time.perf_counter()
    store, wpath, lpath = make_store(case, root)
    nbytes = case.n_time * case.n_space * 4
    print(f"data: {case.n_time} snapshots x {case.n_space:,} values ({case.nx} x {case.ny} x {case.nz} x 2), float32 "
          f"zarr, chunks ({case.n_time}, {case.block}), {nbytes / 1e9:.1f} GB; made/reused in "
          f"{time.perf_counter() - t:.0f} s", flush=True)
    opts = {"k": case.k, "block": case.block, "workers": a.workers, "inmem_blocks": a.inmem_blocks,
            "oversampling": 10, "power_iterations": a.power_iterations, "space_blocks": a.space_blocks}
    res = {}
    for name in ("inmem", "exact", "randomized"):
        if name in a.skip.split(","):
            continue
        print(f"  running {name} ...", flush=True)
        r = cm.run_worker(SCRIPT, [name, "--store", str(store), "--weights", str(wpath), "--opts", json.dumps(opts)],
                          timeout=7200)
        r["load_after"] = os.getloadavg()[0]
        res[name] = r
        print(f"    {name}: {r.get('seconds', float('nan')):.1f} s, peak RSS {r.get('peak_rss_mb', 0):.0f} MB, "
              f"status {r.get('status')}, load {r['load_after']:.2f}", flush=True)
    report(res, case, np.load(lpath), np.load(wpath))
    for line in cm.machine_lines():
        print(line)
    print(f"load    : load average {load0[0]:.2f} at start, {os.getloadavg()[0]:.2f} at end; "
          f"uptime: {os.popen('uptime').read().strip()}")
    for r in res.values():
        if r.get("modes_path"):
            Path(r["modes_path"]).unlink(missing_ok=True)
    if not a.keep:
        shutil.rmtree(root, ignore_errors=True)
        print(f"store {root} deleted")


def report(res: dict, case: Case, lam_exact: np.ndarray, w: np.ndarray) -> None:
    k = case.k
    print(f"\n{'method':12s} {'n_space':>10s} {'seconds':>9s} {'CPU s':>8s} {'GFLOP/s':>8s} {'GFLOP/CPU-s':>12s} "
          f"{'peak RSS MB':>12s}")
    rate = {}
    for name, r in res.items():
        if r.get("status") != "ok":
            print(f"{name:12s} failed: {r.get('error', '')[:200]}")
            continue
        fl = flops_exact(r["n_space"], r["m"], k)
        rate[name] = fl / r["seconds"] / 1e9
        shown = f"{rate[name]:8.2f}" if name != "randomized" else "     (-)"
        cpu = r.get("cpu_seconds", float("nan"))
        per_cpu = f"{fl / cpu / 1e9:12.2f}" if name != "randomized" else "         (-)"
        print(f"{name:12s} {r['n_space']:>10,d} {r['seconds']:9.1f} {cpu:8.1f} {shown} {per_cpu} "
              f"{r['peak_rss_mb']:12.0f}")
    if "inmem" in rate and "exact" in rate:
        print(f"exact chunked / in-memory flop rate: {rate['exact'] / rate['inmem']:.2f} (target >= 0.75)")
    if "exact" in res and res["exact"].get("status") == "ok":
        le = np.array(res["exact"]["eigenvalues"][:k])
        if res["exact"]["n_space"] == case.n_space:
            print(f"exact vs analytic spectrum (float32 data): max rel err over {k} eigenvalues "
                  f"{np.max(np.abs(le - lam_exact[:k]) / lam_exact[:k]):.2e}")
        if "randomized" in res and res["randomized"].get("status") == "ok":
            lr = np.array(res["randomized"]["eigenvalues"][:k])
            Me = np.load(res["exact"]["modes_path"])
            Mr = np.load(res["randomized"]["modes_path"])
            sw = np.sqrt(w[: Me.shape[0]])[:, None]
            s = np.linalg.svd((Me * sw).T @ (Mr * sw), compute_uv=False)
            print(f"randomized vs exact: max rel eigenvalue err {np.max(np.abs(lr - le) / le):.2e} (target 1e-6), "
                  f"sin of largest principal angle {np.sqrt(max(0.0, 1 - s.min() ** 2)):.2e}; time ratio "
                  f"randomized / exact {res['randomized']['seconds'] / res['exact']['seconds']:.3f} (target <= 0.2)")


if __name__ == "__main__":
    main()
