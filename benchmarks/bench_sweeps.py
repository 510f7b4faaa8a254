"""Benchmark: both Figure 10 panels through the real multirun path, once the data exist.

    python benchmarks/bench_sweeps.py            # solver=blasius, paper grid (the issue's target)
    python benchmarks/bench_sweeps.py --quick    # solver=blasius, quick grid, 2 sections
    python benchmarks/bench_sweeps.py --solver ginzburg_landau

Step 0 runs one job to make sure the datasets and the POD cache exist (not
timed as part of the sweeps: "once the data exist"). Then each panel runs as
``python -m dynobs.run -m +sweep=...`` (joblib launcher, 2 processes) and the
script prints the wall time of each panel and the per-job time split read
from the jobs' metrics.json: load (data), POD/projection (cache read),
identification, oracle, validation, and the rest (process start, Hydra, imports,
artefacts), once for each way a job's process starts (``--starts fork,spawn``:
a fork of the launcher's worker, or a new interpreter), side by side.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def machine() -> str:
    cpu = "unknown CPU"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}; {os.cpu_count()} cores; Python {platform.python_version()}; numpy {np.__version__}"


def run(args: list[str], env: dict) -> float:
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "dynobs.run", *args], cwd=ROOT, env=env, check=False,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="quick grid, 2 sections, few points")
    ap.add_argument("--solver", default="blasius")
    ap.add_argument("--starts", default="fork,spawn",
                    help="how each job's process starts (DYNOBS_JOB_START), side by side: fork, spawn or both")
    a = ap.parse_args()
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    base = [f"solver={a.solver}"]
    if a.solver == "blasius":
        base.append(f"solver.grid={'quick' if a.quick else 'paper'}")
    if a.solver == "ginzburg_landau":
        base.append("pod.k=12")
    out = ROOT / "outputs" / "bench" / f"sweeps-{int(time.time())}"
    print(f"machine: {machine()}")
    t0 = run([*base, "tracking.rerun=false", "tracking.figures=false", f"hydra.run.dir={out}/warmup"], env)
    print(f"warm-up job (simulates/loads the data, builds the POD cache): {t0:.1f} s")
    panels = {"fig10_nsnap": [], "fig10_k": []}
    if a.quick:
        panels["fig10_nsnap"] = ["ident.n_snap=500,2000", "ident.section=0,1"]
        panels["fig10_k"] = ["pod.k=20,60" if a.solver != "ginzburg_landau" else "pod.k=6,12", "ident.section=0,1"]
    elif a.solver == "ginzburg_landau":
        panels["fig10_k"] = ["pod.k=2,4,6,8,10,12,14,16"]
    rows = []
    for start in a.starts.split(","):
        for name, extra in panels.items():
            d = out / f"{name}-{start}"
            wall = run(["-m", f"+sweep={name}", *base, *extra, f"hydra.sweep.dir={d}"],
                       {**env, "DYNOBS_JOB_START": start})
            jobs = [json.loads(p.read_text()) for p in d.glob("*/metrics.json")]
            ok = [j for j in jobs if j.get("status") == "ok"]
            split = {k: np.mean([j.get(f"seconds_{k}", 0.0) for j in ok]) if ok else float("nan")
                     for k in ("data", "pod", "ident", "oracle", "validation", "total")}
            rows.append((start, name, len(jobs), len(ok), wall, split))
    print()
    print(f"load average after the runs: {os.getloadavg()[0]:.2f}")
    print("| start | panel | jobs | ok | wall s | per 100 jobs s | per job: load | pod | ident | oracle | valid | "
          "in-job | outside the job (start, Hydra, artefacts) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for start, name, n, n_ok, wall, s in rows:
        outside = wall * 2 / max(n, 1) - s["total"]
        print(f"| {start} | {name} | {n} | {n_ok} | {wall:.1f} | {100 * wall / max(n, 1):.1f} | {s['data']:.2f} | "
              f"{s['pod']:.2f} | {s['ident']:.2f} | {s['oracle']:.2f} | {s['validation']:.2f} | {s['total']:.2f} | "
              f"{outside:.2f} |")
    print("(2 jobs at a time; per job: mean seconds inside the job, from its metrics.json; outside = 2 wall / jobs - "
          "in-job: process start, Hydra, imports, artefacts and the table row; target: 100 jobs in <= 60 s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
