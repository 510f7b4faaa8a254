"""The app end to end on the Ginzburg–Landau amplifier: artefacts, recording, results table."""

import json
from importlib.metadata import version

import numpy as np
import pandas as pd
import pytest

from dynobs.run import ConfigError, execute
from dynobs.tracking.rerun import read_recording
from dynobs.version import code_version


def test_ginzburg_landau_run_writes_every_artefact(compose_cfg, tmp_path):
    overrides = [
        "solver=ginzburg_landau",
        f"data.cache_dir={tmp_path / 'cache'}",
        f"tracking.results_table={tmp_path / 'runs' / 'results'}",
        "validation.fields_at=[110,200,300]",
    ]
    run_dir = tmp_path / "runs" / "one"
    metrics = execute(compose_cfg(overrides), run_dir, overrides)
    assert metrics["status"] == "ok"
    assert metrics["fit_energy"] >= 90.0
    assert metrics["rho_A_s"] < 1.0
    on_disk = json.loads((run_dir / "metrics.json").read_text())
    for key in ("fit_energy", "fit_y1", "fit_y10", "fit_cp", "pod_energy_10", "rho_A_s", "rho_A_w",
                "seconds_pod", "seconds_ident", "seconds_validation", "status"):
        assert key in on_disk
    # the code that ran: the package's version (and, from a checkout, its commit) in metrics and row
    row = json.loads((run_dir / "row.json").read_text())
    assert {k: on_disk.get(k) for k in code_version()} == {k: row.get(k) for k in code_version()} == code_version()
    assert on_disk["dynobs_version"] == version("dynobs")
    for fig in ("fig05_pod_eigenvalues", "fig06_spectrum_s", "fig07_learning_data", "fig08_validation",
                "fig09_fields", "fig11_sensor_error", "fig12_mode_energy"):
        assert (run_dir / f"{fig}.png").stat().st_size > 1000
    # the recording reads back with Rerun's reader: entity paths and row counts
    rows = read_recording(run_dir / "run.rrd")
    n_val = int(round((1100 - 100) / 0.5)) + 1  # samples from validation.t_start to the end
    for e in ("observer/energy/true", "observer/energy/estimated", "observer/y1/true", "observer/y1/estimated",
              "observer/y10/true", "observer/y10/estimated", "observer/cp/true", "observer/cp/estimated"):
        assert rows[e] == n_val, e
    assert rows["signals/s"] == int(round(1100 / 0.5)) + 1
    assert rows["pod/eigenvalues"] == 1
    assert {f"pod/modes/{j}" for j in range(1, 5)} <= set(rows)
    assert rows["fields/true"] == rows["fields/estimated"] == 3
    # the results table has a row with the run's keys and metrics
    table = pd.read_parquet(tmp_path / "runs" / "results.parquet")
    assert len(table) == 1
    assert table.loc[0, "pod.k"] == 12 and table.loc[0, "status"] == "ok"
    assert np.isclose(table.loc[0, "fit_energy"], metrics["fit_energy"])
    assert (tmp_path / "runs" / "results.csv").exists()


def test_a_bad_config_fails_before_any_work_and_leaves_no_artefacts(compose_cfg, tmp_path):
    overrides = ["solver=ginzburg_landau", "pod.k=5000", f"data.cache_dir={tmp_path / 'cache'}",
                 f"tracking.results_table={tmp_path / 'results'}"]
    run_dir = tmp_path / "run"
    with pytest.raises(ConfigError, match="pod.k=5000"):
        execute(compose_cfg(overrides), run_dir, overrides)
    assert not (tmp_path / "cache").exists()  # nothing simulated
    assert not run_dir.exists()  # nothing written
    assert not (tmp_path / "results.jsonl").exists()  # no row in the results table


def test_slurm_launcher_config_composes(compose_cfg):
    from hydra import compose, initialize_config_dir

    from tests.conftest import CONF

    with initialize_config_dir(version_base="1.3", config_dir=str(CONF)):
        cfg = compose(config_name="config", overrides=["hydra/launcher=slurm", "+sweep=fig10_nsnap"],
                      return_hydra_config=True)
    assert cfg.hydra.launcher._target_.endswith("SlurmLauncher")
    assert cfg.hydra.launcher.cpus_per_task == 1
    assert "ident.n_snap" in cfg.hydra.sweeper.params


def test_a_running_row_reads_incomplete_once_its_process_is_gone_or_its_pid_reused(tmp_path):
    import os
    import socket
    import subprocess
    import sys

    from dynobs.tracking.tables import append_row, load_results, process_start

    me = {"host": socket.gethostname(), "pid": os.getpid(), "pid_start": process_start(os.getpid())}
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    rows = {
        "alive": me,
        "reused": {**me, "pid_start": me["pid_start"] - 1},  # the pid now belongs to another process
        "dead": {**me, "pid": int(dead.stdout)},
        "elsewhere": {**me, "host": "another-node", "pid": int(dead.stdout)},  # cannot tell: still running
    }
    for rid, ident in rows.items():
        append_row(tmp_path / "results", {"run_id": rid, "status": "running", **ident})
    append_row(tmp_path / "results", {"run_id": "done", "status": "killed", **me})
    got = load_results(tmp_path / "results").set_index("run_id")["status"].to_dict()
    assert got == {"alive": "running", "reused": "incomplete", "dead": "incomplete", "elsewhere": "running",
                   "done": "killed"}


def test_the_cache_follows_DYNOBS_CACHE_DIR_whatever_the_working_directory(compose_cfg, monkeypatch, tmp_path):
    from omegaconf import OmegaConf

    monkeypatch.delenv("DYNOBS_CACHE_DIR", raising=False)
    assert OmegaConf.to_object(compose_cfg()).data.cache_dir == "outputs/cache"
    monkeypatch.setenv("DYNOBS_CACHE_DIR", str(tmp_path / "shared"))
    assert OmegaConf.to_object(compose_cfg()).data.cache_dir == str(tmp_path / "shared")
    assert OmegaConf.to_object(compose_cfg(["data.cache_dir=elsewhere"])).data.cache_dir == "elsewhere"


def test_a_run_about_to_fill_an_empty_cache_names_it(tmp_path, caplog, monkeypatch):
    from dynobs import run

    monkeypatch.chdir(tmp_path)
    with caplog.at_level("INFO", logger="dynobs.run"):
        run._announce_new_cache(tmp_path.joinpath("outputs", "cache").relative_to(tmp_path))
    assert f"data cache {tmp_path / 'outputs' / 'cache'} is empty" in caplog.text
    caplog.clear()
    (tmp_path / "outputs" / "cache" / "datasets").mkdir(parents=True)
    with caplog.at_level("INFO", logger="dynobs.run"):
        run._announce_new_cache(tmp_path / "outputs" / "cache")
    assert "is empty" not in caplog.text


def test_ctrl_c_while_the_command_starts_is_one_line(monkeypatch, capsys):
    import os
    import signal
    import time

    from dynobs import run

    def start_up():  # a Ctrl-C that lands while the modules load, before Hydra starts the job
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(5)

    monkeypatch.setattr(run, "_main", start_up)
    before = signal.getsignal(signal.SIGINT)
    try:
        with pytest.raises(SystemExit) as exc:
            run.main()
    finally:
        signal.signal(signal.SIGINT, before)
    assert exc.value.code == 130
    assert capsys.readouterr().err.strip().splitlines() == [
        "interrupted (Ctrl-C) before the run started; nothing was computed"]
