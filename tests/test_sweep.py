"""Sweeps: aggregation from disk (fast), and a reduced Figure 10 sweep through the real
multirun path on the quick boundary-layer grid (slow)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from dynobs.sweep import aggregate, describe
from dynobs.sweep_jobs import plan_jobs, write_record

ROOT = Path(__file__).resolve().parent.parent


def fake_job(d, n_snap, section, fit, status="ok"):
    d.mkdir(parents=True)
    (d / "row.json").write_text(json.dumps({"ident.n_snap": n_snap, "ident.section": section, "pod.k": 90}))
    m = {"status": status, "error": "" if status == "ok" else "ValueError: boom"}
    if status == "ok":
        m["fit_energy"] = fit
    (d / "metrics.json").write_text(json.dumps(m))


def test_aggregate_lists_failures_and_still_draws(tmp_path):
    (tmp_path / "multirun.yaml").write_text("{}")  # a sweep of an older dynobs: no plan, Hydra's file only
    fake_job(tmp_path / "0", 500, 0, 80.0)
    fake_job(tmp_path / "1", 500, 1, 84.0)
    fake_job(tmp_path / "2", 2000, 0, 93.0)
    fake_job(tmp_path / "3", 2000, 1, None, status="failed")
    (tmp_path / "4").mkdir()  # a job killed before it wrote its metrics
    (tmp_path / "4" / "row.json").write_text(json.dumps({"ident.n_snap": 2000, "ident.section": 2, "pod.k": 90}))
    df, summary = aggregate(tmp_path)
    assert len(df) == 5 and (df["status"] == "failed").sum() == 1 and (df["status"] == "incomplete").sum() == 1
    s = summary.set_index("ident.n_snap")
    assert s.loc[500, "fit_energy_mean"] == pytest.approx(82.0)
    assert s.loc[500, "fit_energy_std"] == pytest.approx(2.8284271, rel=1e-6)
    assert s.loc[2000, "n_ok"] == 1 and s.loc[2000, "n_failed"] == 2
    assert (tmp_path / "summary.csv").exists() and (tmp_path / "fig10_n_snap.png").exists()
    assert "boom" in " ".join(df["error"].dropna())


def test_the_plan_numbers_jobs_as_hydras_basic_sweeper():
    """Fails if Hydra's basic sweeper changes how it expands and orders the jobs of a multirun."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    params = {"pod.k": "10,20,30", "ident.section": "range(0,3)"}
    cli = ["+sweep=fig10_k", "solver=ginzburg_landau", "pod.k=8,12", "data.seed_learn=4"]
    jobs, swept = plan_jobs(cli, params)
    parsed = OverridesParser.create().parse_overrides([f"{k}={v}" for k, v in params.items()] + cli)
    assert jobs == BasicSweeper.split_arguments(parsed, None)[0]
    assert len(jobs) == 6 and swept == ["pod.k", "ident.section"]


def test_planned_jobs_that_never_started_are_counted_and_keys_come_from_the_plan(tmp_path):
    jobs = [["pod.k=8", "ident.section=0"], ["pod.k=8", "ident.section=1"],
            ["pod.k=10", "ident.section=0"], ["pod.k=10", "ident.section=1"]]
    write_record(tmp_path, jobs, ["pod.k", "ident.section"], [])
    for i, fit in ((0, 80.0), (1, 84.0)):
        (tmp_path / str(i)).mkdir()
        (tmp_path / str(i) / "row.json").write_text(json.dumps({"pod.k": 8, "ident.section": i, "ident.n_snap": i}))
        (tmp_path / str(i) / "metrics.json").write_text(json.dumps({"status": "ok", "fit_energy": fit}))
    (tmp_path / "2").mkdir()
    (tmp_path / "2" / "row.json").write_bytes(b"\xff\xfe not json")  # one unreadable job file
    df, summary = aggregate(tmp_path)
    assert list(df["status"]) == ["ok", "ok", "incomplete", "never-started"]
    s = summary.set_index("pod.k")  # the swept key from the plan, although ident.n_snap varies too
    assert list(summary.columns[:1]) == ["pod.k"]
    assert s.loc[8, "fit_energy_mean"] == pytest.approx(82.0) and s.loc[8, "n_ok"] == 2
    assert s.loc[10, "n_jobs"] == 2 and s.loc[10, "n_never_started"] == 1 and s.loc[10, "n_incomplete"] == 1
    assert "--resume" in describe(tmp_path, df)


def test_a_moved_sweep_reports_where_its_jobs_are_now(tmp_path):
    write_record(tmp_path / "a", [["pod.k=8"]], ["pod.k"], [])
    fake_job(tmp_path / "a" / "0", 500, 0, 80.0)
    (tmp_path / "a" / "0" / "row.json").write_text(json.dumps({"pod.k": 8, "run_dir": "/elsewhere/0"}))
    (tmp_path / "a").rename(tmp_path / "b")
    df, _ = aggregate(tmp_path / "b")
    assert df["run_dir"].tolist() == [str(tmp_path / "b" / "0")]


@pytest.mark.parametrize("where", ["run", "day"])
def test_a_run_or_a_day_folder_is_refused_and_left_untouched(tmp_path, where):
    day = tmp_path / "2026-01-01"
    fake_job(day / "12-00-00_run", 500, 0, 80.0)
    target = day / "12-00-00_run" if where == "run" else day
    before = sorted(p.name for p in target.iterdir())
    with pytest.raises(ValueError, match="not a sweep directory"):
        aggregate(target)
    assert sorted(p.name for p in target.iterdir()) == before


@pytest.mark.slow
def test_reduced_figure10_sweep_through_multirun(tmp_path):
    sweep_dir = tmp_path / "sweep"
    cmd = [
        sys.executable, "-m", "dynobs.run", "-m", "+sweep=fig10_nsnap",
        "solver=blasius", "solver.grid=quick",
        "ident.n_snap=1000,1500", "ident.section=0,1",
        "data.learn_duration=10500", "data.test_duration=12000",
        f"data.cache_dir={tmp_path / 'cache'}",
        f"tracking.results_table={tmp_path / 'results'}",
        f"hydra.sweep.dir={sweep_dir}", "progress=false",
    ]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=1500)
    assert r.returncode == 0, r.stderr[-3000:]
    summary = pd.read_csv(sweep_dir / "summary.csv")
    assert list(summary["ident.n_snap"]) == [1000, 1500]
    assert list(summary["n_ok"]) == [2, 2]
    assert summary["fit_energy_mean"].notna().all()
    # the paper's saturation: 1500 samples give a good observer (Fig. 10a)
    assert summary.loc[summary["ident.n_snap"] == 1500, "fit_energy_mean"].item() > 90
    assert (sweep_dir / "fig10_n_snap.png").stat().st_size > 1000
    results = pd.read_parquet(sweep_dir / "results.parquet")
    assert len(results) == 4 and set(results["ident.section"]) == {0, 1}
    # every job appended its row to the project-wide table (tracking.results_table)
    assert len(pd.read_parquet(tmp_path / "results.parquet")) == 4
    # the dataset was simulated once and shared: one learning and one testing dataset in the cache
    learn = [p for p in (tmp_path / "cache" / "datasets").glob("blasius-learn-*")
             if p.is_dir() and not p.name.endswith(".partial")]
    assert len(learn) == 1


@pytest.mark.slow
def test_two_job_sweep_through_submitit(tmp_path):
    """The SLURM path exercised, not only composed: submitit's local executor pickles the job
    and runs it in its own process, as on a cluster; the sweep aggregates itself."""
    sweep_dir = tmp_path / "sweep"
    cmd = [
        sys.executable, "-m", "dynobs.run", "-m", "+sweep=fig10_nsnap", "solver=ginzburg_landau", "pod.k=12",
        "ident.n_snap=1000,1500", "ident.section=0", "hydra/launcher=submitit_local",
        f"data.cache_dir={tmp_path / 'cache'}", f"tracking.results_table={tmp_path / 'results'}",
        f"hydra.sweep.dir={sweep_dir}", "progress=false",
    ]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    summary = pd.read_csv(sweep_dir / "summary.csv")
    assert list(summary["ident.n_snap"]) == [1000, 1500]
    assert list(summary["n_ok"]) == [1, 1]
    assert (summary["fit_energy_mean"] > 90).all()
    assert str(sweep_dir / "summary.csv") in r.stdout  # the sweep says where its outputs are
    assert len(pd.read_parquet(tmp_path / "results.parquet")) == 2


def _gl_sweep(tmp_path, sweep_dir):
    return [sys.executable, "-m", "dynobs.run", "-m", "+sweep=fig10_k", "solver=ginzburg_landau", "pod.k=8,10",
            "ident.section=0,1,2", f"data.cache_dir={tmp_path / 'cache'}",
            f"tracking.results_table={tmp_path / 'results'}", f"hydra.sweep.dir={sweep_dir}", "progress=false"]


@pytest.mark.slow
def test_a_sweep_killed_after_three_jobs_resumes_to_the_uninterrupted_summary(tmp_path):
    """SIGKILL of the multirun's parent after 3 of 6 jobs: no job process outlives it; ``--resume``
    runs the rest into the same directory and the summary equals the uninterrupted sweep's."""
    import signal
    import time

    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    whole = tmp_path / "whole"
    r = subprocess.run(_gl_sweep(tmp_path, whole), cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    cut = tmp_path / "cut"
    log = open(tmp_path / "cut.log", "w")
    p = subprocess.Popen(_gl_sweep(tmp_path, cut), cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT,
                         text=True)
    deadline = time.time() + 600
    while time.time() < deadline and (tmp_path / "cut.log").read_text().count("] ok") < 3:
        time.sleep(0.2)
    p.send_signal(signal.SIGKILL)
    p.wait()
    time.sleep(3)  # the workers and job processes get SIGTERM from the kernel when their parent dies
    alive = subprocess.run(["pgrep", "-f", f"hydra.run.dir={cut}"], capture_output=True, text=True).stdout.split()
    assert alive == []
    r = subprocess.run([sys.executable, "-m", "dynobs.sweep", str(cut), "--resume"], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "sweep: 6 jobs, 6 ok" in r.stdout
    assert sorted(p.name for p in cut.iterdir() if p.is_dir() and not p.name.startswith(".")) == list("012345")
    a, b = pd.read_csv(whole / "summary.csv"), pd.read_csv(cut / "summary.csv")
    assert list(b["n_ok"]) == [3, 3]
    pd.testing.assert_frame_equal(a, b)


def test_a_multirun_ended_by_an_error_is_aggregated_and_says_how_to_resume(tmp_path, capsys):
    """A launcher's worker killed (joblib's TerminatedWorkerError) ends Hydra's multirun without its
    end callback: the jobs that ended are aggregated all the same, and the resume command is named."""
    from dynobs import callbacks

    write_record(tmp_path, [["pod.k=8"], ["pod.k=10"]], ["pod.k"], [])
    fake_job(tmp_path / "0", 500, 0, 80.0)
    callbacks._RUNNING[:] = [tmp_path]
    hint = callbacks.aggregate_unfinished()
    assert hint is not None and f"python -m dynobs.sweep {tmp_path} --resume" in hint
    assert (tmp_path / "summary.csv").exists() and "never-started" in set(pd.read_csv(tmp_path / "results.csv")["status"])
    assert callbacks.aggregate_unfinished() is None  # once


def test_a_sweep_is_checked_on_a_covering_set_of_its_jobs(monkeypatch):
    """Before the first job, every value of every swept key is composed once, not every job."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra_plugins.dynobs_sweeper import DynobsSweeper

    composed = []
    monkeypatch.setattr(BasicSweeper, "validate_batch_is_legal", lambda self, batch: composed.extend(batch))
    jobs, _ = plan_jobs(["solver=ginzburg_landau", "pod.k=4,6,8"], {"ident.section": "range(0,4)"})
    sweeper = DynobsSweeper(max_batch_size=None)
    sweeper.validate_batch_is_legal(jobs)
    assert len(jobs) == 12 and len(composed) == 3 + 4 - 1
    assert {o for job in composed for o in job} == {o for job in jobs for o in job}
    sweeper.validate_batch_is_legal(jobs)  # a second batch of the same sweep: nothing new to compose
    assert len(composed) == 6


def test_a_bad_value_anywhere_in_a_sweep_is_refused_before_any_job(tmp_path):
    r = subprocess.run([sys.executable, "-m", "dynobs.run", "-m", "solver=ginzburg_landau", "pod.k=4,6,abc",
                        "ident.section=0,1", f"hydra.sweep.dir={tmp_path / 'sw'}"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert "pod.k" in r.stderr and "abc" in r.stderr
    assert not any(p.name.isdigit() for p in (tmp_path / "sw").glob("*"))


def test_a_sweep_job_gives_the_lone_run_s_numbers_and_records_its_own_config_error(tmp_path):
    """A job runs, in its forked process, the config its worker composed: the same FIT_E, bit for bit,
    as the same overrides run alone; a job whose config cannot run is listed with its error, the other
    goes on."""
    env = {**os.environ, "DYNOBS_CACHE_DIR": str(tmp_path / "cache")}
    gl = ["solver=ginzburg_landau", "tracking.figures=false", "progress=false"]
    lone = subprocess.run([sys.executable, "-m", "dynobs.run", *gl, "pod.k=8", f"hydra.run.dir={tmp_path / 'lone'}"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert lone.returncode == 0, lone.stderr
    sweep = subprocess.run([sys.executable, "-m", "dynobs.run", "-m", *gl, "pod.k=8,-3",
                            f"hydra.sweep.dir={tmp_path / 'sw'}"], cwd=tmp_path, env=env, capture_output=True,
                           text=True, timeout=300)
    assert sweep.returncode == 0, sweep.stderr
    ok = json.loads((tmp_path / "sw" / "0" / "metrics.json").read_text())
    bad = json.loads((tmp_path / "sw" / "1" / "metrics.json").read_text())
    assert ok["fit_energy"] == json.loads((tmp_path / "lone" / "metrics.json").read_text())["fit_energy"]
    assert bad["status"] == "failed" and "pod.k" in bad["error"]
    assert "[job 2/2] failed" in sweep.stdout
