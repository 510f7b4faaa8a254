"""POD benchmark: 1500 snapshots x 96,000 values with non-uniform quadrature weights.

Compares, each in its own single-threaded subprocess capped at ``--limit-gb`` of
address space (``RLIMIT_AS``, so that a method that asks for too much fails with
``MemoryError`` instead of exhausting the shared machine):

* ``dynobs.pod.compute_pod`` (k = 90) on the float32 ``.npy`` memmap, as a
  ``(n_space, n_snap)`` transposed view (how ``Dataset.snapshots`` hands it over);
* the same on the snapshot matrix already in RAM (float32), as
  ``stages.get_pod`` does (it loads the selected snapshots first);
* a plain numpy method-of-snapshots floor: the whole matrix in float64,
  K = X^T W X by one float64 GEMM, ``eigh``, modes X V Lambda^-1/2;
* the economy SVD of W^1/2 X (numpy/LAPACK gesdd), the reference: it does not
  square the condition number;
* modred 2.1's ``compute_POD_arrays_direct_method`` and
  ``compute_POD_arrays_snaps_method`` with the weight vector.

The data: 2 velocity components on a 40 x 1200 (y, x) grid = 96,000 values per
snapshot, a sum of travelling waves (random-phase, slowly modulated, amplitudes
decaying with the wavenumber, each with its own wall-normal profile) plus white
noise, float32 on disk, time-major ``(n_snap, n_space)`` like ``snapshots.npy``
of a dynobs dataset, under ``outputs/bench/``. Weights: trapezoidal on a
stretched (tanh-clustered) wall-normal grid, times dx: they vary by ~40x.

Memory is reported as the extra over what the method is given (the memmap, or the
in-RAM float32 matrix): the peak of the process' anonymous memory (``RssAnon``
sampled every 2 ms; file-backed memmap pages are page cache, not allocations) and
the kernel's peak RSS (``VmHWM`` reset through ``/proc/self/clear_refs``, which
does count the mapped file pages), both as multiples of the float32 snapshot
matrix (576 MB).

Accuracy: against the SVD, relative error of each of the first 90 eigenvalues,
the W-norm error of each mode after sign alignment, and sin of the largest
principal angle between the two 90-dimensional mode subspaces (insensitive to
rotations inside near-degenerate pairs, which travelling waves produce).

``--out-of-core`` runs instead the out-of-core benchmark of :mod:`_pod_ooc` (a 20 GB zarr
store of a 3-D travelling wave packet: exact chunked POD on dask against the in-memory
path's flop rate, randomised POD against the exact one; its own options follow, e.g.
``--out-of-core --nx 20`` for a 2 GB case).

Run: ``python benchmarks/bench_pod.py`` (~2.5 minutes, the SVD reference alone
~65 s; ``--quick`` for a 300 x 19,200 case in ~20 s; ``--profile`` adds ~3
minutes: a step-by-step profile of ``compute_pod`` and end-to-end variants from
``_pod_proto.py``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path

for _k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_k, "1")  # before numpy is imported

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common as cm  # noqa: E402

SCRIPT = Path(__file__).resolve()


@dataclass(frozen=True)
class Case:
    n_snap: int = 1500
    nx: int = 1200
    ny: int = 40
    k: int = 90
    n_waves: int = 120  #: travelling waves (each gives ~2 POD modes)
    noise: float = 3e-3  #: white-noise std relative to the largest wave amplitude
    seed: int = 0

    @property
    def n_space(self) -> int:
        return 2 * self.nx * self.ny


FULL = Case()
QUICK = Case(n_snap=300, nx=600, ny=16, k=30, n_waves=40)


# --------------------------------------------------------------------------- data
def grid_weights(case: Case) -> np.ndarray:
    """Trapezoidal weights dx * dy_j on a tanh-stretched wall-normal grid, both components."""
    eta = np.linspace(0.0, 1.0, case.ny)
    y = 40.0 * (1.0 - np.tanh(2.5 * (1.0 - eta)) / np.tanh(2.5))  # clustered at the wall y = 0
    edges = np.concatenate([[y[0]], 0.5 * (y[1:] + y[:-1]), [y[-1]]])
    dy = np.diff(edges)
    dx = 800.0 / case.nx
    w = np.repeat(dy, case.nx) * dx  # (ny * nx,), C order (y, x)
    return np.concatenate([w, w]), y


def make_data(case: Case) -> tuple[Path, Path]:
    """Write the snapshots (float32 .npy, time-major) and weights once; reuse them afterwards."""
    tag = f"pod_{case.n_snap}x{case.n_space}_w{case.n_waves}_s{case.seed}"
    path, wpath = cm.OUT / f"{tag}.npy", cm.OUT / f"{tag}_weights.npy"
    if path.exists() and wpath.exists():
        return path, wpath
    cm.OUT.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(case.seed)
    w, y = grid_weights(case)
    x = np.linspace(0.0, 800.0, case.nx)
    t = 5.0 * np.arange(case.n_snap)
    # wave j: envelope a_j(t) cos(k_j x - om_j t + phi_j), profile f_j(y) for u, g_j(y) for v
    kw = rng.uniform(0.01, 0.5, case.n_waves)
    kw.sort()
    amp = np.exp(-kw / 0.06)
    om = 0.375 * kw * (1 + 0.1 * rng.standard_normal(case.n_waves))
    phi = rng.uniform(0, 2 * np.pi, case.n_waves)
    yc = rng.uniform(2.0, 12.0, case.n_waves)
    fu = (y[None, :] / yc[:, None]) * np.exp(1 - y[None, :] / yc[:, None])  # (n_waves, ny)
    fv = 0.3 * (y[None, :] / yc[:, None]) ** 2 * np.exp(-y[None, :] / yc[:, None])
    mod = np.cumsum(rng.standard_normal((case.n_waves, case.n_snap)), axis=1)  # slow amplitude modulation
    mod = 1.0 + 0.5 * np.tanh(0.05 * (mod - mod.mean(axis=1, keepdims=True)))
    # X = S @ T with S (n_space, 2 n_waves) spatial, T (2 n_waves, n_snap) temporal (cos/sin split)
    cx, sx = np.cos(kw[:, None] * x[None, :]), np.sin(kw[:, None] * x[None, :])  # (n_waves, nx)
    S = np.empty((case.n_space, 2 * case.n_waves), dtype=np.float32)
    half = case.nx * case.ny
    for j in range(case.n_waves):
        for c, (prof) in enumerate((fu[j], fv[j])):
            S[c * half : (c + 1) * half, 2 * j] = (prof[:, None] * cx[j][None, :]).ravel()
            S[c * half : (c + 1) * half, 2 * j + 1] = (prof[:, None] * sx[j][None, :]).ravel()
    arg = om[:, None] * t[None, :] - phi[:, None]
    T = np.empty((2 * case.n_waves, case.n_snap), dtype=np.float32)
    T[0::2] = amp[:, None] * mod * np.cos(arg)  # cos(kx - wt + phi) = cos kx cos(wt - phi) + sin kx sin(wt - phi)
    T[1::2] = amp[:, None] * mod * np.sin(arg)
    tmp = path.with_suffix(".partial.npy")
    out = np.lib.format.open_memmap(tmp, mode="w+", dtype=np.float32, shape=(case.n_snap, case.n_space))
    step = 100
    for i in range(0, case.n_snap, step):
        block = (S @ T[:, i : i + step]).T  # (step, n_space)
        block += case.noise * amp[0] * rng.standard_normal(block.shape, dtype=np.float32)
        out[i : i + step] = block
    out.flush()
    del out
    np.save(wpath, w)
    tmp.replace(path)
    return path, wpath


# --------------------------------------------------------------------------- memory sampler
class AnonPeak:
    """Peak anonymous RSS (RssAnon) of this process, sampled every ``dt`` seconds in a thread."""

    def __init__(self, dt: float = 0.002) -> None:
        self.dt, self.peak, self._stop = dt, 0, threading.Event()
        self.base = self.read()

    @staticmethod
    def read() -> int:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("RssAnon:"):
                    return int(line.split()[1]) * 1024
        return 0

    def __enter__(self) -> AnonPeak:
        try:  # return freed heap memory to the OS, so that reuse of earlier buffers does not hide allocations
            import ctypes

            ctypes.CDLL("libc.so.6").malloc_trim(0)
        except (OSError, AttributeError):
            pass
        self.peak = self.base = self.read()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()
        return self

    def _run(self) -> None:
        while not self._stop.is_set():
            self.peak = max(self.peak, self.read())
            time.sleep(self.dt)

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._t.join()
        self.peak = max(self.peak, self.read())


# --------------------------------------------------------------------------- methods
def pod_dynobs(Xmm, w, k, opts):
    from dynobs.pod import compute_pod

    X = Xmm.T if not opts.get("in_ram") else opts["_X"].T
    pod = compute_pod(X, w, k, chunk=int(opts.get("chunk", 8192)))
    return pod.eigenvalues[:k], pod.modes


def pod_numpy_snapshots(Xmm, w, k, opts):
    """The floor: everything in float64, one GEMM, eigh."""
    m = Xmm.shape[0]
    X = np.asarray(Xmm, dtype=np.float64)  # (m, n_space)
    K = (X * w) @ X.T / m  # float64 GEMM
    lam, V = np.linalg.eigh(K)
    lam, V = lam[::-1][:k], V[:, ::-1][:, :k]
    modes = X.T @ (V / np.sqrt(m * lam))
    return lam, modes


def pod_svd(Xmm, w, k, opts):
    """Economy SVD of W^1/2 X (LAPACK gesdd): the reference."""
    m = Xmm.shape[0]
    sw = np.sqrt(w)
    A = np.asarray(Xmm, dtype=np.float64).T * sw[:, None]  # (n_space, m)
    U, s, _ = np.linalg.svd(A, full_matrices=False, compute_uv=True)
    return s[:k] ** 2 / m, U[:, :k] / sw[:, None]


def pod_modred(Xmm, w, k, opts):
    import modred

    m = Xmm.shape[0]
    fn = modred.compute_POD_arrays_direct_method if opts["how"] == "direct" else modred.compute_POD_arrays_snaps_method
    res = fn(Xmm.T, mode_indices=list(range(k)), inner_product_weights=w)
    return np.asarray(res.eigvals)[:k] / m, np.asarray(res.modes)


REPEAT = {"dynobs": 2, "numpy": 2}  #: timed runs (best reported); memory from the first
METHODS = {"dynobs": pod_dynobs, "numpy": pod_numpy_snapshots, "svd": pod_svd, "modred": pod_modred}


def worker(name: str, data: str, weights: str, k: int, opts: dict, result: str) -> None:
    """One method in its own process: time, memory, then save eigenvalues and modes for comparison."""
    import scipy.linalg  # noqa: F401

    if name == "modred":
        import modred  # noqa: F401
    if name == "dynobs":
        import dynobs.pod  # noqa: F401
    Xmm = np.load(data, mmap_mode="r")
    w = np.load(weights)
    out: dict = {"method": name, "opts": dict(opts)}
    if opts.get("in_ram"):
        opts["_X"] = np.array(Xmm)  # the float32 snapshot matrix in RAM, before the measurement
    base_rss = cm.reset_peak()
    t = time.perf_counter()
    try:
        with AnonPeak() as ap:
            lam, modes = METHODS[name](Xmm, w, k, opts)
        out["time_s"] = time.perf_counter() - t
        out["extra_hwm_mb"] = cm.peak_mb() - base_rss
        for _ in range(REPEAT.get(name, 1) - 1):  # best of REPEAT: the two cores are shared
            del modes
            t = time.perf_counter()
            lam, modes = METHODS[name](Xmm, w, k, opts)
            out["time_s"] = min(out["time_s"], time.perf_counter() - t)
        tag = f"{name}_{'_'.join(f'{a}{b}' for a, b in sorted(opts.items()) if not a.startswith('_'))}"
        mpath = cm.OUT / f"podmodes_{tag}.npy"
        np.save(mpath, np.ascontiguousarray(modes, dtype=np.float64))
        out["eigenvalues"] = [float(v) for v in lam]
        out["modes_path"] = str(mpath)
        out["status"] = "ok"
    except MemoryError as exc:
        out.update(status="MemoryError", error=f"MemoryError: {exc}"[:200], time_s=time.perf_counter() - t)
    except Exception as exc:
        out.update(status="failed", error=f"{type(exc).__name__}: {exc}"[:200], time_s=time.perf_counter() - t)
    out["extra_anon_mb"] = (ap.peak - ap.base) / 1e6
    out.setdefault("extra_hwm_mb", cm.peak_mb() - base_rss)
    cm.write_result(result, out)


# --------------------------------------------------------------------------- profile
def profile(data: str, weights: str, k: int, result: str) -> None:
    """compute_pod step by step (the same calls), then end-to-end variants (``_pod_proto.py``)."""
    import scipy.linalg as sla

    Xmm = np.load(data, mmap_mode="r")
    w = np.load(weights)
    X = Xmm.T
    n_space, m = X.shape
    sw = np.sqrt(w)
    out: dict = {}
    # the dynobs implementation, step by step (same calls as dynobs.pod.compute_pod)
    chunk = 8192
    t0 = time.perf_counter()
    K = np.zeros((m, m))
    t_read = t_syrk = 0.0
    for i in range(0, n_space, chunk):
        ta = time.perf_counter()
        Xc = np.asarray(X[i : i + chunk], dtype=np.float64) * sw[i : i + chunk, None]
        tb = time.perf_counter()
        K = sla.blas.dsyrk(1.0, Xc, beta=1.0, c=K, trans=1, lower=0, overwrite_c=1)
        t_read += tb - ta
        t_syrk += time.perf_counter() - tb
    K = np.triu(K) + np.triu(K, 1).T
    K /= m
    out["dynobs 1 read+convert+weight chunks (memmap)"] = t_read
    out["dynobs 1 dsyrk"] = t_syrk
    t1 = time.perf_counter()
    lam, V = np.linalg.eigh(K)
    out["dynobs 2 eigh (m x m)"] = time.perf_counter() - t1
    order = np.argsort(lam)[::-1]
    lam, V = lam[order], V[:, order]
    Tm = V[:, :k] / np.sqrt(m * lam[:k])
    t2 = time.perf_counter()
    Phi = np.empty((n_space, k))
    for i in range(0, n_space, chunk):
        Phi[i : i + chunk] = np.asarray(X[i : i + chunk], dtype=np.float64) @ Tm
    out["dynobs 3 modes pass (read + GEMM)"] = time.perf_counter() - t2
    out["dynobs total"] = time.perf_counter() - t0
    t = time.perf_counter()
    np.linalg.eigvalsh(K)
    sla.eigh(K, subset_by_index=[m - k, m - 1], driver="evr")
    out["eigvalsh + eigh(subset k, evr) instead of step 2"] = time.perf_counter() - t
    del Phi, V, Tm, K
    # end-to-end variants, two interleaved rounds (the cores are shared: min of the two)
    import _pod_proto as pp

    from dynobs.pod import compute_pod

    ref = compute_pod(X, w, k)
    variants = {
        "dynobs compute_pod chunk=2048": lambda: compute_pod(X, w, k, chunk=2048),
        "dynobs compute_pod chunk=8192 (default)": lambda: compute_pod(X, w, k, chunk=8192),
        "dynobs compute_pod chunk=32768": lambda: compute_pod(X, w, k, chunk=32768),
        "proto buffer, dsyrk, f64": lambda: pp.compute_pod_fast(X, w, k, kernel="syrk"),
        "proto buffer, dgemm, f64": lambda: pp.compute_pod_fast(X, w, k, kernel="gemm"),
        "proto buffer, dgemm, f64, eig subset": lambda: pp.compute_pod_fast(X, w, k, kernel="gemm", eig="subset"),
        "proto buffer, dgemm, f64, chunk=2048, subset": lambda: pp.compute_pod_fast(
            X, w, k, chunk=2048, kernel="gemm", eig="subset"),
        "proto time-major blocks, dgemm, f64, subset": lambda: pp.compute_pod_fast(
            X, w, k, kernel="gemm", eig="subset", layout="auto"),
        "proto time-major blocks, chunk=2048, dgemm, f64, subset": lambda: pp.compute_pod_fast(
            X, w, k, chunk=2048, kernel="gemm", eig="subset", layout="auto"),
        "proto time-major blocks, sgemm, f32, subset": lambda: pp.compute_pod_fast(
            X, w, k, kernel="gemm", dtype=np.float32, eig="subset", layout="auto"),
        "proto buffer, ssyrk, f32, eig subset": lambda: pp.compute_pod_fast(
            X, w, k, kernel="syrk", dtype=np.float32, eig="subset"),
        "proto buffer, sgemm, f32, eig subset": lambda: pp.compute_pod_fast(
            X, w, k, kernel="gemm", dtype=np.float32, eig="subset"),
    }
    best = {key: np.inf for key in variants}
    anon = {}
    errs = {}
    for _ in range(2):
        for key, fn in variants.items():
            with AnonPeak() as apk:
                t = time.perf_counter()
                r = fn()
                best[key] = min(best[key], time.perf_counter() - t)
            anon[key] = (apk.peak - apk.base) / 1e6
            e_l = float(np.max(np.abs(r.eigenvalues[:k] - ref.eigenvalues[:k]) / ref.eigenvalues[:k]))
            sw_ = np.sqrt(w)[:, None]
            d = np.einsum("ij,ij->j", r.modes * sw_, ref.modes * sw_)
            e_m = float(np.max(np.linalg.norm((r.modes - np.sign(d) * ref.modes) * sw_, axis=0)))
            errs[key] = (e_l, e_m)
            del r
    for key in variants:
        out[f"e2e {key}"] = (f"{best[key]:6.2f} s  +anon {anon[key]:5.0f} MB ({anon[key] * 1e6 / (4 * X.size):.2f} X32)"
                             f"  vs dynobs: eig {errs[key][0]:.1e}, modes {errs[key][1]:.1e}")
    cm.write_result(result, out)


# --------------------------------------------------------------------------- driver
def compare(lam, modes_path, lam_ref, modes_ref, w) -> dict:
    lam = np.asarray(lam)
    k = min(lam.size, lam_ref.size)
    e_lam = np.abs(lam[:k] - lam_ref[:k]) / lam_ref[:k]
    Phi = np.load(modes_path, mmap_mode="r")
    sw = np.sqrt(w)[:, None]
    A, B = np.asarray(Phi[:, :k]) * sw, modes_ref[:, :k] * sw  # W^1/2 Phi: orthonormal columns
    dots = np.einsum("ij,ij->j", A, B)
    e_mode = np.linalg.norm(A - np.sign(dots) * B, axis=0)
    # sin of the largest principal angle between the subspaces
    Qa, _ = np.linalg.qr(A)
    Qb, _ = np.linalg.qr(B)
    sin_max = float(np.linalg.norm(Qb - Qa @ (Qa.T @ Qb), 2))  # ||(I - P_a) Q_b||_2 = sin(largest angle)
    return {"eig_err_max": float(e_lam.max()), "eig_err_med": float(np.median(e_lam)),
            "mode_err_max": float(e_mode.max()), "mode_err_med": float(np.median(e_mode)), "sin_angle": sin_max}


def main() -> None:
    if "--out-of-core" in sys.argv:
        import _pod_ooc

        return _pod_ooc.main([x for x in sys.argv[1:] if x != "--out-of-core"])
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--profile", action="store_true", help="also profile compute_pod and its prototypes (~2 min)")
    ap.add_argument("--profile-only", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--limit-gb", type=float, default=12.0, help="RLIMIT_AS of every worker")
    ap.add_argument("--skip", default="", help="comma-separated methods to skip (dynobs,numpy,svd,modred)")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    ap.add_argument("--data", help=argparse.SUPPRESS)
    ap.add_argument("--weights", help=argparse.SUPPRESS)
    ap.add_argument("--k", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--opts", default="{}", help=argparse.SUPPRESS)
    ap.add_argument("--result", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker == "profile":
        return profile(a.data, a.weights, a.k, a.result)
    if a.worker:
        return worker(a.worker, a.data, a.weights, a.k, json.loads(a.opts), a.result)

    t_start = time.perf_counter()
    load0 = os.getloadavg()
    case = QUICK if a.quick else FULL
    skip = {s for s in a.skip.split(",") if s}
    t = time.perf_counter()
    path, wpath = make_data(case)
    t_data = time.perf_counter() - t
    Xmm = np.load(path, mmap_mode="r")
    w = np.load(wpath)
    nbytes32 = Xmm.size * 4
    # warm the page cache so that every method reads the file from memory
    t = time.perf_counter()
    for i in range(0, Xmm.shape[0], 100):
        np.asarray(Xmm[i : i + 100]).sum()
    t_warm = time.perf_counter() - t
    print(f"data: {path.name}: {Xmm.shape[0]} snapshots x {Xmm.shape[1]} values, float32 time-major memmap "
          f"({nbytes32 / 1e6:.0f} MB; made/reused in {t_data:.1f} s, page cache warmed in {t_warm:.1f} s); "
          f"weights {w.min():.3g} .. {w.max():.3g} (ratio {w.max() / w.min():.0f}); k = {case.k}")
    lim = int(a.limit_gb * 1e9)
    if a.profile_only:
        skip |= {"svd", "dynobs", "numpy", "modred"}
        a.profile = True
    runs = []
    if "svd" not in skip:
        runs.append(("svd", {}, "economy SVD of W^1/2 X, float64 (reference)"))
    if "dynobs" not in skip:
        runs += [("dynobs", {"chunk": 8192}, "compute_pod, memmap input, chunk=8192"),
                 ("dynobs", {"chunk": 8192, "in_ram": True}, "compute_pod, float32 input in RAM (as get_pod)")]
    if "numpy" not in skip:
        runs.append(("numpy", {}, "method of snapshots, float64 GEMM + eigh"))
    if "modred" not in skip:
        runs += [("modred", {"how": "direct"}, "compute_POD_arrays_direct_method, weights"),
                 ("modred", {"how": "snaps"}, "compute_POD_arrays_snaps_method, weights")]
    results = []
    for name, opts, label in runs:
        print(f"  running {name:7s} {label} ...", flush=True)
        r = cm.run_worker(SCRIPT, [name, "--data", str(path), "--weights", str(wpath), "--k", str(case.k),
                                   "--opts", json.dumps(opts)], timeout=900, limit_bytes=lim)
        results.append((name, opts, label, r))
    ref = next((r for n, _, _, r in results if n == "svd" and r.get("status") == "ok"), None)
    if ref is None:  # fall back to dynobs as the reference
        ref = next((r for n, _, _, r in results if r.get("status") == "ok"), None)
    if ref is not None:
        report(results, ref, case, w, nbytes32, a.limit_gb)
    for line in cm.machine_lines():
        print(line)
    print(f"load    : load average {load0[0]:.2f} at start, {os.getloadavg()[0]:.2f} at end (2 shared cores); "
          f"total {time.perf_counter() - t_start:.0f} s")
    if a.profile:
        print("\nprofile of dynobs.pod.compute_pod (single-threaded worker):")
        r = cm.run_worker(SCRIPT, ["profile", "--data", str(path), "--weights", str(wpath), "--k", str(case.k)],
                          timeout=900, limit_bytes=lim)
        for key, v in r.items():
            if key in ("log_tail", "wall_process_s", "peak_rss_mb"):
                continue
            print(f"  {key:48s} {v * 1e3:.0f} ms" if isinstance(v, float) else f"  {key:48s} {v}")
    for _, _, _, r in results:
        if r.get("modes_path"):
            Path(r["modes_path"]).unlink(missing_ok=True)


def report(results, ref, case, w, nbytes32, limit_gb) -> None:
    lam_ref = np.asarray(ref["eigenvalues"])
    modes_ref = np.load(ref["modes_path"])
    rows = []
    for name, opts, label, r in results:
        row = dict(method=name, settings=label, time_s=r.get("time_s"), status=r.get("status"))
        if r.get("error"):
            row["status"] = r["error"][:90]
        for key in ("extra_anon_mb", "extra_hwm_mb"):
            if r.get(key) is not None:
                row[key] = r[key]
                row[key + "_x"] = r[key] * 1e6 / nbytes32
        row["rss"] = r.get("peak_rss_mb")
        if r.get("status") == "ok":
            row.update(compare(r["eigenvalues"], r["modes_path"], lam_ref, modes_ref, w))
        rows.append(row)
    lam = lam_ref / lam_ref[0]
    ii = sorted({10, 30, lam.size})
    print("\nreference spectrum: lambda_i/lambda_1 = " + ", ".join(f"{lam[i - 1]:.1e} (i={i})" for i in ii))
    print(cm.table(rows, [
        ("method", "method", ""), ("settings", "settings", ""), ("time_s", "time[s]", ".2f"),
        ("extra_anon_mb", "+anon[MB]", ".0f"), ("extra_anon_mb_x", "+anon/X32", ".2f"),
        ("extra_hwm_mb", "+RSS[MB]", ".0f"), ("extra_hwm_mb_x", "+RSS/X32", ".2f"), ("rss", "RSS[MB]", ".0f"),
        ("eig_err_max", "eig err max", ".1e"), ("mode_err_med", "mode err med", ".1e"),
        ("mode_err_max", "mode err max", ".1e"), ("sin_angle", "sin(angle)", ".1e"), ("status", "status", ""),
    ]))
    print(f"""
time[s]: best of 2 runs for dynobs and numpy, one run otherwise; single-threaded worker, page cache warm.
X32 = the float32 snapshot matrix ({nbytes32 / 1e6:.0f} MB).
+anon: peak anonymous memory (RssAnon sampled every 2 ms) minus that before the call: what the method allocates.
+RSS: peak RSS (VmHWM after /proc/self/clear_refs) minus RSS before the call; counts memmap pages read (page cache).
RSS: ru_maxrss of the worker (os.wait4). Every worker ran under RLIMIT_AS = {limit_gb:g} GB.
errors against the SVD: eigenvalues |dl|/l (first {case.k}); modes ||Phi - Phi_ref||_W per mode (median, max),
large for near-degenerate pairs; sin(angle): largest principal angle between the {case.k}-mode subspaces.""")
    (cm.OUT / f"pod_{case.n_snap}x{case.n_space}.json").write_text(
        json.dumps({"case": asdict(case), "rows": rows, "machine": cm.machine()}, default=str, indent=1))


if __name__ == "__main__":
    main()
