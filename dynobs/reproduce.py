"""Reproduce the paper with one command and write one report.

    python -m dynobs.reproduce                    # paper grid: stability, §4, both Figure 10 panels, §5, §6
    python -m dynobs.reproduce --grid quick       # the same on the quick grid
    python -m dynobs.reproduce --no-sweeps        # without the Figure 10 sweeps
    python -m dynobs.reproduce --report-only --out DIR   # the report of DIR again (a sweep resumed)

Each step is an ordinary run of ``python -m dynobs.run`` (its own run directory, metrics,
recording and results-table row, its console output in ``<step>.log``) under
``outputs/paper/<date>_<time>/``; steps run two at a time (a Figure 10 sweep, whose jobs run
two at a time, alone), each once the steps whose cached data it needs are done; the report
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
import threading
import time
from pathlib import Path

import pandas as pd

from .sweep_jobs import die_with_parent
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


#: name -> the steps it needs first (their data in the cache); a sweep takes two cores, a run one
NEEDS = {"stability": (), "observer": (), "fig10_nsnap": ("observer",), "fig10_k": ("observer",),
         "compare": ("observer",), "control_energy": ("observer",), "control_cp": ("control_energy",)}


def start_step(name: str, multirun: bool, overrides: list[str], out: Path, common: list[str]) -> subprocess.Popen:
    """Start one step; its console output goes to ``<out>/<name>.log`` and, each line headed by
    ``[name]``, to this console. Returns its process."""
    d = out / name
    key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
    cmd = [sys.executable, "-m", "dynobs.run", *(["-m"] if multirun else []), *overrides, *common, f"{key}={d}"]
    print(f"== {name}: {' '.join(cmd[2:])}  (log: {out / (name + '.log')})", flush=True)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, encoding="utf-8",
                            errors="replace", env={**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"},
                            preexec_fn=die_with_parent)  # noqa: PLW1509 - a killed reproduction leaves no step running

    def forward() -> None:
        with open(out / f"{name}.log", "w", encoding="utf-8") as log:
            for line in proc.stdout:
                log.write(line)
                log.flush()
                print(f"[{name}] {line}", end="", flush=True)

    proc.forwarder = threading.Thread(target=forward, name=f"reproduce-{name}", daemon=True)
    proc.forwarder.start()
    return proc


def run_steps(steps: dict[str, tuple[bool, list[str]]], out: Path, common: list[str], *, cores: int = 2
              ) -> dict[str, tuple[Path, int]]:
    """Run the steps, as many at once as ``cores`` allows, each once the steps it needs are done (:data:`NEEDS`).

    Steps start in the paper's order as cores free up (a sweep, with its two parallel
    jobs, takes two); a step whose prerequisite failed still runs (it builds what it
    needs itself). Returns name -> (directory, exit code).
    """
    pending, running, done = list(steps), {}, {}
    while pending or running:
        free = cores - sum(min(cores, 2 if steps[n][0] else 1) for n in running)
        for name in list(pending):
            need = min(cores, 2 if steps[name][0] else 1)
            if need > free or any(d in pending or d in running for d in NEEDS.get(name, ()) if d in steps):
                continue
            extra = ["progress=false"] if name == "stability" else common
            running[name] = (start_step(name, *steps[name], out, extra), time.perf_counter())
            pending.remove(name)
            free -= need
        time.sleep(0.2)
        for name, (proc, t0) in list(running.items()):
            if proc.poll() is not None:
                if getattr(proc, "forwarder", None) is not None:
                    proc.forwarder.join(timeout=10)  # its last lines in the log
                del running[name]
                done[name] = (out / name, proc.returncode)
                print(f"== {name}: exit {proc.returncode} after {time.perf_counter() - t0:.0f} s", flush=True)
    return done


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m dynobs.reproduce", description=__doc__.split("\n\n")[0])
    ap.add_argument("--grid", default="paper", choices=["quick", "paper"], help="Blasius grid preset (solver.grid)")
    ap.add_argument("--no-sweeps", action="store_true", help="leave out the Figure 10 sweeps")
    ap.add_argument("--out", type=Path, default=None, help="directory of the reproduction (default outputs/paper/<now>)")
    ap.add_argument("--report-only", action="store_true",
                    help="run nothing: write the report of the reproduction in --out again (after a resumed sweep)")
    ap.add_argument("overrides", nargs="*", help="extra overrides for every step, e.g. data.cache_dir=/scratch/cache")
    a = ap.parse_args(argv)
    if a.report_only and (a.out is None or not a.out.is_dir()):
        ap.error("--report-only needs --out, the directory of an earlier reproduction")
    out = a.out or Path("outputs/paper") / time.strftime("%Y-%m-%d_%H-%M-%S")
    out.mkdir(parents=True, exist_ok=True)
    common = [f"solver.grid={a.grid}", "progress=false", *a.overrides]
    steps = {k: v for k, v in STEPS.items() if not (a.no_sweeps and v[0])}
    t0 = time.perf_counter()
    if a.report_only:
        ran = {name: (out / name, 0 if (out / name).is_dir() else 1) for name in steps}
    else:
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
        ran = run_steps(steps, out, common, cores=max(1, min(2, cores)))
        print(f"== all steps: {time.perf_counter() - t0:.0f} s", flush=True)
    dirs = {name: ran[name][0] for name in steps}
    failed = [name for name in steps if ran[name][1] != 0]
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
