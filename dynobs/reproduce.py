"""Reproduce the paper with one command and write one report.

    python -m dynobs.reproduce                    # paper grid: stability, §4, both Figure 10 panels, §5, §6
    python -m dynobs.reproduce --grid quick       # the same on the quick grid
    python -m dynobs.reproduce --no-sweeps        # without the Figure 10 sweeps

Each step is an ordinary run of ``python -m dynobs.run`` (its own run directory, metrics,
recording and results-table row) under ``outputs/paper/<date>_<time>/``; the report
``report.md`` there puts every number of the paper beside ours, with the run or sweep
it comes from. A step that fails is reported as such and the others still run.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

from .tracking.report import control_numbers, observer_numbers, stability_numbers, sweep_numbers, write_report

#: name -> (multirun?, overrides); the order is the paper's
STEPS = {
    "stability": (False, ["experiment=stability"]),
    "observer": (False, []),
    "fig10_nsnap": (True, ["+sweep=fig10_nsnap"]),
    "fig10_k": (True, ["+sweep=fig10_k"]),
    "compare": (False, ["experiment=compare_estimators"]),
    "control_energy": (False, ["experiment=control", "control=lqr_energy"]),
    "control_cp": (False, ["experiment=control", "control=lqr_cp"]),
}


def run_step(name: str, multirun: bool, overrides: list[str], out: Path, common: list[str]) -> tuple[Path, int]:
    """Run one step; returns (its directory, exit code)."""
    d = out / name
    key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
    cmd = [sys.executable, "-m", "dynobs.run", *(["-m"] if multirun else []), *overrides, *common, f"{key}={d}"]
    print(f"== {name}: {' '.join(cmd[2:])}", flush=True)
    t0 = time.perf_counter()
    rc = subprocess.run(cmd, env={**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}).returncode
    print(f"== {name}: exit {rc} after {time.perf_counter() - t0:.0f} s", flush=True)
    return d, rc


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m dynobs.reproduce", description=__doc__.split("\n\n")[0])
    ap.add_argument("--grid", default="paper", choices=["quick", "paper"], help="Blasius grid preset (solver.grid)")
    ap.add_argument("--no-sweeps", action="store_true", help="leave out the Figure 10 sweeps")
    ap.add_argument("--out", type=Path, default=None, help="directory of the reproduction (default outputs/paper/<now>)")
    ap.add_argument("overrides", nargs="*", help="extra overrides for every step, e.g. data.cache_dir=/scratch/cache")
    a = ap.parse_args(argv)
    out = a.out or Path("outputs/paper") / time.strftime("%Y-%m-%d_%H-%M-%S")
    out.mkdir(parents=True, exist_ok=True)
    common = [f"solver.grid={a.grid}", "progress=false", *a.overrides]
    steps = {k: v for k, v in STEPS.items() if not (a.no_sweeps and v[0])}
    dirs, failed = {}, []
    for name, (multirun, ov) in steps.items():
        extra = [] if name == "stability" else common
        dirs[name], rc = run_step(name, multirun, ov, out, extra if name != "stability" else ["progress=false"])
        if rc != 0:
            failed.append(name)
    numbers: dict = {}
    vg = None
    figures: list[Path] = []
    stab = dirs["stability"] / "metrics.json"
    if stab.exists() and json.loads(stab.read_text(encoding="utf-8")).get("status") == "ok":
        m = json.loads(stab.read_text(encoding="utf-8"))
        numbers.update(stability_numbers(m, str(dirs["stability"])))
        vg = m.get("group_velocity")
        figures += sorted(dirs["stability"].glob("fig*.png"))
    obs = dirs["observer"] / "metrics.json"
    if obs.exists() and json.loads(obs.read_text(encoding="utf-8")).get("status") == "ok":
        numbers.update(observer_numbers(json.loads(obs.read_text(encoding="utf-8")), str(dirs["observer"]), vg))
        figures += sorted(dirs["observer"].glob("fig*.png"))
    for name, key in (("fig10_nsnap", "ident.n_snap"), ("fig10_k", "pod.k")):
        if name in dirs and (dirs[name] / "summary.csv").exists():
            numbers.update(sweep_numbers(pd.read_csv(dirs[name] / "summary.csv"), key, str(dirs[name])))
            figures += sorted(dirs[name].glob("fig10_*.png"))
    for name in ("control_energy", "control_cp"):
        f = dirs.get(name, out / name) / "metrics.json"
        if f.exists():
            numbers.update(control_numbers(json.loads(f.read_text(encoding="utf-8")), str(dirs[name])))
            figures += sorted(dirs[name].glob("fig16_*.png"))
    notes = [f"Steps that did not finish: {', '.join(failed)} (see their run directories)."] if failed else []
    if "compare" in dirs and (dirs["compare"] / "report.md").exists():
        figures += sorted(dirs["compare"].glob("fig1[345]_*.png"))
        notes.append(f"§5, every estimator on the same testing run: the comparison table and the claims of §5 "
                     f"checked are in {dirs['compare'] / 'report.md'}.")
    report = write_report(out / "report.md", numbers, title=f"reproduction ({a.grid} grid)", figures=figures,
                          notes=notes)
    print(f"report: {report}")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
