"""Speed and memory of the Blasius solver: direct stepping vs the fast LTI path.

Usage::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_solver.py [--quick]

Prints the machine, and per grid preset: unknowns, dt, factorisation time, seconds
per 1000 time units of direct Crank--Nicolson stepping and of the fast path
(impulse response + FFT convolution), the bytes of the factor read by one solve
per solve time (achieved bandwidth) next to a measured copy bandwidth, and the
wall time and peak memory of the learning + testing data of [1]
(45,000 + 12,000 time units, snapshots every 5). Side by side: a solve, a solve of two
right-hand sides and a step of two columns on one core, on two threads and on two cores
(the second half of each solve in a fork), against the factor's bytes over the read
bandwidth of one core and of two. ``--quick`` runs the quick preset only.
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


def _read_bandwidth_into(queue, nbytes: int, seconds: float) -> None:
    n = int(np.sqrt(nbytes / 8))
    a, x = np.ones((n, n)), np.ones(n)
    a @ x
    best, t_end = np.inf, time.perf_counter() + seconds
    while time.perf_counter() < t_end:
        t0 = time.perf_counter()
        a @ x
        best = min(best, time.perf_counter() - t0)
    queue.put(a.nbytes / best / 1e9)


def read_bandwidth_two(nbytes: int = 200_000_000, seconds: float = 4.0) -> float:
    """Sum of the read bandwidths of two processes running :func:`read_bandwidth`'s dgemv at
    once, GB/s: the floor of a solve whose two halves run on two cores."""
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    q = ctx.Queue()
    procs = [ctx.Process(target=_read_bandwidth_into, args=(q, nbytes, seconds)) for _ in range(2)]
    for pr in procs:
        pr.start()
    got = [q.get() for _ in procs]
    for pr in procs:
        pr.join()
    return float(sum(got))


#: how the two halves of a solve run: (label, threads, the second half in a fork)
SOLVE_MODES = (("one core", 1, False), ("two threads", 2, False), ("two cores (fork)", 2, True))


def bench_modes(cn: CrankNicolson, system, repeat: int = 20) -> list[dict]:
    """One solve, a solve of two right-hand sides and a Crank--Nicolson step of two columns (w and
    u, as the impulse responses are stepped) in each of :data:`SOLVE_MODES`, side by side."""
    lu = cn.lu
    rng = np.random.default_rng(0)
    rhs1, rhs2 = rng.standard_normal(system.n), rng.standard_normal((system.n, 2))
    psi = np.stack([system.F_w, system.B_u], axis=1)
    rows, ref = [], None
    for label, threads, fork in SOLVE_MODES:
        lu.close()
        lu.parallel, lu.use_process = threads == 2, fork
        times = {}
        for name, f in (("solve", lambda: lu.solve(rhs1)), ("solve2", lambda: lu.solve_columns(rhs2)),
                        ("step2", lambda: cn.step(psi))):
            f()
            best = np.inf
            for _ in range(repeat):
                t0 = time.perf_counter()
                f()
                best = min(best, time.perf_counter() - t0)
            times[name] = best
        x = lu.solve_columns(rhs2)
        same = True if ref is None else bool(np.array_equal(x, ref))
        ref = x if ref is None else ref
        rows.append(dict(mode=label, solve_ms=1e3 * times["solve"], solve2_ms=1e3 * times["solve2"],
                         step2_ms=1e3 * times["step2"], same_bits=same))
    lu.close()
    return rows


def peak_rss_gb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6


def bench(grid: str, workdir: Path, full_data: bool = True) -> dict:
    cfg = Config(grid=grid, impulse_cache=str(workdir / "cache"))
    t0 = time.perf_counter()
    system = build_system(cfg)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    cn = CrankNicolson(system, system.grid.dt_internal, threads=1)  # one core first, then side by side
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
    out["modes"] = bench_modes(cn, system)
    cn.lu.close()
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
    read_bw2 = read_bandwidth_two()
    print(f"machine: {cpu_model()}, {os.cpu_count()} cores; copy bandwidth "
          f"{copy_bandwidth():.1f} GB/s (read+write, numpy copy of 400 MB); read bandwidth "
          f"{read_bw:.1f} GB/s (dgemv over a 400 MB matrix), {read_bw2:.1f} GB/s on two cores at once; "
          f"load average {os.getloadavg()[0]:.2f}")
    grids = ["quick"] if args.quick else ["quick", "paper"]
    rows = []
    try:
        for g in grids:
            r = bench(g, work, full_data=not args.solve_only)
            rows.append(r)
            print(f"\n[{g}] unknowns {r['unknowns']:,}  dt {r['dt']}  build {r['t_build']:.1f} s  "
                  f"factor {r['t_factor']:.1f} s ({r['factor_mb']:.0f} MB)")
            floor = r["factor_mb"] / 1e3 / read_bw * 1e3
            print(f"  one core: one solve {r['t_solve_ms']:.1f} ms -> {r['bw_gbs']:.1f} GB/s of factor read; floor (factor / "
                  f"read bandwidth) {floor:.1f} ms, solve / floor {r['t_solve_ms'] / floor:.2f}")
            print(f"  two right-hand sides (w and u, solve_columns) {r['t_solve2_ms']:.1f} ms = "
                  f"{r['t_solve2_ms'] / r['t_solve_ms']:.2f} x one solve")
            floor2 = r["factor_mb"] / 1e3 / read_bw2 * 1e3
            print(f"  side by side (best of 20; floor on two cores {floor2:.1f} ms):")
            print("  | solve runs on | one solve ms | two right-hand sides ms | CN step of w and u ms | "
                  "step / floor | bits as one core |")
            print("  |---|---|---|---|---|---|")
            for m in r["modes"]:
                fl = floor if m["mode"] == "one core" else floor2
                print(f"  | {m['mode']} | {m['solve_ms']:.1f} | {m['solve2_ms']:.1f} | {m['step2_ms']:.1f} | "
                      f"{m['step2_ms'] / fl:.2f} | {'same' if m['same_bits'] else 'DIFFERENT'} |")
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
