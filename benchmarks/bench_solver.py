"""Speed and memory of the Blasius solver (issue 3): direct stepping vs the fast LTI path.

Usage::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_solver.py [--quick]

Prints the machine, and per grid preset: unknowns, dt, factorisation time, seconds
per 1000 time units of direct Crank--Nicolson stepping and of the fast path
(impulse response + FFT convolution), the bytes of the factor read by one solve
per solve time (achieved bandwidth) next to a measured copy bandwidth, and the
wall time and peak memory of the learning + testing data of [1]
(45,000 + 12,000 time units, snapshots every 5). ``--quick`` runs the quick
preset only.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from dynobs.solver.blasius import Config, CrankNicolson, build_system, simulate  # noqa: E402

T_LEARN, T_TEST = 45_000.0, 12_000.0


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


def copy_bandwidth(nbytes: int = 400_000_000, repeat: int = 5) -> float:
    """Best of ``repeat`` numpy copies of a large array, GB/s counting read + write."""
    a = np.ones(nbytes // 8)
    b = np.empty_like(a)
    np.copyto(b, a)
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        np.copyto(b, a)
        best = min(best, time.perf_counter() - t0)
    return 2 * a.nbytes / best / 1e9


def read_bandwidth(nbytes: int = 400_000_000, repeat: int = 5) -> float:
    """Best of ``repeat`` matrix--vector products (dgemv) over a ``nbytes`` matrix, GB/s read: the
    floor of a solve, which is a chain of such products over the factor's blocks."""
    n = int(np.sqrt(nbytes / 8))
    a = np.ones((n, n))
    x = np.ones(n)
    a @ x
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        a @ x
        best = min(best, time.perf_counter() - t0)
    return a.nbytes / best / 1e9


def peak_rss_gb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6


def bench(grid: str, workdir: Path, full_data: bool = True) -> dict:
    cfg = Config(grid=grid, impulse_cache=str(workdir / "cache"))
    t0 = time.perf_counter()
    system = build_system(cfg)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    cn = CrankNicolson(system, system.grid.dt_internal)
    t_factor = time.perf_counter() - t0
    psi = np.zeros(system.n)
    n_steps = 100
    psi = cn.step(psi, system.F_w)
    t0 = time.perf_counter()
    for _ in range(n_steps):
        psi = cn.step(psi)
    t_step = (time.perf_counter() - t0) / n_steps
    rhs = np.random.default_rng(0).standard_normal(system.n)
    t0 = time.perf_counter()
    for _ in range(20):
        cn.lu.solve(rhs)
    t_solve = (time.perf_counter() - t0) / 20
    rhs2 = np.random.default_rng(1).standard_normal((system.n, 2))  # w and u stepped together
    cn.lu.solve_columns(rhs2)
    t0 = time.perf_counter()
    for _ in range(20):
        cn.lu.solve_columns(rhs2)
    t_solve2 = (time.perf_counter() - t0) / 20
    # direct stepping per 1000 t.u. including the per-sample snapshot/sensor output
    t0 = time.perf_counter()
    for _ in range(20):
        system.snapshot(psi)
        system.sensors(psi)
    t_out = (time.perf_counter() - t0) / 20
    dt = system.grid.dt_internal
    direct_per_1000 = 1000 / dt * t_step + 1000 / cfg.dt * t_out
    out = dict(grid=grid, unknowns=system.n, dt=dt, t_build=t_build, t_factor=t_factor,
               factor_mb=cn.lu.nbytes / 1e6, t_solve_ms=1e3 * t_solve, t_solve2_ms=1e3 * t_solve2,
               bw_gbs=cn.lu.nbytes / t_solve / 1e9, direct_per_1000=direct_per_1000)
    del cn
    if full_data:
        t0 = time.perf_counter()
        simulate(cfg, n_time=int(T_LEARN / cfg.dt), rng=np.random.default_rng(1),
                 path=workdir / f"{grid}-learn", progress=False, system=system)
        t_learn = time.perf_counter() - t0
        t0 = time.perf_counter()
        simulate(cfg, n_time=int(T_TEST / cfg.dt), rng=np.random.default_rng(2),
                 path=workdir / f"{grid}-test", progress=False, system=system)
        t_test = time.perf_counter() - t0
        out.update(t_learn=t_learn, t_test=t_test, t_total=t_build + t_learn + t_test,
                   fast_per_1000=(t_learn + t_test) / ((T_LEARN + T_TEST) / 1000))
        shutil.rmtree(workdir / f"{grid}-learn", ignore_errors=True)
        shutil.rmtree(workdir / f"{grid}-test", ignore_errors=True)
    out["peak_gb"] = peak_rss_gb()
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="quick preset only")
    ap.add_argument("--workdir", default=None, help="scratch directory (default: a temp dir)")
    ap.add_argument("--solve-only", action="store_true", help="leave out the learning and testing data")
    args = ap.parse_args(argv)
    if os.environ.get("OMP_NUM_THREADS") != "1" or os.environ.get("OPENBLAS_NUM_THREADS") != "1":
        print("warning: set OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 (threaded BLAS is much slower here)")
    work = Path(args.workdir or tempfile.mkdtemp(prefix="bench_solver_"))
    work.mkdir(parents=True, exist_ok=True)
    read_bw = read_bandwidth()
    print(f"machine: {cpu_model()}, {os.cpu_count()} cores; copy bandwidth "
          f"{copy_bandwidth():.1f} GB/s (read+write, numpy copy of 400 MB); read bandwidth "
          f"{read_bw:.1f} GB/s (dgemv over a 400 MB matrix); load average {os.getloadavg()[0]:.2f}")
    grids = ["quick"] if args.quick else ["quick", "paper"]
    rows = []
    try:
        for g in grids:
            r = bench(g, work, full_data=not args.solve_only)
            rows.append(r)
            print(f"\n[{g}] unknowns {r['unknowns']:,}  dt {r['dt']}  build {r['t_build']:.1f} s  "
                  f"factor {r['t_factor']:.1f} s ({r['factor_mb']:.0f} MB)")
            floor = r["factor_mb"] / 1e3 / read_bw * 1e3
            print(f"  one solve {r['t_solve_ms']:.1f} ms -> {r['bw_gbs']:.1f} GB/s of factor read; floor (factor / "
                  f"read bandwidth) {floor:.1f} ms, solve / floor {r['t_solve_ms'] / floor:.2f}")
            print(f"  two right-hand sides (w and u, solve_columns) {r['t_solve2_ms']:.1f} ms = "
                  f"{r['t_solve2_ms'] / r['t_solve_ms']:.2f} x one solve")
            print(f"  direct stepping: {r['direct_per_1000']:.1f} s per 1000 time units")
            if "t_learn" in r:
                print(f"  fast path (impulse + FFT, incl. impulse response): "
                      f"{r['fast_per_1000']:.1f} s per 1000 time units")
                print(f"  learning 45,000 t.u.: {r['t_learn']:.1f} s (incl. impulse response); "
                      f"testing 12,000 t.u.: {r['t_test']:.1f} s; total with build "
                      f"{r['t_total']:.1f} s = {r['t_total'] / 60:.2f} min")
            print(f"  peak memory so far {r['peak_gb']:.2f} GB")
        print("\n| grid | unknowns | dt | s/1000 t.u. direct | s/1000 t.u. fast | GB/s solve | "
              "learn+test wall (s) | peak GB |")
        print("|---|---|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['grid']} | {r['unknowns']:,} | {r['dt']} | {r['direct_per_1000']:.1f} | "
                  f"{r.get('fast_per_1000', float('nan')):.1f} | {r['bw_gbs']:.1f} | "
                  f"{r.get('t_total', float('nan')):.0f} | {r['peak_gb']:.2f} |")
    finally:
        if args.workdir is None:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
