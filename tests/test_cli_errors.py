"""The console of ``python -m dynobs.run``: one line per error, named for what it is.

``config error`` (exit 2) only for the config and the command line, with the choices of a
misspelt group and the closest one; ``error`` (exit 1) for the rest; command lines that
cannot do what they read refused; any locale.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

import dynobs
from dynobs.cli_errors import describe_error, refuse_argv

ROOT = Path(dynobs.__file__).resolve().parent.parent
GL = ["solver=ginzburg_landau", "progress=false", "tracking.rerun=false", "tracking.figures=false"]


def cli(args, cwd, env=None, timeout=120):
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT), **(env or {})}
    env.pop("HYDRA_FULL_ERROR", None)
    return subprocess.run([sys.executable, "-m", "dynobs.run", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout)


@pytest.mark.parametrize("args, expect", [
    (["solver=blasus"], ["config error: solver=blasus", "blasius, file, ginzburg_landau", "did you mean blasius"]),
    (["-m", "+sweep=fig10_nsap"], ["config error: sweep=fig10_nsap", "fig10_k", "did you mean fig10_nsnap"]),
    (["-m", "sweep=fig10_k"], ["config error:", "+sweep=fig10_k"]),
    (["+sweep=fig10_k"], ["config error:", "add -m"]),
    (["pod.k=-3", *GL], ["config error: pod.k=-3 must be >= 1"]),
    (["experiment=compare_gl", "source=file"], ["config error: In 'source/file'", "Key 'path' not in"]),
])
def test_console_errors_are_one_line_with_what_to_type(tmp_path, args, expect):
    r = cli([*args, f"hydra.run.dir={tmp_path / 'run'}", f"tracking.results_table={tmp_path / 'results'}"],
            tmp_path)
    assert r.returncode == 2, r.stderr
    line = r.stderr.strip()
    assert len(line.splitlines()) == 1, line
    for text in expect:
        assert text in line
    assert "larger than the snapshots" not in line
    assert not (tmp_path / "run").exists()


def test_errors_that_are_not_config_errors_are_not_called_so():
    line, rc = describe_error(OSError(28, "No space left on device", "/x/.hydra/config.yaml"))
    assert rc == 1 and line.startswith("error: OSError") and "No space left" in line and "config error" not in line
    line, rc = describe_error(RuntimeError("A worker process managed by the executor was unexpectedly terminated"))
    assert rc == 1 and line.startswith("error: RuntimeError")
    assert describe_error(KeyboardInterrupt())[1] == 130


def test_hydra_raises_its_errors_under_its_documented_switch(tmp_path):
    """Fails if Hydra stops re-raising under HYDRA_FULL_ERROR=1 (what the one-line report relies on)."""
    from hydra import compose, initialize_config_dir
    from hydra.errors import ConfigCompositionException, MissingConfigException

    from dynobs.config import register_configs

    register_configs()
    with initialize_config_dir(version_base="1.3", config_dir=str(ROOT / "conf")):
        with pytest.raises(MissingConfigException) as exc:
            compose(config_name="config", overrides=["solver=blasus"])
    assert exc.value.options and "blasius" in exc.value.options
    assert isinstance(exc.value, ConfigCompositionException)
    line, rc = describe_error(exc.value)
    assert rc == 2 and "did you mean blasius" in line
    r = subprocess.run([sys.executable, "-c", "import hydra._internal.utils as u, inspect; "
                        "print('HYDRA_FULL_ERROR' in inspect.getsource(u.run_and_report))"],
                       capture_output=True, text=True, timeout=60)
    assert r.stdout.strip() == "True"


def test_refused_command_lines():
    assert refuse_argv(["-m", "+sweep=fig10_k"]) is None
    assert refuse_argv(["--multirun", "+sweep=fig10_k", "solver=ginzburg_landau"]) is None
    assert "add -m" in refuse_argv(["+sweep=fig10_k"])
    assert "+sweep=noise" in refuse_argv(["-m", "sweep=noise"])


def test_help_and_errors_under_a_c_locale(tmp_path):
    env = {"LC_ALL": "C", "LANG": "C", "PYTHONUTF8": "0", "PYTHONIOENCODING": ""}
    r = cli(["--help"], tmp_path, env=env)
    assert r.returncode == 0 and "Traceback" not in r.stderr
    r = cli(["solver=blasus"], tmp_path, env=env)
    assert r.returncode == 2 and "did you mean" in r.stderr


def test_a_reused_run_directory_is_refused_before_anything_is_written(tmp_path):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "metrics.json").write_text('{"status": "ok", "fit_energy": 98.0}')
    r = cli([*GL, f"hydra.run.dir={run_dir}", f"tracking.results_table={tmp_path / 'results'}"], tmp_path)
    assert r.returncode == 2 and "already holds a run" in r.stderr
    assert sorted(p.name for p in run_dir.iterdir()) == ["metrics.json"]
