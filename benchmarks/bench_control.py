"""Speed of the §6 closed loop: the fast path on impulse-response convolutions against direct stepping.

Usage::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_control.py [--grid paper|quick]
        [--direct-time 100]

Needs the testing run and the actuator's impulse response of the grid (``python -m
dynobs.run experiment=control [solver.grid=quick]`` makes and caches them under
``outputs/cache``; this script computes what is missing, which costs minutes). Each
measurement runs in a fresh single-threaded process (``benchmarks/_common.py``). The
controller is an observer of the paper's size (k = 50, stable, gains scaled so that u
matters); the cost does not depend on its values.

* fast: the closed loop of the whole testing run (12,000 time units): the input sensor
  sample by sample (:func:`dynobs.control.closed_loop.close_loop`), then c_p, the POD
  coefficients and the energy of the full fields in the control window by FFT
  convolution (what ``task=control`` computes);
* direct: :func:`dynobs.solver.blasius.simulate_closed_loop` (Crank--Nicolson with the same
  controller in the loop) over ``--direct-time`` time units, extrapolated linearly.

Target: the fast closed loop of 12,000 time units in <= 60 s on one core.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks._common import machine_lines, run_worker, table, write_result  # noqa: E402

K_MODES = 50


def _setup(grid: str):
    from omegaconf import OmegaConf

    from dynobs.config import make_plan
    from tests.conftest import compose

    cfg = OmegaConf.to_object(compose(["experiment=control", f"solver.grid={grid}", "progress=false",
                                       f"data.cache_dir={Path(__file__).resolve().parents[1] / 'outputs' / 'cache'}"]))
    return cfg, make_plan(cfg)


def _controller(n_state: int, scale: float):
    from dynobs.control.closed_loop import Controller

    rng = np.random.default_rng(0)
    Q, _ = np.linalg.qr(rng.standard_normal((n_state, n_state)))
    A_s = 0.95 * Q
    return Controller(A_s, rng.standard_normal((n_state, 1)) / scale, 0.1 * rng.standard_normal((n_state, 1)),
                      0.05 * rng.standard_normal((1, n_state)))


def worker(args: argparse.Namespace) -> dict:
    from dynobs import pod as pod_mod
    from dynobs.control import closed_loop as cl
    from dynobs.control.window import restrict_window
    from dynobs.stages import get_run
    from dynobs.tasks.control import get_actuator_response

    cfg, plan = _setup(args.grid)
    root = Path(cfg.data.cache_dir)
    test = get_run(cfg, "test", cfg.data.seed_test, plan.n_test, root, G=0.0)
    ir = get_actuator_response(cfg, root)
    win = restrict_window(test.grid, test.weights, cfg.control.window)
    ctrl = _controller(K_MODES, float(np.abs(test.s).max()))
    if args.what == "fast":
        rng = np.random.default_rng(1)
        Phi = np.linalg.qr(rng.standard_normal((win.n_space, K_MODES)))[0] / np.sqrt(win.weights)[:, None]
        basis = pod_mod.POD(Phi, np.ones(K_MODES), win.weights)
        Y_open = rng.standard_normal((K_MODES, plan.n_test))
        t0 = time.perf_counter()
        H_Y = pod_mod.project(basis, np.asarray(win.restrict(ir.snapshots), dtype=float).T)
        t_h = time.perf_counter() - t0
        t0 = time.perf_counter()
        loop = cl.close_loop(ctrl, test.s, ir.signals["s"], 0)
        t_loop = time.perf_counter() - t0
        cl.add_response(test.sensors["cp"], ir.signals["cp"], loop.u)
        cl.add_response(Y_open, H_Y, loop.u)
        _, E = cl.window_energy(test.snapshot_data, ir.snapshots, loop.u, win.weights, win.mask)
        wall = time.perf_counter() - t0
        return {"what": "fast", "time_units": (plan.n_test - 1) * plan.dt, "wall_s": wall, "loop_s": t_loop,
                "h_Y_s": t_h, "u_rms": float(np.sqrt(np.mean(loop.u**2)))}
    from dynobs.control.closed_loop import ObserverController
    from dynobs.solver import blasius as bl

    n = int(round(args.direct_time / plan.dt)) + 1
    system = bl.build_system(cfg.solver)
    stepper = bl.CrankNicolson(system, system.grid.dt_internal)
    t0 = time.perf_counter()
    bl.simulate_closed_loop(cfg.solver, ObserverController(ctrl, 0), n_time=n,
                            rng=np.random.default_rng(cfg.data.seed_test), progress=False, system=system,
                            stepper=stepper)
    return {"what": "direct", "time_units": (n - 1) * plan.dt, "wall_s": time.perf_counter() - t0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--grid", default="paper", choices=["paper", "quick", "tiny"])
    ap.add_argument("--direct-time", type=float, default=100.0, help="time units of direct stepping")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--what", default="fast", help=argparse.SUPPRESS)
    ap.add_argument("--result", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        write_result(args.result, worker(args))
        return
    print("\n".join(machine_lines()))
    print(f"grid: {args.grid}; closed loop of the testing run (12,000 time units) with a k = {K_MODES} observer")
    rows = []
    for what in ("fast", "direct"):
        r = run_worker(Path(__file__), ["--grid", args.grid, "--direct-time", str(args.direct_time),
                                        "--what", what], timeout=4 * 3600)
        if r.get("status") != "ok":
            print(f"{what}: {r.get('status')} {r.get('error')}")
            continue
        r["per_1000"] = 1000.0 * r["wall_s"] / r["time_units"]
        r["for_12000"] = 12.0 * r["per_1000"]
        rows.append(r)
    print(table(rows, [("what", "method", ""), ("time_units", "time units", ".0f"), ("wall_s", "wall s", ".2f"),
                       ("per_1000", "s / 1000 units", ".2f"), ("for_12000", "s for 12,000 units", ".1f"),
                       ("peak_rss_mb", "peak RSS MB", ".0f")]))
    fast = next((r for r in rows if r["what"] == "fast"), None)
    direct = next((r for r in rows if r["what"] == "direct"), None)
    if fast:
        print(f"fast path: sample-by-sample loop {fast['loop_s']:.2f} s of {fast['wall_s']:.2f} s; "
              f"target <= 60 s for 12,000 units: {'met' if fast['wall_s'] <= 60 else 'MISSED'}")
    if fast and direct:
        print(f"ratio direct / fast per time unit: {direct['per_1000'] / fast['per_1000']:.0f}")


if __name__ == "__main__":
    main()
