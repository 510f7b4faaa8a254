"""Faults of long sweeps on a shared machine or a cluster, for ``benchmarks/fault_injection.py``.

A full disk while a dataset is simulated, damaged LQG gains, a multirun's parent killed
and resumed, one job's process killed, a config error at one point, a damaged or cut
results table, a C locale, a reused run directory, errors that are not config errors,
Ctrl-C at start-up and a sweep with no job ok. Each row says what the user saw, the
status recorded, whether the result can be trusted and what the follow-up got.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

CTL = ["experiment=control"]


def _sweep(lab, base, cache, sweep_dir, extra, env=None):
    cmd = [sys.executable, "-m", "dynobs.run", "-m", *base, f"data.cache_dir={cache}",
           f"tracking.results_table={lab.work / 'results'}", f"hydra.sweep.dir={sweep_dir}", *extra]
    return subprocess.Popen(cmd, cwd=lab.work, env={**lab.env, **(env or {})}, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)


def _summary(sweep_dir: Path) -> str:
    import pandas as pd

    df = pd.read_parquet(sweep_dir / "results.parquet")
    return ", ".join(f"{n} {s}" for s, n in df["status"].value_counts().items())


def _resume(lab, sweep_dir):
    r = subprocess.run([sys.executable, "-m", "dynobs.sweep", str(sweep_dir), "--resume"], cwd=lab.work,
                       env=lab.env, capture_output=True, text=True, timeout=1800)
    line = next((ln for ln in r.stdout.splitlines() if ln.startswith("sweep:")), r.stderr.strip()[-200:])
    return r.returncode, line


def _alive(pattern: str) -> list[str]:
    return subprocess.run(["pgrep", "-f", pattern], capture_output=True, text=True).stdout.split()


def sweep_battery(lab, case, rows, fresh, record, refs, GL):
    work = lab.work

    def add(fault, saw, status, trusted, follow=""):
        rows.append(dict(fault=fault, saw=saw, status=status, trusted=trusted, follow=follow))
        print(f"  {rows[-1]}", flush=True)

    ns = shutil.which("unshare") is not None and subprocess.run(["unshare", "-m", "true"],
                                                                capture_output=True).returncode == 0
    if ns and case("disk full"):  # a 1 MiB tmpfs mounted over the (empty) cache in a private namespace
        c = work / "caches" / "full"
        c.mkdir(parents=True)
        lab.n += 1
        run_dir = work / "runs" / f"r{lab.n:03d}"
        cmd = " ".join([sys.executable, "-m", "dynobs.run", *lab.args(GL, c, [], run_dir)])
        p = subprocess.Popen(["unshare", "-m", "sh", "-c", f"mount -t tmpfs -o size=1M tmpfs {c} && exec {cmd}"],
                             cwd=work, env=lab.env, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        record("disk full (tmpfs) while a dataset is simulated", "gl", lab.finish(p, run_dir), c)

    if case("LQG"):  # the true-system LQG gains of a control run, altered then cut
        c = fresh("gl", "lqg")
        ref = lab.run(GL, c, CTL)
        gap = ref.metrics.get("gap_energy_reduction")
        for name, damage in (("K scaled by 0.3", "scale"), ("truncated", "cut")):
            (f,) = list((c / "control").glob("lqg-*/arrays.npz")) or list((c / "control").glob("lqg-*.npz"))
            if damage == "scale":
                import numpy as np

                with np.load(f) as z:
                    arrays = {k: z[k] * (0.3 if k == "K" else 1) for k in z.files}
                np.savez(f, **arrays)
            else:
                os.truncate(f, f.stat().st_size // 2)
            v = subprocess.run([sys.executable, "-m", "dynobs.data", "verify", str(c)], cwd=work, env=lab.env,
                               capture_output=True, text=True).stdout.strip().splitlines()[-1]
            o = lab.run(GL, c, CTL)
            same = o.metrics.get("gap_energy_reduction") == gap
            f2 = lab.run(GL, c, CTL)
            add(f"LQG gains: {name}", f"verify: {v}; run: {o.saw()}", o.status,
                "yes" if o.status == "ok" and same else ("NO" if o.status == "ok" else "no result"),
                "ok, same gap" if f2.status == "ok" and f2.metrics.get("gap_energy_reduction") == gap
                else f"{f2.status}: {f2.saw()}")

    if case("parent"):  # SIGKILL of a 4-job multirun's parent after 2 jobs, then --resume
        c = fresh("gl", "sweep-kill")
        s = work / "sweeps" / "kill"
        p = _sweep(lab, GL, c, s, ["pod.k=8,10", "ident.section=0,1"])
        out, t0 = "", time.time()
        while p.poll() is None and out.count("] ok") < 2 and time.time() - t0 < 900:
            out += p.stdout.readline()
        p.send_signal(signal.SIGKILL)
        p.wait()
        time.sleep(3)
        orphans = _alive(f"hydra.run.dir={s}")
        rc, line = _resume(lab, s)
        dirs = sorted(d.name for d in s.iterdir() if d.is_dir() and not d.name.startswith("."))
        good = rc == 0 and "4 jobs, 4 ok" in line and dirs == ["0", "1", "2", "3"] and not orphans
        add("SIGKILL of a multirun's parent after 2 of 4 jobs", f"orphans {len(orphans)}; resume: {line}",
            _summary(s), "yes" if good else "NO", "ok, resumed in the same directory" if good else "")

    if case("worker"):  # one job's process SIGKILLed (what the OOM killer does)
        c = fresh("gl", "sweep-oom")
        s = work / "sweeps" / "oom"
        p = _sweep(lab, GL, c, s, ["pod.k=8,10,12", "hydra.launcher.n_jobs=2"])
        t0, killed = time.time(), False
        while p.poll() is None and not killed and time.time() - t0 < 600:
            for m in s.glob("*/metrics.json"):
                try:
                    pid = json.loads(m.read_text()).get("pid")
                except ValueError:
                    continue
                if pid:
                    os.kill(int(pid), signal.SIGKILL)
                    killed = True
                    break
            time.sleep(0.1)
        out, _ = p.communicate(timeout=900)
        before = _summary(s)
        rc, line = _resume(lab, s)
        add("one job's process SIGKILLed in a 3-job sweep", f"rc {p.returncode}; {before}; resume: {line}",
            before, "yes" if p.returncode == 0 and "killed" in before and "3 ok" in line else "NO",
            "ok" if "3 ok" in line else line)

    if case("one point"):  # a config error at one point of a sweep
        c = fresh("gl", "sweep-bad")
        s = work / "sweeps" / "bad"
        p = _sweep(lab, GL, c, s, ["pod.k=8,5000,10"])
        out, _ = p.communicate(timeout=900)
        import pandas as pd

        df = pd.read_parquet(s / "results.parquet")
        err = " ".join(str(e) for e in df.loc[df["status"] == "failed", "error"])
        good = p.returncode == 0 and (df["status"] == "ok").sum() == 2 and "pod.k=5000" in err
        add("config error at one point of a sweep (pod.k=8,5000,10)", f"rc {p.returncode}; failed: {err[:120]}",
            _summary(s), "yes" if good else "NO")

    if case("no job ok"):
        c = fresh("gl", "sweep-none")
        s = work / "sweeps" / "none"
        p = _sweep(lab, GL, c, s, ["pod.k=5000,6000"])
        out, _ = p.communicate(timeout=900)
        add("a sweep with no job ok", f"rc {p.returncode}; " + next(
            (ln for ln in out.splitlines() if ln.startswith("sweep:") and "jobs," in ln), out[-200:]),
            _summary(s), "no result" if (s / "summary.csv").exists() else "NO")

    for name, damage in (("results table: a line not a JSON object", b"[1, 2]\n"),
                         ("results table: non-UTF-8 bytes", b"{\"a\": \"\xff\"}\n"),
                         ("results table: cut mid-line", b"{\"run_id\": \"x\", \"sta")):
        if case("results table"):
            c = fresh("gl", f"tbl-{len(rows)}")
            with open(work / "results.jsonl", "ab") as f:
                f.write(damage)
            o = lab.run(GL, c)
            import pandas as pd

            t = pd.read_parquet(work / "results.parquet")
            in_table = t.loc[t["run_dir"] == str(o.run_dir), "status"].tolist()
            warned = [ln.split("] - ", 1)[-1] for ln in o.out.splitlines() if "skipped" in ln]
            add(name, (warned[-1][:120] if warned else o.saw()), f"{o.status} (parquet: {in_table})",
                "yes" if o.fit == refs["gl"] and in_table == ["ok"] else "NO")

    if case("locale"):
        c = fresh("gl", "locale")
        env = {"LC_ALL": "C", "LANG": "C", "PYTHONUTF8": "0"}
        lab.env.update(env)
        try:
            o = lab.run(GL, c, ["tracking.figures=true"])
            h = subprocess.run([sys.executable, "-m", "dynobs.run", "--help"], cwd=work, env=lab.env,
                               capture_output=True, text=True)
        finally:
            for k in env:
                lab.env.pop(k)
                if k in os.environ:
                    lab.env[k] = os.environ[k]
        report = (o.run_dir / "report.md").exists() or not list(o.run_dir.glob("*.md"))
        add("LC_ALL=C PYTHONUTF8=0", f"{o.saw()}; --help rc {h.returncode}", o.status,
            "yes" if o.fit == refs["gl"] and h.returncode == 0 and report else "NO")

    if case("reused"):
        c = fresh("gl", "reuse")
        first = lab.run(GL, c, name="reused")
        before = (first.run_dir / "metrics.json").read_text()
        again = lab.run(GL, c, ["pod.k=8"], name="reused")
        kept = (first.run_dir / "metrics.json").read_text() == before
        add("hydra.run.dir reused", again.saw(), f"earlier run kept: {kept}", "yes" if kept and again.rc == 2
            else "NO")

    if case("not config"):  # a read-only working directory (Hydra cannot write outputs/ there)
        ro_cwd = work / "ro-cwd"
        ro_cwd.mkdir(exist_ok=True)
        c = fresh("gl", "ro-cwd")
        cmd = " ".join([sys.executable, "-m", "dynobs.run", *GL, f"data.cache_dir={c}",
                        f"tracking.results_table={work / 'results'}"])
        script = f"mount --bind {ro_cwd} {ro_cwd} && mount -o remount,bind,ro {ro_cwd} && cd {ro_cwd} && exec {cmd}"
        if ns:
            r = subprocess.run(["unshare", "-m", "sh", "-c", script], env=lab.env, capture_output=True, text=True)
            line = r.stderr.strip().splitlines()[-1] if r.stderr.strip() else ""
            add("error that is not a config error (read-only working directory)", f"exit {r.returncode}: {line}",
                "(no run dir)", "no result" if r.returncode == 1 and not line.startswith("config error") else "NO")

    if case("Ctrl-C"):
        c = fresh("gl", "ctrlc")
        lab.n += 1
        run_dir = work / "runs" / f"r{lab.n:03d}"
        p = subprocess.Popen([sys.executable, "-m", "dynobs.run", *lab.args(GL, c, [], run_dir)], cwd=work,
                             env=lab.env, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # as in a terminal
        time.sleep(1.0)
        p.send_signal(signal.SIGINT)
        o = lab.finish(p, run_dir)
        lines = [ln for ln in o.err.strip().splitlines() if ln.strip()]
        add("Ctrl-C at start-up", f"exit {o.rc}: {lines[-1] if lines else ''} ({len(lines)} lines)",
            o.status if o.metrics else "not started (no row)", "no result" if len(lines) <= 2 else "NO")
