"""Fault injection: damaged caches, killed runs, concurrent runs, read-only caches, bad input, sweeps.

    python benchmarks/fault_injection.py [--root <checkout>] [--workdir DIR] [--only WORD]

The faults of long sweeps (a full disk, damaged LQG gains, a killed multirun resumed, a
killed job, a damaged results table, a C locale, ...) are in ``fault_injection_sweeps.py``.

Each fault is applied to a copy of a clean cache (or to a run in flight), then
``python -m dynobs.run`` is run as a user would, and a clean follow-up run on the same
cache checks that nothing was left broken (no stale lock, no entry that fails forever).
The table says, per fault: what the user saw, the status the run recorded, whether the
result can be trusted (``ok`` only with the clean run's FIT, to the last bit), and what
the follow-up run got. Ginzburg–Landau for datasets and POD; the boundary layer on the
``tiny`` grid for impulse responses and for kills during a simulation. ``--root`` runs
the same battery against another checkout (e.g. an older commit), whose code is put on
``PYTHONPATH``; it needs ``unshare -m`` (root) for the read-only cases.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fault_injection_sweeps import sweep_battery

GL = ["solver=ginzburg_landau", "progress=false", "tracking.rerun=false", "tracking.figures=false"]
TINY = ["solver=blasius", "solver.grid=tiny", "data.learn_duration=15000", "data.test_duration=12000", "pod.k=30",
        "progress=false", "tracking.rerun=false", "tracking.figures=false"]


@dataclass
class Outcome:
    rc: int | None
    out: str
    err: str
    run_dir: Path
    metrics: dict = field(default_factory=dict)

    @property
    def status(self) -> str:
        st = self.metrics.get("status", "no metrics.json")
        if st == "running":
            pid = self.metrics.get("pid")
            try:
                os.kill(int(pid), 0)
            except (OSError, TypeError, ValueError):
                return "incomplete"
        return st

    @property
    def fit(self) -> float | None:
        return self.metrics.get("fit_energy")

    def saw(self) -> str:
        warn = [ln.split("] - ", 1)[-1] for ln in self.out.splitlines() if "[WARNING]" in ln]
        errs = [ln for ln in self.err.strip().splitlines() if "Warning" not in ln and ln.strip() and "build(" not in ln]
        resumed = [ln.split("] - ", 1)[-1] for ln in self.out.splitlines() if "resuming" in ln]
        if self.rc == 0:
            text = "; ".join(["ok", *(f"warning: {w}" for w in warn[:1]), *resumed[:1]])
        elif self.rc in (-9, 137):
            text = "(SIGKILL: no output)"
        else:
            text = f"exit {self.rc}: " + (errs[-1] if errs else "(no message)")
            if len(errs) > 1:
                text += f" [+{len(errs) - 1} more lines]"
        return text


class Lab:
    """Runs ``python -m dynobs.run`` from ``root`` with its own results table."""

    def __init__(self, root: Path, work: Path) -> None:
        self.root, self.work = root, work
        self.env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
                    "PYTHONPATH": str(root)}
        self.n = 0

    def args(self, base, cache, extra, run_dir):
        return [*base, f"data.cache_dir={cache}", f"tracking.results_table={self.work / 'results'}",
                f"hydra.run.dir={run_dir}", *extra]

    def start(self, base, cache, extra=(), *, name=None, cwd=None, default_dir=False):
        self.n += 1
        run_dir = self.work / "runs" / (name or f"r{self.n:03d}")
        args = self.args(base, cache, extra, run_dir)
        if default_dir:
            args = [a for a in args if not a.startswith("hydra.run.dir")]
        p = subprocess.Popen([sys.executable, "-m", "dynobs.run", *args], cwd=cwd or self.work, env=self.env,
                             text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        return p, run_dir

    def finish(self, p, run_dir, timeout=900) -> Outcome:
        out, err = p.communicate(timeout=timeout)
        m = {}
        if (run_dir / "metrics.json").exists():
            try:
                m = json.loads((run_dir / "metrics.json").read_text())
            except ValueError:
                m = {"status": "metrics.json unreadable"}
        return Outcome(p.returncode, out, err, run_dir, m)

    def run(self, base, cache, extra=(), **kw) -> Outcome:
        return self.finish(*self.start(base, cache, extra, **kw))

    def run_read_only(self, base, cache, extra=()) -> Outcome:
        self.n += 1
        run_dir = self.work / "runs" / f"r{self.n:03d}"
        cmd = " ".join([sys.executable, "-m", "dynobs.run", *self.args(base, cache, extra, run_dir)])
        script = f"mount --bind {cache} {cache} && mount -o remount,bind,ro {cache} && exec {cmd}"
        p = subprocess.Popen(["unshare", "-m", "sh", "-c", script], cwd=self.work, env=self.env, text=True,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        return self.finish(p, run_dir)

    def kill_at(self, base, cache, extra, text, sig, delay=0.0) -> Outcome:
        p, run_dir = self.start(base, cache, extra)
        log = run_dir / "run.log"
        t0 = time.time()
        while time.time() - t0 < 600 and p.poll() is None:
            if log.exists() and text in log.read_text():
                break
            time.sleep(0.05)
        time.sleep(delay)
        if p.poll() is None:
            p.send_signal(sig)
        return self.finish(p, run_dir)


def table_status(work: Path, run_dir: Path) -> str:
    """The run's status in the project-wide results table (``results.jsonl``, else ``results.parquet``)."""
    rows = []
    if (work / "results.jsonl").exists():
        for line in (work / "results.jsonl").read_text().splitlines():
            try:
                r = json.loads(line)
            except ValueError:
                continue
            if r.get("run_dir") == str(run_dir):
                rows.append(r)
    elif (work / "results.parquet").exists():
        import pandas as pd

        df = pd.read_parquet(work / "results.parquet")
        if "run_dir" in df:
            rows = df[df["run_dir"] == str(run_dir)].to_dict("records")
    if not rows:
        return "no row"
    st = rows[-1].get("status")
    if st == "running":
        return Outcome(None, "", "", run_dir, rows[-1]).status
    return str(st)


# ---- damage -----------------------------------------------------------------------------------------

def truncate(f: Path) -> None:
    os.truncate(f, f.stat().st_size // 2)


def garbage(f: Path, keep_mtime: bool = False) -> None:
    """Finite garbage over 15-45 % of the file, size unchanged."""
    st = f.stat()
    lo, hi = int(0.15 * st.st_size) // 8 * 8, int(0.45 * st.st_size) // 8 * 8
    with open(f, "r+b") as fh:
        fh.seek(lo)
        fh.write(np.random.default_rng(0).normal(0, 1e3, (hi - lo) // 4).astype(np.float32).tobytes())
    if keep_mtime:
        os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns))


def nan_npy(f: Path, rows=slice(1000, 1010)) -> None:
    a = np.load(f, mmap_mode="r+")
    a[rows] = np.nan
    a.flush()


def nan_npz(f: Path, member: str, index=500) -> None:
    with np.load(f) as z:
        arrays = {k: z[k].copy() for k in z.files}
    arrays[member].flat[index] = np.nan
    np.savez(f, **arrays)


def entry(cache: Path, pattern: str) -> Path:
    found = [p for p in cache.rglob(pattern) if p.is_dir() and ".partial" not in p.name]
    assert len(found) == 1, (pattern, found)
    return found[0]


def pod_file(cache: Path) -> Path:
    (f,) = [p for p in (cache / "pod").rglob("*.npz")]
    return f


# ---- the battery ------------------------------------------------------------------------------------

def battery(lab: Lab, only: str | None) -> list[dict]:
    work = lab.work
    rows: list[dict] = []
    print("building the clean caches (Ginzburg–Landau; boundary layer on the tiny grid) ...", flush=True)
    gl_clean, tiny_clean = work / "clean-gl", work / "clean-tiny"
    ref_gl = lab.run(GL, gl_clean)
    ref_tiny = lab.run(TINY, tiny_clean)
    assert ref_gl.status == "ok" and ref_tiny.status == "ok", (ref_gl.err, ref_tiny.err)
    refs = {"gl": ref_gl.fit, "tiny": ref_tiny.fit}
    bases = {"gl": GL, "tiny": TINY}
    print(f"  reference fit_energy: GL {refs['gl']!r}, tiny boundary layer {refs['tiny']!r}", flush=True)

    def fresh(kind: str, name: str) -> Path:
        dst = work / "caches" / name
        shutil.copytree(gl_clean if kind == "gl" else tiny_clean, dst)
        return dst

    def record(name, kind, o: Outcome, cache, extra_follow=(), follow=True):
        ok_fit = o.fit == refs[kind]
        if o.status == "ok":
            trusted = "yes" if ok_fit else "NO"
        else:
            trusted = "no result"
        follow_txt = ""
        if follow:
            f = lab.run(bases[kind], cache, extra_follow)
            resumed = next((ln.split("] - ", 1)[-1] for ln in f.out.splitlines() if "resuming" in ln), "")
            follow_txt = ("ok, same FIT" if f.status == "ok" and f.fit == refs[kind] else
                          f"{f.status}: {f.saw()}") + (f" ({resumed})" if resumed else "")
        rows.append(dict(fault=name, saw=o.saw(), status=f"{o.status} (table: {table_status(work, o.run_dir)})",
                         trusted=trusted, follow=follow_txt))
        print(f"  {name}: {rows[-1]}", flush=True)

    def case(name):
        return only is None or only.lower() in name.lower()

    damages = [
        ("dataset: truncated snapshots.npy", "gl", lambda c: truncate(entry(c, "ginzburg_landau-learn-*") / "snapshots.npy")),
        ("dataset: garbage in snapshots.npy", "gl", lambda c: garbage(entry(c, "ginzburg_landau-learn-*") / "snapshots.npy")),
        ("dataset: garbage in snapshots.npy, mtime restored", "gl",
         lambda c: garbage(entry(c, "ginzburg_landau-learn-*") / "snapshots.npy", keep_mtime=True)),
        ("dataset: NaN in snapshots.npy", "gl", lambda c: nan_npy(entry(c, "ginzburg_landau-learn-*") / "snapshots.npy")),
        ("dataset: NaN in the testing signal (signals.npz)", "gl",
         lambda c: nan_npz(entry(c, "ginzburg_landau-test-*") / "signals.npz", "s")),
        ("dataset: garbage in grid.npz", "gl", lambda c: garbage(entry(c, "ginzburg_landau-learn-*") / "grid.npz")),
        ("dataset: deleted meta.json", "gl", lambda c: (entry(c, "ginzburg_landau-learn-*") / "meta.json").unlink()),
        ("dataset: deleted snapshots.npy", "gl", lambda c: (entry(c, "ginzburg_landau-test-*") / "snapshots.npy").unlink()),
        ("dataset: deleted content.json (entry from an older dynobs)", "gl",
         lambda c: [p.unlink() for p in entry(c, "ginzburg_landau-learn-*").glob("content.json")]),
        ("POD: truncated pod.npz", "gl", lambda c: truncate(pod_file(c))),
        ("POD: garbage in pod.npz", "gl", lambda c: garbage(pod_file(c))),
        ("POD: NaN in Y_test", "gl", lambda c: nan_npz(pod_file(c), "Y_test")),
        ("POD: deleted pod.npz", "gl", lambda c: pod_file(c).unlink()),
    ]

    def impulse_damage(fn, file):
        def apply(c):
            for d in list((c / "datasets").glob("blasius-*")):  # the data are re-made from the impulse response
                if "impulse" not in d.name:
                    shutil.rmtree(d) if d.is_dir() else d.unlink()
            shutil.rmtree(c / "pod")
            fn(entry(c, "blasius-impulse-w-*") / file)
        return apply

    damages += [
        ("impulse: truncated snapshots.npy", "tiny", impulse_damage(truncate, "snapshots.npy")),
        ("impulse: garbage in snapshots.npy, mtime restored", "tiny",
         impulse_damage(lambda f: garbage(f, keep_mtime=True), "snapshots.npy")),
        ("impulse: NaN in signals.npy", "tiny", impulse_damage(lambda f: nan_npy(f, (slice(None), slice(5, 6))), "signals.npy")),
        ("impulse: deleted done.json", "tiny", impulse_damage(lambda f: f.unlink(), "done.json")),
    ]
    for i, (name, kind, damage) in enumerate(damages):
        if case(name):
            c = fresh(kind, f"d{i:02d}")
            damage(c)
            record(name, kind, lab.run(bases[kind], c), c)

    # kills: during a simulation (boundary layer, impulse response), during POD, during the artefacts
    kills = [
        ("SIGTERM during simulation", "tiny", signal.SIGTERM, "simulating", 4.0),
        ("SIGKILL during simulation", "tiny", signal.SIGKILL, "simulating", 4.0),
        ("SIGTERM during POD", "gl", signal.SIGTERM, "POD of", 0.2),
        ("SIGKILL during POD", "gl", signal.SIGKILL, "POD of", 0.2),
        ("SIGTERM during artefacts", "gl", signal.SIGTERM, "identification", 1.5),
        ("SIGKILL during artefacts", "gl", signal.SIGKILL, "identification", 1.5),
    ]
    for i, (name, kind, sig, text, delay) in enumerate(kills):
        if not case(name):
            continue
        if kind == "tiny":
            c = work / "caches" / f"k{i:02d}"  # empty: the impulse response is being computed
            extra = ["solver.checkpoint_seconds=1"]
        else:
            c = fresh(kind, f"k{i:02d}")
            extra = ["tracking.figures=true"] if "artefacts" in name else []
            if "POD" in name:
                shutil.rmtree(c / "pod")
        o = lab.kill_at(bases[kind], c, extra, text, sig, delay)
        record(name, kind, o, c, extra_follow=extra)

    if case("same instant"):  # two runs started together, default run directories, on an empty cache
        cwd = work / "together"
        cwd.mkdir()
        c = work / "caches" / "together"
        started = [lab.start(GL, c, [f"pod.k={k}"], cwd=cwd, default_dir=True) for k in (8, 10)]
        outs = [lab.finish(p, d) for p, d in started]
        logs = sorted((cwd / "outputs" / "runs").rglob("run.log"))
        sims = sum(log.read_text().count("simulating") for log in logs)
        own = all(sum(f"k = {k}\n" in log.read_text() for k in (8, 10)) == 1 for log in logs)
        statuses = sorted(json.loads((log.parent / "metrics.json").read_text()).get("status", "?") for log in logs)
        saw = f"rc {[o.rc for o in outs]}; {len(logs)} run dirs, own logs: {own}; datasets simulated {sims}x"
        rows.append(dict(fault="two runs in the same instant (k=8, k=10)", saw=saw, status=",".join(statuses),
                         trusted="yes" if len(logs) == 2 and own and statuses == ["ok", "ok"] else "NO", follow=""))
        print(f"  {rows[-1]}", flush=True)

    if case("lock holder"):  # a run waits for the lock of a dataset whose builder is SIGKILLed
        c = work / "caches" / "lock"
        extra = ["solver.checkpoint_seconds=1"]
        a, a_dir = lab.start(TINY, c, extra)
        while not ((a_dir / "run.log").exists() and "simulating" in (a_dir / "run.log").read_text()):
            time.sleep(0.05)
        b, b_dir = lab.start(TINY, c, extra)
        while not ((b_dir / "run.log").exists() and "datasets (cached" in (b_dir / "run.log").read_text()):
            time.sleep(0.05)
        time.sleep(3.0)
        a.send_signal(signal.SIGKILL)
        lab.finish(a, a_dir)
        o = lab.finish(b, b_dir)
        record("waiting run, lock holder SIGKILLed", "tiny", o, c, extra_follow=extra, follow=False)

    ro = shutil.which("unshare") is not None and subprocess.run(
        ["unshare", "-m", "true"], capture_output=True).returncode == 0
    if ro and case("read-only"):
        c = fresh("gl", "ro-complete")
        record("read-only cache, complete", "gl", lab.run_read_only(GL, c), c)
        c = fresh("gl", "ro-damaged")
        garbage(entry(c, "ginzburg_landau-learn-*") / "snapshots.npy")
        record("read-only cache, a damaged dataset", "gl", lab.run_read_only(GL, c), c)
        c = work / "caches" / "ro-empty"
        c.mkdir(parents=True)
        record("read-only cache, empty", "gl", lab.run_read_only(GL, c), c)

    for bad in ("+seed=3", "++pod.kk=3", "seed=3", "ident.n_snap=-5", "pod.dt=nan", "solver.mu0=0.45",
                "ident.past_horizon=100000", "ident=subspace ident.future_horizon=100000",
                "pod.n_snap_pod=60000", "data.learn_duration=1e9", "solver.dt=1e-9", "data.learn_duration=1e308",
                "experiment=control control.weight=1e300", "experiment=stability stability.n_stations=1000000",
                "solver=blasius experiment=compare_estimators compare.estimators.lse_d.q=100000",
                "solver=blasus", "+sweep=fig10_k"):
        if case("bad") or case(bad):
            c = work / "caches" / f"bad-{len(rows)}"
            o = lab.run(GL, c, bad.split())
            simulated = c.exists() and any(c.rglob("snapshots.npy"))
            rows.append(dict(fault=f"bad input: {bad}", saw=o.saw() + ("; simulated first" if simulated else ""),
                             status=o.status if o.run_dir.exists() else "(no run dir)",
                             trusted="no result" if o.status != "ok" else "NO", follow=""))
            print(f"  {rows[-1]}", flush=True)
    sweep_battery(lab, lambda k: case(k) or (only or "").lower() == "sweeps", rows, fresh, record, refs, GL)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--root", type=Path, default=Path(__file__).resolve().parent.parent)
    ap.add_argument("--workdir", type=Path, default=None)
    ap.add_argument("--only", default=None, help="run only the faults whose name contains this (sweeps: the sweep rows)")
    args = ap.parse_args(argv)
    work = args.workdir or Path(tempfile.mkdtemp(prefix="dynobs-faults-"))
    work.mkdir(parents=True, exist_ok=True)
    print(f"machine: {platform.node()}, {os.cpu_count()} cores, {platform.python_version()}; "
          f"code under test: {args.root}; work dir: {work}")
    t0 = time.time()
    rows = battery(Lab(args.root.resolve(), work), args.only)
    print(f"\n{len(rows)} faults in {time.time() - t0:.0f} s ($W = {work})\n")
    print("| # | fault | what the user saw | status | result trusted? | follow-up run |")
    print("|---|---|---|---|---|---|")
    for i, r in enumerate(rows, 1):
        saw = r["saw"].replace("|", "/").replace(str(work), "$W")
        saw = saw if len(saw) < 230 else saw[:227] + "..."
        print(f"| {i} | {r['fault']} | {saw} | {r['status']} | {r['trusted']} | {r['follow']} |")
    bad = [r for r in rows if r["trusted"] == "NO" or r["status"] in ("no metrics.json", "running")
           or (r["follow"] and not r["follow"].startswith("ok"))]
    print(f"\nuntrusted results, lost runs or broken follow-ups: {len(bad)}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
