"""The tasks on a file source (source=file): the comparison, the control task, sweeps, on GL-made datasets."""

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from dynobs import stages as P
from dynobs.data.open_format import export_zarr
from dynobs.run import ConfigError, prepare
from dynobs.tasks import compare as T_cmp
from dynobs.tasks import observer as T_obs

from .conftest import compose

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """GL learning and testing runs as open-format files with a third sensor p0 (the real part at the
    grid point nearest x = 0), and the learning run again with an actuator signal."""
    root = tmp_path_factory.mktemp("files")
    cfg, _, plan = prepare(compose(["solver=ginzburg_landau", f"data.cache_dir={root / 'cache'}", "progress=false"]))
    learn, test = P.get_datasets(cfg, plan, root / "cache")
    i0 = int(np.argmin(np.abs(learn.grid.coords["x"])))  # component re first: the snapshot's index i0
    meta = {"sensor_x": {"s": cfg.solver.x_s, "cp": cfg.solver.x_cp, "p0": float(learn.grid.coords["x"][i0])}}
    for name, ds in (("learn", learn), ("test", test)):
        p0 = np.asarray(ds.snapshot_data[:, i0], float)
        export_zarr(dataclasses.replace(ds, sensors={**ds.sensors, "p0": p0}, meta={**ds.meta, **meta}),
                    root / f"{name}.zarr")
    u = np.random.default_rng(5).standard_normal(learn.n_time)
    export_zarr(dataclasses.replace(learn, sensors={**learn.sensors, "u": u}), root / "learn_u.zarr")
    return root


def _file(root, *extra, learn="learn.zarr"):
    return ["source=file", f"source.path={root / learn}", f"source.path_test={root / 'test.zarr'}",
            "source.sensor=s", "source.cp=cp", f"data.cache_dir={root / 'cache'}", "progress=false", *extra]


def test_comparison_on_a_file_with_lse_from_any_of_its_sensors(files):
    cfg, _, plan = prepare(compose(_file(files, "experiment=compare_file",
                                         "compare.estimators.lse_sensors.sensors=[s,p0]")))
    res = T_cmp.run(cfg, plan)
    rows = {r["estimator"]: r for r in res.table}
    assert list(rows) == ["observer", "lse_sensors", "lse_delay_s"]
    assert rows["lse_sensors"]["sensors"] == "s p0" and rows["lse_sensors"]["n_sensors"] == 2
    assert rows["lse_sensors"]["n_parameters"] == 2 * cfg.pod.k  # R~ of (5.1): k modes x 2 sensors
    ocfg, _, oplan = prepare(compose(_file(files)))
    assert rows["observer"]["fit_energy"] == T_obs.run(ocfg, oplan).metrics["fit_energy"]  # the same observer
    assert all(np.isfinite(rows[n]["fit_energy"]) for n in rows)
    # a sensor the file does not hold is refused before any work, listing those it holds
    with pytest.raises(ConfigError, match=r"needs the signals \['q9'\].*'p0'"):
        prepare(compose(_file(files, "experiment=compare_file", "compare.estimators.lse_sensors.sensors=[s,q9]")))


@pytest.mark.parametrize("estimator, capability", [("galerkin_kalman", "full_state"), ("true_kalman", "true_system")])
def test_estimators_that_need_the_flows_operator_are_refused_on_a_file(files, estimator, capability):
    with pytest.raises(ConfigError, match=rf"'{capability}'.*solver=file does not provide.*sensor signals only"):
        prepare(compose(_file(files, "task=compare", f"+estimator=[observer,{estimator}]")))


def test_control_on_a_file_without_an_actuator_signal_is_refused_in_one_line_saying_what_it_lacks(files):
    with pytest.raises(ConfigError) as exc:
        prepare(compose(_file(files, "experiment=control", "pod.k=12", learn="learn.zarr")))
    line = str(exc.value)
    assert "\n" not in line and "capability 'actuator_signal'" in line and "learn.zarr holds no actuator signal" in line


def test_control_on_a_file_with_an_actuator_signal_designs_only(files):
    """The loop is not closed from a record (tests/test_control_record.py checks the design itself)."""
    from dynobs.tasks.control import closes_loop

    cfg, _, _ = prepare(compose(_file(files, "experiment=control", "pod.k=12", learn="learn_u.zarr")))
    assert not closes_loop(cfg)


def test_a_file_with_an_actuator_signal_round_trips_it(files):
    from dynobs.data.open_format import open_zarr

    ds = open_zarr(files / "learn_u.zarr")
    assert ds.meta["has_actuator"] and "u" in ds.sensors
    assert np.array_equal(ds.sensors["u"], np.random.default_rng(5).standard_normal(ds.n_time))
    assert "u" not in ds.meta["sensor_kind"]  # the actuator is not one of the sensors


@pytest.mark.slow
def test_two_job_sweep_on_a_file(files, tmp_path):
    """A multirun on a file source: two jobs, each in its own process, aggregated at the end."""
    sweep_dir = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "dynobs.run", "-m", *_file(files, "pod.k=8,12"), "tracking.rerun=false",
           "tracking.figures=false", f"tracking.results_table={tmp_path / 'results'}", f"hydra.sweep.dir={sweep_dir}"]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    summary = pd.read_csv(sweep_dir / "summary.csv")
    assert list(summary["pod.k"]) == [8, 12] and list(summary["n_ok"]) == [1, 1]
    ocfg, _, oplan = prepare(compose(_file(files)))
    fit12 = T_obs.run(ocfg, oplan).metrics["fit_energy"]
    assert summary.loc[summary["pod.k"] == 12, "fit_energy_mean"].item() == pytest.approx(fit12, abs=1e-9)
