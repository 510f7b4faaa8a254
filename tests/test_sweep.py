"""Sweeps: aggregation from disk (fast), and a reduced Figure 10 sweep through the real
multirun path on the quick boundary-layer grid (slow)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from dynobs.sweep import aggregate

ROOT = Path(__file__).resolve().parent.parent


def fake_job(d, n_snap, section, fit, status="ok"):
    d.mkdir(parents=True)
    (d / "row.json").write_text(json.dumps({"ident.n_snap": n_snap, "ident.section": section, "pod.k": 90}))
    m = {"status": status, "error": "" if status == "ok" else "ValueError: boom"}
    if status == "ok":
        m["fit_energy"] = fit
    (d / "metrics.json").write_text(json.dumps(m))


def test_aggregate_lists_failures_and_still_draws(tmp_path):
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
