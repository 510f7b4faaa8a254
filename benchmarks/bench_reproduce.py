"""The whole paper from an empty cache: wall time of ``python -m dynobs.reproduce``, step by step.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_reproduce.py [--grid paper] [--keep DIR]

Runs the reproduction into a new directory with a new, empty cache (``data.cache_dir`` inside
it), so every impulse response, dataset and POD basis is computed; prints the machine, the
load average before and after, and a table of each step's wall time (steps run two at a time,
so the total is less than their sum) with the CPU time of the whole. The directory is removed
at the end unless ``--keep`` names it.
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def machine() -> str:
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    return f"{cpu}; {os.cpu_count()} cores; {mem:.0f} GiB; Python {platform.python_version()}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", default="paper", choices=["quick", "paper"])
    ap.add_argument("--keep", type=Path, default=None, help="directory to run in and keep (default: a temporary one)")
    a = ap.parse_args()
    out = a.keep or Path(tempfile.mkdtemp(prefix="bench_reproduce_"))
    if (out / "cache").exists():
        raise SystemExit(f"{out / 'cache'} exists: the benchmark needs an empty cache")
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    print(f"machine: {machine()}")
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "dynobs.reproduce", "--grid", a.grid, "--out", str(out / "paper"),
                           f"data.cache_dir={out / 'cache'}"], cwd=ROOT, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    cpu = resource.getrusage(resource.RUSAGE_CHILDREN)
    steps = re.findall(r"^== (\w+): exit (-?\d+) after (\d+) s$", proc.stdout, flags=re.M)
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    print("\n| step | exit | wall s |\n|---|---|---|")
    for name, rc, seconds in steps:
        print(f"| {name} | {rc} | {seconds} |")
    print(f"| **all** (two at a time) | {proc.returncode} | {wall:.0f} ({wall / 60:.1f} min) |")
    print(f"\nCPU time of the reproduction: {cpu.ru_utime + cpu.ru_stime:.0f} s; report: {out / 'paper' / 'report.md'}")
    if proc.returncode != 0:
        print(proc.stdout[-3000:], proc.stderr[-3000:], sep="\n")
    if a.keep is None:
        shutil.rmtree(out, ignore_errors=True)
    return proc.returncode


if __name__ == "__main__":
    raise SystemExit(main())
