"""A run never reports a result computed from damaged data, and never loses another run's result.

One test per defect found by a hostile battery on commit 0e87ae0, on the Ginzburg–Landau
amplifier. The tests drive the app as a user does (``execute`` on a composed config, or
``python -m dynobs.run``) and touch the cache only through the file system, so they run
unchanged against another checkout: ``PYTHONPATH=<checkout> pytest tests/test_reliability.py``
tests that checkout's code with its own ``conf/``.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import dynobs

ROOT = Path(dynobs.__file__).resolve().parent.parent  # the code under test
CONF = ROOT / "conf"
GL = ["solver=ginzburg_landau", "progress=false", "tracking.rerun=false", "tracking.figures=false"]


def compose(overrides=(), hydra_cfg=False):
    from hydra import compose as hcompose
    from hydra import initialize_config_dir

    from dynobs.config import register_configs

    register_configs()
    with initialize_config_dir(version_base="1.3", config_dir=str(CONF)):
        return hcompose(config_name="config", overrides=list(overrides), return_hydra_config=hydra_cfg)


def run(tmp, cache, overrides=(), name="run"):
    """One GL run in-process (as ``python -m dynobs.run`` does after composing); its metrics."""
    from dynobs.run import execute

    ov = [*GL, f"data.cache_dir={cache}", f"tracking.results_table={tmp / 'results'}", *overrides]
    return execute(compose(ov), tmp / "runs" / name, ov)


def cli(args, cwd, **kw):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-m", "dynobs.run", *args], cwd=cwd, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kw)


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """A GL cache (datasets and POD) made once, and the FIT of a run on it."""
    tmp = tmp_path_factory.mktemp("clean")
    m = run(tmp, tmp / "cache")
    assert m["status"] == "ok"
    return tmp / "cache", m["fit_energy"]


@pytest.fixture
def cache(clean, tmp_path):
    """A private copy of the clean cache."""
    shutil.copytree(clean[0], tmp_path / "cache")
    return tmp_path / "cache"


def dataset_file(cache, role, name):
    (d,) = [p for p in (cache / "datasets").glob(f"ginzburg_landau-{role}-*") if p.is_dir()]
    return d / name


def trusted(tmp, cache, ref, name, overrides=()):
    """Run; return what the user got. A run that ends ``ok`` must give the clean FIT exactly."""
    try:
        m = run(tmp, cache, overrides, name)
    except Exception as exc:  # refused: the message must name the damaged file
        return "refused", str(exc)
    assert m["status"] != "ok" or m["fit_energy"] == ref, f"status ok with fit_energy {m['fit_energy']} != {ref}"
    return m["status"], m


# ---- 1. results from garbage, status ok; the POD cache keyed by the dataset's name -------------


def test_finite_garbage_in_cached_snapshots_is_never_used(cache, clean, tmp_path, caplog):
    snaps = dataset_file(cache, "learn", "snapshots.npy")
    a = np.load(snaps, mmap_mode="r")
    start, n = a.offset + 800 * a.shape[1] * 4, 600 * a.shape[1]  # samples 800..1399: POD and learning section
    del a
    with open(snaps, "r+b") as f:  # overwrite part of the data with finite garbage, same size
        f.seek(start)
        f.write(np.random.default_rng(0).normal(0, 1e3, n).astype(np.float32).tobytes())
    shutil.rmtree(cache / "pod")
    status, _ = trusted(tmp_path, cache, clean[1], "after-garbage")
    assert status == "ok"  # rebuilt, with a warning naming the file
    assert any("snapshots.npy" in r.getMessage() and r.levelname == "WARNING" for r in caplog.records)
    # a dataset deleted and re-simulated: the POD must follow the content, not the folder name
    for d in (cache / "datasets").glob("ginzburg_landau-learn-*"):
        shutil.rmtree(d) if d.is_dir() else d.unlink()
    assert trusted(tmp_path, cache, clean[1], "after-resimulation")[0] == "ok"


def test_pod_cache_follows_the_content_of_the_data(cache, clean, tmp_path):
    """A learning dataset replaced under the same name gets a new POD, never the old one."""
    ref = run(tmp_path, tmp_path / "fresh", ["data.seed_learn=5"], "seed5")["fit_energy"]
    (other,) = [p for p in (tmp_path / "fresh" / "datasets").glob("ginzburg_landau-learn-*") if p.is_dir()]
    target = dataset_file(cache, "learn", "meta.json").parent
    key = (target / "key.json").read_text()
    shutil.rmtree(target)
    shutil.copytree(other, target)  # another run's data under this name
    assert run(tmp_path, cache, [], "swapped")["fit_energy"] in (clean[1], ref)
    try:  # the same name, sound, other content (as after a change to the solver's code)
        from dynobs.data.integrity import seal
    except ImportError:
        return
    shutil.rmtree(target)
    shutil.copytree(other, target)
    (target / "key.json").write_text(key)
    seal(target, "dataset")
    assert run(tmp_path, cache, [], "resealed")["fit_energy"] == ref


# ---- 4. the NaN check ran once per dataset, ever; a deleted meta.json -----------------------------


def test_nan_in_cached_testing_signal_after_a_good_run(cache, clean, tmp_path):
    f = dataset_file(cache, "test", "signals.npz")
    with np.load(f) as z:
        arrays = {k: z[k].copy() for k in z.files}
    arrays["s"][500] = np.nan
    np.savez(f, **arrays)
    status, got = trusted(tmp_path, cache, clean[1], "nan-signal")
    assert status == "ok" or "signals.npz" in got


def test_nan_in_cached_learning_snapshots_even_with_its_mtime_restored(cache, clean, tmp_path):
    f = dataset_file(cache, "learn", "snapshots.npy")
    st = f.stat()
    a = np.load(f, mmap_mode="r+")
    a[1000, 5] = np.nan  # a POD snapshot
    a.flush()
    del a
    os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns))
    shutil.rmtree(cache / "pod")
    status, got = trusted(tmp_path, cache, clean[1], "nan-snapshots")
    assert status == "ok" or "snapshots.npy" in got


def test_deleted_meta_json_is_rebuilt_not_an_error_forever(cache, clean, tmp_path):
    dataset_file(cache, "learn", "meta.json").unlink()
    assert trusted(tmp_path, cache, clean[1], "no-meta-1")[0] == "ok"
    assert trusted(tmp_path, cache, clean[1], "no-meta-2")[0] == "ok"


def test_truncated_snapshots_are_rebuilt(cache, clean, tmp_path):
    f = dataset_file(cache, "test", "snapshots.npy")
    os.truncate(f, f.stat().st_size // 3)
    assert trusted(tmp_path, cache, clean[1], "truncated")[0] == "ok"


# ---- 5. bad values past the early checks ------------------------------------------------------------


@pytest.mark.parametrize("override, key", [
    ("ident.n_snap=-5", "ident.n_snap"), ("ident.n_snap=0", "ident.n_snap"), ("ident.n_snap=12", "ident.n_snap"),
    ("pod.dt=nan", "pod.dt"), ("solver.dt=nan", "solver.dt"), ("solver.mu0=nan", "solver.mu0"),
    ("solver.mu0=0.45", "solver.mu0"), ("solver.sigma_w=0", "solver.sigma_w"),
    ("ident=subspace ident.future_horizon=100000", "ident.n_snap"), ("ident.past_horizon=100000", "ident.past_horizon"),
    ("ident.past_horizon=5", "ident.past_horizon"), ("pod.k=40 ident.n_snap=100", "ident.n_snap"),
    ("validation.transient_window=inf", "validation.transient_window"),
])
def test_bad_values_fail_before_any_simulation_naming_the_key(tmp_path, override, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")) as err:
        run(tmp_path, tmp_path / "cache", override.split())
    assert "cannot convert" not in str(err.value)
    assert not (tmp_path / "cache").exists()  # nothing simulated
    assert not (tmp_path / "runs").exists()  # no run directory, no row
    assert not (tmp_path / "results.jsonl").exists()


# ---- 3. +key=value got past the strict schema ---------------------------------------------------------


@pytest.mark.parametrize("override, message", [
    ("+seed=3", "seed is not a config key"), ("+pod.kk=3", "did you mean pod.k"),
    ("++pod.kk=3", "did you mean pod.k"), ("++data.seed=4", "did you mean data.seed_"),
])
def test_unknown_keys_fail_whatever_the_prefix(tmp_path, override, message):
    with pytest.raises(ValueError, match=message):
        run(tmp_path, tmp_path / "cache", [override])
    assert not (tmp_path / "runs").exists() and not (tmp_path / "cache").exists()


def test_unknown_key_on_the_command_line_is_one_line_exit_2(tmp_path):
    p = cli([*GL, "+seed=3", f"tracking.results_table={tmp_path / 'results'}"], tmp_path)
    out, err = p.communicate(timeout=120)
    assert p.returncode == 2
    assert err.strip().splitlines() == [err.strip()] and "seed" in err
    assert not [f for f in tmp_path.rglob("*") if f.is_file()]  # no run directory, no row, no cache


# ---- 2. two runs started in the same second shared one run directory --------------------------------


def test_run_directories_differ_for_configs_composed_in_the_same_instant(monkeypatch):
    import datetime

    import hydra.core.utils
    from omegaconf import OmegaConf

    from dynobs import run as app

    instant = datetime.datetime(2026, 1, 2, 3, 4, 5)

    class Frozen(datetime.datetime):
        @classmethod
        def now(cls, tz=None):
            return instant

    monkeypatch.setattr(hydra.core.utils, "datetime", Frozen)  # what ${now:...} reads
    if hasattr(app, "_register"):
        app._register()
    a, b = compose(GL, hydra_cfg=True), compose(GL, hydra_cfg=True)
    dirs = {OmegaConf.select(a, "hydra.run.dir"), OmegaConf.select(b, "hydra.run.dir")}
    assert all("03-04-05" in d for d in dirs) and len(dirs) == 2


def test_two_runs_started_together_keep_their_own_directory_log_and_row(cache, tmp_path):
    common = [*GL, f"data.cache_dir={cache}", f"tracking.results_table={tmp_path / 'results'}"]
    procs = {k: cli([*common, f"pod.k={k}"], tmp_path) for k in (8, 10)}
    for k, p in procs.items():
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    logs = sorted((tmp_path / "outputs" / "runs").rglob("run.log"))
    assert len(logs) == 2
    ks = set()
    for log in logs:
        text = log.read_text()
        mine = {k for k in (8, 10) if f"k = {k}\n" in text}
        assert len(mine) == 1, text  # each log holds one run
        ks |= mine
        assert json.loads((log.parent / "metrics.json").read_text())["status"] == "ok"
    assert ks == {8, 10}
    import pandas as pd

    table = pd.read_parquet(tmp_path / "results.parquet")
    assert sorted(table["pod.k"]) == [8, 10]


# ---- 6. a killed run; a read-only cache; run-time errors under a long traceback ------------------------


def _wait_for(path, text, proc, timeout=120):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if path.exists() and text in path.read_text():
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    raise TimeoutError(f"{text!r} never appeared in {path}")


def test_killed_runs_are_recorded_and_shown_by_the_sweep_summary(cache, tmp_path):
    common = [*GL, "tracking.figures=true", f"data.cache_dir={cache}", f"tracking.results_table={tmp_path / 'results'}"]
    runs = tmp_path / "jobs"
    sigs = {"term": signal.SIGTERM, "kill": signal.SIGKILL}
    procs = {name: cli([*common, f"hydra.run.dir={runs / name}", f"ident.section={len(name)}"], tmp_path)
             for name in sigs}
    for name, p in procs.items():  # both are writing their figures (or identifying)
        _wait_for(runs / name / "run.log", "identification", p)
    for name, p in procs.items():
        p.send_signal(sigs[name])
    for name, p in procs.items():
        p.communicate(timeout=60)
        assert p.returncode == (143 if name == "term" else -9)
    assert json.loads((runs / "term" / "metrics.json").read_text())["status"] == "killed"
    from dynobs.tracking.tables import collect_runs, load_results

    table = load_results(tmp_path / "results").set_index("run_dir")
    assert table.loc[str(runs / "term"), "status"] == "killed"
    assert table.loc[str(runs / "kill"), "status"] == "incomplete"
    jobs = collect_runs(runs)
    assert dict(zip(jobs["run_dir"], jobs["status"])) == {str(runs / "term"): "killed", str(runs / "kill"): "incomplete"}
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    (runs / "multirun.yaml").write_text("{}")  # the sweep of an older dynobs (no plan): what it holds is read
    r = subprocess.run([sys.executable, "-m", "dynobs.sweep", str(runs)], env=env, capture_output=True, text=True,
                       timeout=120)
    shown = r.stdout + r.stderr
    assert "killed job" in shown and "incomplete job" in shown and "1 killed, 1 incomplete" in shown


def _can_mount_read_only(tmp):
    (tmp / "ro").mkdir()
    r = subprocess.run(["unshare", "-m", "sh", "-c", f"mount --bind {tmp}/ro {tmp}/ro && "
                        f"mount -o remount,bind,ro {tmp}/ro && ! touch {tmp}/ro/x"], capture_output=True)
    return r.returncode == 0


def test_a_complete_read_only_cache_is_usable(cache, clean, tmp_path):
    if shutil.which("unshare") is None or not _can_mount_read_only(tmp_path):
        pytest.skip("needs a private mount namespace (unshare -m) to mount the cache read-only")
    args = " ".join([*GL, f"data.cache_dir={cache}", f"tracking.results_table={tmp_path / 'results'}",
                     f"hydra.run.dir={tmp_path / 'run'}"])
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    script = f"mount --bind {cache} {cache} && mount -o remount,bind,ro {cache} && {sys.executable} -m dynobs.run {args}"
    r = subprocess.run(["unshare", "-m", "sh", "-c", script], cwd=tmp_path, env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["status"] == "ok" and m["fit_energy"] == pytest.approx(clean[1], rel=0, abs=1e-12)


def test_a_run_time_error_is_one_line_and_its_traceback_is_in_the_run_log(tmp_path):
    blocker = tmp_path / "not-a-directory"
    blocker.write_text("")
    p = cli([*GL, f"data.cache_dir={blocker}", f"tracking.results_table={tmp_path / 'results'}",
             f"hydra.run.dir={tmp_path / 'run'}"], tmp_path)
    out, err = p.communicate(timeout=120)
    assert p.returncode == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "data.cache_dir" in lines[0], err
    assert "Traceback" not in out + err
    assert "Traceback" in (tmp_path / "run" / "run.log").read_text()
    assert "Traceback" in (tmp_path / "run" / "error.txt").read_text()
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["status"] == "failed"


# ---- the impulse-response cache of the boundary-layer solver (tiny grid) ------------------------------


@pytest.fixture(scope="module")
def impulse_ref(tmp_path_factory):
    """A tiny-grid system, and its impulse response cached once (an entry to copy)."""
    import dynobs.solver.blasius as bl
    from dynobs.solver.blasius.operators import build_system
    from dynobs.solver.blasius.run import impulse_response

    system = build_system(bl.Config(grid="tiny", impulse_time=200.0, checkpoint_seconds=1e-9))
    cache = tmp_path_factory.mktemp("impulse")
    with pytest.warns(RuntimeWarning, match="not decayed"):
        ir = impulse_response(system, cache_dir=cache, progress=False)
    return system, cache, np.array(ir.snapshots), np.array(ir.signals)


def _impulse_damages():
    def garbage_keep_mtime(f):
        st = f.stat()
        with open(f, "r+b") as fh:
            fh.seek(st.st_size - 800)
            fh.write(np.random.default_rng(1).normal(size=100).tobytes())
        os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns))

    return {
        "truncated snapshots.npy": ("snapshots.npy", lambda f: os.truncate(f, f.stat().st_size // 2)),
        "garbage in snapshots.npy, mtime restored": ("snapshots.npy", garbage_keep_mtime),
        "NaN in signals.npy": ("signals.npy", lambda f: f.write_bytes(f.read_bytes()[:-8] + np.float64(np.nan).tobytes())),
        "deleted done.json": ("done.json", lambda f: f.unlink()),
    }


@pytest.mark.filterwarnings("ignore:impulse response not decayed")
@pytest.mark.parametrize("fault", list(_impulse_damages()))
def test_a_damaged_impulse_response_is_recomputed_identically(impulse_ref, tmp_path, fault):
    from dynobs.solver.blasius.run import impulse_response

    system, cache, snaps, sig = impulse_ref
    shutil.copytree(cache, tmp_path / "c")
    (entry,) = (tmp_path / "c").glob("blasius-impulse-w-*[!l]")  # one of the three the stepping made
    name, damage = _impulse_damages()[fault]
    damage(entry / name)
    ir = impulse_response(system, cache_dir=tmp_path / "c", progress=False)
    np.testing.assert_array_equal(ir.snapshots, snaps)
    np.testing.assert_array_equal(ir.signals, sig)


@pytest.mark.filterwarnings("ignore:impulse response not decayed")
def test_an_interrupted_impulse_response_resumes_bit_identically(impulse_ref, tmp_path, monkeypatch, caplog):
    import logging

    from dynobs.solver.blasius import run as blrun
    from dynobs.solver.blasius.stepper import CrankNicolson

    system, _, snaps, sig = impulse_ref
    orig, calls = CrankNicolson.advance, {"n": 0}

    def advance(self, *a, **k):
        calls["n"] += 1
        if calls["n"] == 17:
            raise KeyboardInterrupt
        return orig(self, *a, **k)

    monkeypatch.setattr(CrankNicolson, "advance", advance)
    with pytest.raises(KeyboardInterrupt):
        blrun.impulse_response(system, cache_dir=tmp_path, progress=False)
    assert [p.name for p in tmp_path.iterdir() if p.is_dir()] == [p.name for p in tmp_path.glob("*.partial")]
    monkeypatch.undo()
    caplog.set_level(logging.INFO)
    ir = blrun.impulse_response(system, cache_dir=tmp_path, progress=False)
    assert "resuming impulse response at lag" in caplog.text
    np.testing.assert_array_equal(ir.snapshots, snaps)
    np.testing.assert_array_equal(ir.signals, sig)


@pytest.mark.slow
def test_fault_injection_battery(tmp_path):
    """benchmarks/fault_injection.py: 20+ faults, none gives an untrusted result, a lost run or a stuck cache."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "fault_injection.py"), "--workdir", str(tmp_path)],
                       env=env, capture_output=True, text=True, timeout=7200)
    rows = [ln for ln in r.stdout.splitlines() if ln.startswith("| ") and ln[2].isdigit()]
    assert r.returncode == 0 and len(rows) >= 20, r.stdout[-5000:] + r.stderr[-2000:]
