"""Out-of-core POD benchmark (``python benchmarks/bench_pod.py --out-of-core``).

A synthetic 3-D flow: 2 velocity components on an (nz, ny, nx) grid, x and z periodic,
y stretched (tanh) with trapezoidal weights: n_space = 2 nz ny nx values per snapshot
(1.6e6 by default: 50 x 80 x 200), n_time snapshots (3,000) over one period T of a
travelling wave packet

    u(x, y, z, t) = sum_{kappa=1}^{R} A_kappa f_kappa(c, y, z) cos(kappa (x - 2 pi t / T) + phi_kappa),

A_kappa a Gaussian packet spectrum centred on kappa = 16, f_kappa a wall-normal profile
that depends on the wavenumber. Its POD spectrum is known: each wavenumber is a pair of
modes (cos and sin in x times f_kappa) of eigenvalue A_kappa^2 L_x S_kappa / 4, S_kappa the
weighted sum of f_kappa^2 over (c, y, z) (exact for R < nx / 2 and R < n_time / 2: the
discrete Fourier modes are orthogonal). R = 99: rank 198, a spectrum that decays like a
Gaussian in the wavenumber, lambda_100 / lambda_1 ~ 1e-3 and lambda_{l+1} / lambda_100 the
gap that sets the randomised POD's error; stored float32 as a zarr v3 array (n_time,
n_space), chunks (n_time, block), uncompressed, under ``outputs/bench/ooc/`` (deleted at
the end unless ``--keep``; float32 rounding puts a floor ~1e-15 lambda_1 under the spectrum).

Measured, each in its own process (peak RSS = ``ru_maxrss`` of that process; disk reads =
``read_bytes`` of ``/proc/self/io``, what did not come from the page cache):

* ``inmem``: ``dynobs.pod.compute_pod`` on the first ``--inmem-blocks`` space blocks held in
  RAM (float32, as ``stages.get_pod`` hands them over), single-threaded: the in-memory
  path's flop rate;
* ``exact``: ``dynobs.pod_chunked.compute_pod_chunked`` on the zarr store, dask threaded
  scheduler with ``--workers`` threads, k = 100;
* ``randomized``: ``dynobs.pod_chunked.randomized_pod`` (k = 100) for each
  ``precision:oversampling:power_iterations`` of ``--rand``, same store and scheduler.

Flops counted: exact n_space m^2 (K by syrk) + 2 n_space m k (modes); randomised
2 n_space m l (sketch) + 4 n_space m l per power iteration + 2 n_space m l + 2 n_space l^2
(Rayleigh-Ritz) + 2 n_space l k (modes). The eigen-decompositions are in the times, not in
the counts.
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
    n_waves: int = 99  #: R wavenumbers: 2R POD modes
    k: int = 100
    block: int = 16384  #: grid points per dask task
    zarr_chunk: int = 16384  #: grid points per zarr chunk (one chunk per task)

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
    za = zarr.create_array(str(path), shape=(case.n_time, case.n_space), chunks=(case.n_time, case.zarr_chunk),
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


def flops_randomized(n_space: int, m: int, k: int, l: int, q: int) -> float:
    return n_space * (2.0 * m * l * (2 + 2 * q) + 2.0 * l * l + 2.0 * l * k)


def disk_read_bytes() -> int:
    try:
        for line in Path("/proc/self/io").read_text().splitlines():
            if line.startswith("read_bytes:"):
                return int(line.split()[1])
    except OSError:
        pass
    return 0


def worker(name: str, store: str, wpath: str, opts: dict, result: str) -> None:
    import zarr

    from dynobs.pod import compute_pod
    from dynobs.pod_chunked import compute_pod_chunked, randomized_pod
    from dynobs.pod_dask import DaskRunner

    z = zarr.open_array(store, mode="r")
    w = np.load(wpath)
    k, block = opts["k"], opts["block"]
    out: dict = {"status": "ok"}
    cpu0, io0 = time.process_time(), disk_read_bytes()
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
                                 power_iterations=opts["power_iterations"], precision=opts["precision"],
                                 block=block, runner=runner)
        out["seconds"] = time.perf_counter() - t0
        out["n_space"] = z.shape[1]
        mp = Path(result).with_suffix(".modes.npy")
        np.save(mp, pod.modes[:, :k].astype(np.float32))  # float32: enough to compare the subspaces
        out["modes_path"] = str(mp)
    out["cpu_seconds"] = time.process_time() - cpu0  # all threads of the process
    out["disk_read_gb"] = (disk_read_bytes() - io0) / 1e9
    out["m"] = z.shape[0]
    out["eigenvalues"] = pod.eigenvalues[: k + 100].tolist()  # the randomised POD's: its l Ritz values
    out["load_avg"] = os.getloadavg()[0]
    Path(result).write_text(json.dumps(out))
    (cm.OUT / "ooc_results").mkdir(parents=True, exist_ok=True)
    (cm.OUT / "ooc_results" / f"{opts.get('tag', name)}.json").write_text(json.dumps(out))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description="out-of-core POD benchmark")
    ap.add_argument("--nx", type=int, default=Case.nx)
    ap.add_argument("--ny", type=int, default=Case.ny)
    ap.add_argument("--nz", type=int, default=Case.nz)
    ap.add_argument("--n-time", type=int, default=Case.n_time)
    ap.add_argument("--inmem-blocks", type=int, default=8, help="space blocks of the in-memory case")
    ap.add_argument("--space-blocks", type=int, default=0,
                    help="exact and randomized on the first N space blocks of the store only (0: all)")
    ap.add_argument("--rand", default="mixed:70:0,float32:70:0,float32:60:0,mixed:30:1",
                    help="randomised runs, comma-separated precision:oversampling:power_iterations")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--skip", default="", help="comma-separated: inmem, exact, randomized")
    ap.add_argument("--keep", action="store_true", help="keep the store (deleted at the end otherwise)")
    ap.add_argument("--exact-from", help="with --skip exact: the exact run's result (ooc_results/exact.json) of "
                    "an earlier run on the same store, to compare with (its time, eigenvalues; no modes)")
    ap.add_argument("--worker")
    ap.add_argument("--store")
    ap.add_argument("--weights")
    ap.add_argument("--opts", default="{}")
    ap.add_argument("--result")
    a = ap.parse_args(argv)
    if a.worker:
        return worker(a.worker, a.store, a.weights, json.loads(a.opts), a.result)
    case = Case(nx=a.nx, ny=a.ny, nz=a.nz, n_time=a.n_time)
    root = cm.OUT / "ooc"
    load0 = os.getloadavg()
    print(f"shared machine: 2 cores shared with other agents; uptime: {os.popen('uptime').read().strip()}")
    t = time.perf_counter()
    store, wpath, lpath = make_store(case, root)
    nbytes = case.n_time * case.n_space * 4
    print(f"data: {case.n_time} snapshots x {case.n_space:,} values ({case.nx} x {case.ny} x {case.nz} x 2), float32 "
          f"zarr, chunks ({case.n_time}, {case.zarr_chunk}), {case.block} points per task, {nbytes / 1e9:.1f} GB; "
          f"made/reused in "
          f"{time.perf_counter() - t:.0f} s", flush=True)
    base = {"k": case.k, "block": case.block, "workers": a.workers, "inmem_blocks": a.inmem_blocks,
            "space_blocks": a.space_blocks}
    runs = [("inmem", "inmem", dict(base)), ("exact", "exact", dict(base))]
    for spec in (x for x in a.rand.split(",") if x):
        prec, over, q = spec.split(":")
        runs.append((f"rand {prec} p={over} q={q}", "randomized",
                     {**base, "precision": prec, "oversampling": int(over), "power_iterations": int(q),
                      "tag": f"rand_{prec}_{over}_{q}"}))
    res = {}
    skip = set(a.skip.split(","))
    for label, name, opts in runs:
        if name in skip:
            continue
        print(f"  running {label} ... ({os.popen('uptime').read().strip()})", flush=True)
        r = cm.run_worker(SCRIPT, [name, "--store", str(store), "--weights", str(wpath), "--opts", json.dumps(opts)],
                          timeout=7200)
        r["load_after"], r["opts"], r["name"] = os.getloadavg()[0], opts, name
        res[label] = r
        print(f"    {label}: {r.get('seconds', float('nan')):.1f} s, CPU {r.get('cpu_seconds', float('nan')):.1f} s, "
              f"peak RSS {r.get('peak_rss_mb', 0):.0f} MB, disk read {r.get('disk_read_gb', float('nan')):.1f} GB, "
              f"status {r.get('status')}, load {r['load_after']:.2f}", flush=True)
    if "exact" in skip and a.exact_from:
        r = json.loads(Path(a.exact_from).read_text())
        r.update(status="ok", name="exact", opts=dict(base), modes_path=None)
        r.setdefault("peak_rss_mb", float("nan"))  # measured by the parent of that run
        res["exact"] = r
        print(f"  exact: from {a.exact_from} (an earlier run): {r['seconds']:.1f} s, CPU {r['cpu_seconds']:.1f} s, "
              f"load {r.get('load_avg', float('nan')):.2f} at its end", flush=True)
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
    ok = {lab: r for lab, r in res.items() if r.get("status") == "ok"}
    for lab, r in res.items():
        if r.get("status") != "ok":
            print(f"{lab}: failed: {r.get('error', '')[:300]}")
    ex = ok.get("exact")
    le = np.array(ex["eigenvalues"][:k]) if ex else None
    lam = lam_exact
    print(f"\nanalytic spectrum: lambda_100/lambda_1 = {lam[k - 1] / lam[0]:.2e}; gap lambda_(l+1)/lambda_100 = "
          + ", ".join(f"{lam[l] / lam[k - 1]:.1e} (l={l})" for l in (110, 130, 150, 170) if l < lam.size))
    print(f"\n{'method':26s} {'n_space':>10s} {'wall s':>8s} {'CPU s':>8s} {'GFLOP':>8s} {'GF/s':>6s} {'GF/CPU-s':>9s} "
          f"{'RSS MB':>7s} {'disk GB':>8s} {'eig err vs exact':>17s} {'vs analytic':>12s} {'sin angle':>10s} "
          f"{'wall/exact':>10s} {'CPU/exact':>10s}")
    rate, per_cpu, ritz_gap = {}, {}, {}
    for lab, r in ok.items():
        m, n = r["m"], r["n_space"]
        if r["name"] == "randomized":
            l = min(k + r["opts"]["oversampling"], m)
            fl = flops_randomized(n, m, k, l, r["opts"]["power_iterations"])
        else:
            fl = flops_exact(n, m, k)
        rate[lab], per_cpu[lab] = fl / r["seconds"] / 1e9, fl / r["cpu_seconds"] / 1e9
        lr = np.array(r["eigenvalues"][:k])
        e_ex = e_an = sin = w_ratio = c_ratio = float("nan")
        if n == case.n_space:
            e_an = float(np.max(np.abs(lr - lam[:k]) / lam[:k]))
        if ex and r["name"] == "randomized" and ex["n_space"] == n:
            e_ex = float(np.max(np.abs(lr - le) / le))
            if ex.get("modes_path"):
                Me, Mr = np.load(ex["modes_path"]), np.load(r["modes_path"])
                sw = np.sqrt(w[:n]).astype(np.float32)[:, None]  # float32: the angles are ~1e-4
                s = np.linalg.svd((Me * sw).T @ (Mr * sw), compute_uv=False)
                sin = float(np.sqrt(max(0.0, 1 - s.min() ** 2)))
            w_ratio, c_ratio = r["seconds"] / ex["seconds"], r["cpu_seconds"] / ex["cpu_seconds"]
        if r["name"] == "randomized":
            ritz_gap[lab] = r["eigenvalues"][l - 1] / r["eigenvalues"][k - 1]
        print(f"{lab:26s} {n:>10,d} {r['seconds']:8.1f} {r['cpu_seconds']:8.1f} {fl / 1e9:8.0f} {rate[lab]:6.2f} "
              f"{per_cpu[lab]:9.2f} {r['peak_rss_mb']:7.0f} {r.get('disk_read_gb', float('nan')):8.1f} "
              f"{e_ex:17.2e} {e_an:12.2e} {sin:10.2e} {w_ratio:10.3f} {c_ratio:10.3f}")
    for lab, g in ritz_gap.items():
        o = ok[lab]["opts"]
        print(f"{lab}: Ritz gap lambda~_l/lambda~_k = {g:.2e} (analytic lambda_(l+1)/lambda_k = "
              f"{lam[k + o['oversampling']] / lam[k - 1]:.2e}, q = {o['power_iterations']})")
    if "inmem" in rate and "exact" in rate:
        print(f"exact chunked / in-memory flop rate: {rate['exact'] / rate['inmem']:.2f} per wall second "
              f"({ok['exact']['opts']['workers']} threads against 1), {per_cpu['exact'] / per_cpu['inmem']:.2f} "
              "per CPU second (target >= 0.75)")
    print("eig err: max over the 100 leading eigenvalues of |lambda~ - lambda| / lambda (target 1e-6 against exact);"
          " sin angle: largest principal angle between the 100-mode subspaces; wall/exact, CPU/exact: time ratios "
          "(target <= 0.2)")


if __name__ == "__main__":
    main()
