"""The control task on a recorded flow (source=file with an actuator signal): the design only.

The Ginzburg–Landau control task's own data (the learning run driven by the excitation u,
the testing run) are written out in the open dataset format; the control task on those
files must identify the same (6.1), design the same LQR and validate with the same FIT as
the built-in run on the same data, bit for bit: the snapshots are float32 in both stores
and the signals float64, so the round trip is exact and every later stage sees the same
numbers.
"""

import dataclasses
import json

import numpy as np
import pytest

from dynobs import load_controller
from dynobs.control import closed_loop as cl
from dynobs.control.excitation import excitation_signal
from dynobs.data.open_format import export_zarr
from dynobs.run import ConfigError, prepare
from dynobs.tasks import control as T_ctl
from dynobs.tasks import control_record as T_rec
from dynobs.tasks.metrics import CONTROL, NOT_EVALUATED, NOT_EVALUATED_WHY
from dynobs.tracking.artefacts import write_artefacts

from .conftest import compose

GL = ["solver=ginzburg_landau", "experiment=control", "pod.k=12", "control.reference=false", "progress=false"]


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    """The built-in GL control run and its data as files: the learning run with its excitation,
    the testing run, the testing run without its downstream sensor, and a forced testing run
    (the testing run plus the response to a second excitation, as the built-in validation makes it)."""
    root = tmp_path_factory.mktemp("records")
    cache = root / "cache"
    cfg, _, plan = prepare(compose([*GL, f"data.cache_dir={cache}"]))
    learn, test = T_ctl.get_control_datasets(cfg, plan, cache)
    export_zarr(learn, root / "learn_u.zarr")
    export_zarr(test, root / "test.zarr")
    no_u = {k: v for k, v in learn.sensors.items() if k != "u"}
    export_zarr(dataclasses.replace(learn, sensors=no_u), root / "learn.zarr")
    export_zarr(dataclasses.replace(learn, sensors={k: v for k, v in learn.sensors.items() if k != "cp"}),
                root / "learn_u_no_cp.zarr")
    ex = cfg.control.excitation
    u_val = excitation_signal(ex, plan.n_test, np.random.default_rng(ex.seed_test))
    ir = T_ctl.get_actuator_response(cfg, cache)
    V = cl.add_response(np.asarray(test.snapshot_data, float).T, np.asarray(ir.snapshots, float).T, u_val).T
    forced = dataclasses.replace(test, s=cl.add_response(test.s, ir.signals["s"], u_val), snapshot_data=V,
                                 sensors={"cp": cl.add_response(test.sensors["cp"], ir.signals["cp"], u_val),
                                          "u": u_val})
    export_zarr(forced, root / "test_forced.zarr")
    res = T_ctl.run(cfg, plan)
    return root, cfg, res


def _file(root, *extra, learn="learn_u.zarr", test="test.zarr"):
    return ["source=file", f"source.path={root / learn}", f"source.path_test={root / test}", "source.sensor=s",
            "experiment=control", "pod.k=12", "control.reference=false", f"data.cache_dir={root / 'cache'}",
            "progress=false", *extra]


def _same_config_but_the_source(a, b) -> None:
    """Every stage's config equal but where the data are cached and the instants of the fields open vs closed
    loop (the design only draws none)."""
    skip = ("cache_dir", "fields_at")
    for group in ("data", "pod", "ident", "validation", "control"):
        da, db = dataclasses.asdict(getattr(a, group)), dataclasses.asdict(getattr(b, group))
        assert {k: v for k, v in da.items() if k not in skip} == {k: v for k, v in db.items() if k not in skip}


def test_design_on_the_file_equals_the_built_in_design_bit_for_bit(records):
    root, cfg, built = records
    fcfg, _, fplan = prepare(compose(_file(root)))
    _same_config_but_the_source(cfg, fcfg)
    res = T_ctl.run(fcfg, fplan)
    assert isinstance(res, T_rec.ControlDesignResult) and not res.loop_evaluated and not res.forced
    for name in ("A_s", "L", "B_u", "C", "C_p", "A_w"):  # (6.1), (4.6), (4.8)
        assert np.array_equal(getattr(res.cmodel, name), getattr(built.cmodel, name)), name
    assert np.array_equal(res.lqr.K, built.lqr.K) and np.array_equal(res.lqr.P, built.lqr.P)
    for key in ("fit_energy", "rho_A_s", "rho_A_w", "rho_A_identified", "dare_residual", "rho_design",
                "rho_feedforward", "pod_energy_10", "past_horizon"):
        assert res.metrics[key] == built.metrics[key], key
    m = res.metrics
    assert m.get("status", "ok") == "ok" and not CONTROL.undeclared(m) and CONTROL.required(m) <= set(m)
    left_out = set(m[NOT_EVALUATED].split())
    assert {"energy_reduction", "cp_rms_reduction", "rho_closed_loop", "fit_energy_both"} <= left_out
    assert not left_out & set(m)  # left out, not written as NaN
    why = m[NOT_EVALUATED_WHY]
    assert "\n" not in why and "capability 'actuator'" in why and "flow's response to the actuator" in why


def test_forced_testing_record_gives_the_built_in_fit_with_both_inputs(records):
    """The testing record driven by u: FIT with the record's u equals the built-in fit_energy_both to 1e-6
    points (measured: 9e-8), the difference from the forced snapshots stored in float32 (float32 rounding,
    6e-8 relative per value; the built-in adds the response to the POD coefficients in float64)."""
    root, _, built = records
    fcfg, _, fplan = prepare(compose(_file(root, test="test_forced.zarr")))
    res = T_ctl.run(fcfg, fplan)
    assert res.forced and "fit_energy" not in res.metrics and "fit_energy" in res.metrics[NOT_EVALUATED].split()
    assert res.metrics["fit_energy_both"] == pytest.approx(built.metrics["fit_energy_both"], abs=1e-6)


def test_the_exported_controller_of_the_file_run_equals_the_built_in_one(records, tmp_path):
    root, cfg, built = records
    fcfg, _, fplan = prepare(compose(_file(root, "tracking.figures=false")))
    res = T_ctl.run(fcfg, fplan)
    (tmp_path / "file").mkdir()
    (tmp_path / "built").mkdir()
    write_artefacts(fcfg, res, tmp_path / "file")
    write_artefacts(dataclasses.replace(cfg, tracking=fcfg.tracking), built, tmp_path / "built")
    a, b = load_controller(tmp_path / "file" / "controller.nc"), load_controller(tmp_path / "built" / "controller.nc")
    for name in ("A_s", "L", "B_u", "K", "C", "C_p", "A_w"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.dt == b.dt and np.array_equal(a.basis.modes, b.basis.modes)
    report = (tmp_path / "file" / "report.md").read_text()
    assert "design only" in report and "capability 'actuator'" in report
    assert (tmp_path / "file" / "run.rrd").stat().st_size > 0


def test_a_design_only_run_ends_ok_and_its_row_says_the_loop_was_not_evaluated(records, tmp_path):
    import pandas as pd

    from dynobs.run import execute

    root, _, _ = records
    table = tmp_path / "results"
    dcfg = compose(_file(root, "tracking.figures=false", f"tracking.results_table={table}"))
    m = execute(dcfg, tmp_path / "run", ["source=file", "task=control"])
    assert m["status"] == "ok" and m["error"] == ""
    saved = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert saved[NOT_EVALUATED] == m[NOT_EVALUATED] and "energy_reduction" not in saved
    rows = pd.read_csv(f"{table}.csv")
    assert rows["status"].iloc[-1] == "ok" and "energy_reduction" in rows[NOT_EVALUATED].iloc[-1]


def test_control_on_a_file_without_an_actuator_signal_is_refused_in_one_line(records):
    root, _, _ = records
    with pytest.raises(ConfigError) as exc:
        prepare(compose(_file(root, learn="learn.zarr")))
    line = str(exc.value)
    assert "\n" not in line and "capability 'actuator_signal'" in line and "learn.zarr holds no actuator signal" in line


def test_the_cp_objective_on_a_file_without_a_downstream_sensor_names_the_key(records):
    root, _, _ = records
    with pytest.raises(ConfigError, match=r"^solver\.cp is empty and .*learn_u_no_cp\.zarr names no default"):
        prepare(compose(_file(root, "control=lqr_cp", learn="learn_u_no_cp.zarr")))


def test_the_design_only_artefacts_read_only_metrics_declared_and_written(records, tmp_path):
    from .test_tasks import KeyLog

    root, _, _ = records
    fcfg, _, fplan = prepare(compose(_file(root)))
    res = T_ctl.run(fcfg, fplan)
    m = KeyLog(res.metrics)
    write_artefacts(fcfg, dataclasses.replace(res, metrics=m), tmp_path)
    required = CONTROL.required(dict(m))
    assert m.read and not CONTROL.undeclared(m.read) and m.required <= set(m)
    assert not {k for k in m.read if k not in m and k in required}


def test_metrics_may_leave_out_only_waivable_keys_and_must_say_why():
    with pytest.raises(ValueError, match="only .* may be left out"):
        CONTROL.required({NOT_EVALUATED: "rho_A_s", NOT_EVALUATED_WHY: "x"})
    with pytest.raises(ValueError, match="without saying why"):
        CONTROL.required({NOT_EVALUATED: "energy_reduction"})
    assert CONTROL.required({}) == CONTROL.always


def test_an_actuator_signal_imported_by_its_role_feeds_the_design(records, tmp_path):
    """The learning run with its excitation as a plain netCDF file (another code's names), imported with
    ``python -m dynobs.data import ... --actuator VAR``: the design on it is the built-in one."""
    import xarray as xr

    from dynobs.data.__main__ import main as data_main

    root, cfg, built = records
    plan_learn = T_ctl.get_control_datasets(cfg, built.plan, root / "cache")[0]
    f = plan_learn.grid.to_fields(np.asarray(plan_learn.snapshots))  # (2, nx, n_time), float32
    w = plan_learn.grid.to_fields(plan_learn.weights)
    assert np.array_equal(w[0], w[1])
    xr.Dataset({"ur": (("x", "t"), f[0]), "ui": (("x", "t"), f[1]), "wr": (("x",), w[0]),
                "sig_s": (("t",), plan_learn.s), "sig_cp": (("t",), plan_learn.sensors["cp"]),
                "u_act": (("t",), plan_learn.sensors["u"])},
               coords={"x": plan_learn.grid.coords["x"], "t": plan_learn.t}).to_netcdf(tmp_path / "learn.nc")
    argv = ["import", str(tmp_path / "learn.nc"), "--to", str(tmp_path / "learn_u.zarr"), "--components", "ur,ui",
            "--grid", "x", "--time", "t", "--weights", "wr", "--sensor", "s=sig_s", "--sensor", "cp=sig_cp",
            "--input-sensor", "s", "--downstream-sensor", "cp", "--actuator", "u_act"]
    assert data_main(argv) == 0
    fcfg, _, fplan = prepare(compose(_file(root, learn=tmp_path / "learn_u.zarr")))
    res = T_ctl.run(fcfg, fplan)
    assert np.array_equal(res.cmodel.B_u, built.cmodel.B_u) and np.array_equal(res.lqr.K, built.lqr.K)
    assert res.metrics["fit_energy"] == built.metrics["fit_energy"]


def test_the_file_source_declares_a_recorded_actuator_signal_by_its_data_never_the_actuator(records):
    from dynobs.sources import capabilities, provides

    root, _, _ = records
    with_u, without = (prepare(compose(_file(root, "task=observer", "control=none", learn=n)))[0].solver
                       for n in ("learn_u.zarr", "learn.zarr"))
    assert provides("file", "actuator_signal", with_u) and not provides("file", "actuator_signal", without)
    assert not provides("file", "actuator", with_u)
    assert capabilities("file") == {"load"}  # without a config: what every file provides


def test_the_readme_commands_of_the_control_task_on_the_example_record(tmp_path):
    """``python -m dynobs.solver.example --netcdf --actuator``, the import with ``--actuator u`` and the control
    experiment on the record split at 3650: a design-only run whose testing part is forced by u."""
    from dynobs.data.__main__ import main as data_main
    from dynobs.solver.example import write_example_netcdf

    write_example_netcdf(tmp_path, actuator=True)
    assert data_main(["import", str(tmp_path / "run.nc"), "--to", str(tmp_path / "run_u.zarr"), "--time", "t",
                      "--components", "ur,ui", "--grid", "x", "--weights", "w", "--sensor", "s=s@-7",
                      "--sensor", "cp=cp@12", "--actuator", "u"]) == 0
    cfg, _, plan = prepare(compose(["source=file", f"source.path={tmp_path / 'run_u.zarr'}", "source.sensor=s",
                                    "source.cp=cp", "source.split=3650", "experiment=control",
                                    f"data.cache_dir={tmp_path / 'cache'}", "progress=false"]))
    res = T_ctl.run(cfg, plan)
    assert not res.loop_evaluated and res.forced and res.metrics["fit_energy_both"] > 90
    assert res.metrics["rho_design"] < 1 and "fit_energy" in res.metrics[NOT_EVALUATED].split()


def test_the_trade_off_sweep_over_l_is_refused_on_a_record(records):
    root, _, _ = records
    with pytest.raises(ConfigError, match=r"^\+sweep=control_weight traces the closed loop's reduction.*designs only"):
        prepare(compose([o for o in _file(root) if o != "experiment=control"] + ["+sweep=control_weight"]))
