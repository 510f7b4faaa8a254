"""observer.nc / controller.nc: written by every run, read back into a model that repeats the run.

The Ginzburg–Landau observer and control runs (seconds each) write their files; the loaded
models reproduce the runs' own estimates and actuator signals, through ``estimate``, ``step``,
python-control and MATLAB ``.mat``, and the ``dynobs.estimate`` command line.
"""

import subprocess
import sys

import numpy as np
import pytest
import scipy.io
import xarray as xr

import dynobs
from dynobs.estimate import main as estimate_main
from dynobs.export import format as fmt

OBS_OVERRIDES = ["solver=ginzburg_landau", "tracking.figures=false", "tracking.rerun=false"]
CTL_OVERRIDES = ["experiment=control", "solver=ginzburg_landau", "solver.n_points=100", "control.reference=false",
                 "tracking.figures=false", "tracking.rerun=false"]


def _rel(a, b):
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / np.abs(np.asarray(b)).max())


@pytest.fixture(scope="module")
def gl_observer(tmp_path_factory):
    """An observer run through the app (``dynobs.run.execute``) and the run's result, recomputed
    from the same cached datasets and POD."""
    from tests.conftest import compose

    from dynobs.tasks import observer as T_obs
    from dynobs.run import execute, prepare

    root = tmp_path_factory.mktemp("export")
    overrides = [*OBS_OVERRIDES, f"data.cache_dir={root / 'cache'}", f"tracking.results_table={root / 'results'}"]
    run_dir = root / "run"
    metrics = execute(compose(overrides), run_dir, overrides)
    assert metrics["status"] == "ok"
    cfg, _, plan = prepare(compose(overrides))
    res = T_obs.run(cfg, plan)
    return cfg, res, run_dir / fmt.OBSERVER_FILE, root


@pytest.fixture(scope="module")
def gl_control(tmp_path_factory):
    """A control run (the task and its artefact writer, as ``execute`` calls them) and its result."""
    from tests.conftest import compose

    from dynobs.tasks import control as T_ctl
    from dynobs.run import prepare
    from dynobs.tracking.artefacts import write_control_artefacts

    root = tmp_path_factory.mktemp("export_control")
    overrides = [*CTL_OVERRIDES, f"data.cache_dir={root / 'cache'}", f"tracking.results_table={root / 'results'}"]
    cfg, _, plan = prepare(compose(overrides))
    res = T_ctl.run(cfg, plan)
    write_control_artefacts(cfg, res, root)
    return cfg, res, root / fmt.CONTROLLER_FILE


def test_observer_file_holds_the_run_s_observer_basis_and_provenance(gl_observer):
    from omegaconf import OmegaConf

    cfg, res, path, _ = gl_observer
    o = dynobs.load_observer(path)
    k = res.observer.k
    for name in ("A_s", "L", "C", "A_w"):
        assert np.array_equal(getattr(o, name), getattr(res.observer, name)), name
    if res.observer.C_exact is None:  # the sensor lies outside the snapshot window: no Eq. (4.5)
        assert o.C_exact is None
    else:
        assert np.array_equal(o.C_exact, res.observer.C_exact)
    assert np.allclose(o.A_w, o.A_s + o.L @ o.C, rtol=0, atol=1e-12 * np.abs(o.A_w).max())  # Eq. (4.8)
    assert o.dt == res.learn.dt and o.sensor_names == ["s"] and o.sensor_x[0] == cfg.solver.x_s
    # the modes on the dataset's grid, W-orthonormal in the stored weights
    with xr.open_dataset(path, engine=fmt.ENGINE) as ds:
        assert ds["modes"].dims == ("mode", "component", *res.learn.grid.coords)
        assert ds["modes"].shape == (k, len(res.learn.grid.components), *res.learn.grid.shape)
        assert list(ds["component"].values) == list(res.learn.grid.components)
        assert np.array_equal(ds["x"].values, res.learn.grid.coords["x"])
        assert ds.attrs["format"] == "dynobs-observer" and ds.attrs["format_version"] == 1
    assert np.array_equal(o.modes, res.pod.pod.modes) and np.array_equal(o.weights, res.learn.weights)
    gram = o.modes.T @ (o.weights[:, None] * o.modes)
    assert np.abs(gram - np.eye(k)).max() < 1e-10
    assert o.attrs["learn_content_id"] == res.learn.content_id and o.attrs["test_content_id"] == res.test.content_id
    back = OmegaConf.create(o.config)
    assert back.pod.k == k and back.solver.name == "ginzburg_landau" and back.ident.method == cfg.ident.method


def test_estimate_repeats_the_run_s_validation_estimate(gl_observer):
    _, res, path, _ = gl_observer
    o = dynobs.load_observer(path)
    v = res.validation
    n0 = v.n0
    est = o.estimate(res.test.s[n0:], t0=float(res.test.t[n0]), fields_at=[f[0] for f in res.fields])
    assert est.Y_e.shape == v.Y_est[:, n0:].shape
    assert _rel(est.Y_e, v.Y_est[:, n0:]) <= 1e-12
    assert _rel(est.E_e, v.E_est[n0:]) <= 1e-12
    assert np.allclose(est.t, res.test.t[n0:], rtol=0, atol=1e-9)
    assert len(res.fields) == 2
    for (tt, _, field_run), tf, field in zip(res.fields, est.fields_t, est.fields):
        assert tf == pytest.approx(tt)
        assert field.shape == (2, *res.learn.grid.shape)
        assert _rel(field.ravel(), field_run) <= 1e-12  # Eq. (4.2b)


def test_step_repeats_estimate_sample_by_sample(gl_observer):
    _, res, path, _ = gl_observer
    o = dynobs.load_observer(path)
    s = res.test.s[res.validation.n0:][:800]
    est = o.estimate(s, fields_at=[10 * o.dt])
    steps = [o.step(x) for x in s]
    Y = np.array([y for y, _ in steps]).T
    E = np.array([e for _, e in steps])
    assert _rel(Y, est.Y_e) <= 1e-12 and _rel(E, est.E_e) <= 1e-12
    assert not np.shares_memory(steps[0][0], steps[1][0])  # every step hands out its own array
    o.reset()
    for x in s[:10]:
        o.step(x)
    y, e, field = o.step(s[10], field=True)
    assert np.array_equal(y, Y[:, 10]) and _rel(field, est.fields[0]) <= 1e-12
    assert _rel(o.state, est.Y_e[:, 11]) <= 1e-12


def test_to_control_is_the_observer_in_python_control(gl_observer):
    import control

    _, res, path, _ = gl_observer
    o = dynobs.load_observer(path)
    sysd = o.to_control()
    assert control.isdtime(sysd, strict=True) and sysd.dt == res.learn.dt
    assert sysd.ninputs == 1 and sysd.noutputs == sysd.nstates == o.k
    s = res.test.s[res.validation.n0:]
    T = sysd.dt * np.arange(s.size)
    r = control.forced_response(sysd, T, s)
    assert _rel(r.outputs, o.estimate(s).Y_e) <= 1e-10


def test_to_mat_round_trips_through_scipy_loadmat(gl_observer, tmp_path):
    _, res, path, _ = gl_observer
    o = dynobs.load_observer(path)
    m = scipy.io.loadmat(o.to_mat(tmp_path / "observer.mat"))
    for name in ("A_s", "L", "C", "A_w", "modes"):
        assert np.array_equal(m[name], getattr(o, name)), name
    assert ("C_exact" in m) == (o.C_exact is not None)
    assert np.array_equal(m["weights"][:, 0], o.weights) and m["dt"].item() == o.dt and m["k"].item() == o.k
    assert np.array_equal(m["coord_x"][:, 0], res.learn.grid.coords["x"])
    # the documented MATLAB reshape of a mode: column-major reshape to flip(grid_shape), dims reversed
    shape = tuple(int(n) for n in m["grid_shape"].ravel())
    mode2 = np.transpose(m["modes"][:, 1].reshape(shape[::-1], order="F"), range(len(shape))[::-1])
    assert np.array_equal(mode2, o.field(np.eye(o.k)[1]))
    assert "pod:" in str(m["config"][0])


def test_estimate_cli_on_csv_netcdf_and_hdf5_records(gl_observer, tmp_path):
    import h5py
    import pandas as pd

    _, res, path, _ = gl_observer
    o = dynobs.load_observer(path)
    n0 = res.validation.n0
    s, t = res.test.s[n0:], res.test.t[n0:]
    want = o.estimate(s).Y_e
    pd.DataFrame({"time": t, "probe": s, "other": 2 * s}).to_csv(tmp_path / "rec.csv", index=False)
    xr.Dataset({"wall": ("t", s)}, coords={"t": t}).to_netcdf(tmp_path / "rec.nc", engine=fmt.ENGINE)
    with h5py.File(tmp_path / "rec.h5", "w") as f:
        f["probes/s"] = s
        f["t"] = t
    cases = ((["rec.csv", "--var", "probe", "--time", "time"], True),
             (["rec.nc", "--var", "wall", "--fields-at", str(t[5])], True), (["rec.h5"], False))
    for args, with_time in cases:
        out = tmp_path / (args[0] + ".est.nc")
        assert estimate_main([str(path), str(tmp_path / args[0]), *args[1:], "--out", str(out)]) == 0
        with xr.open_dataset(out, engine=fmt.ENGINE) as ds:
            assert ds["Y_e"].dims == ("mode", "time")
            assert _rel(ds["Y_e"].values, want) <= 1e-12, args
            assert _rel(ds["E_e"].values, (want**2).sum(axis=0)) <= 1e-12
            assert np.allclose(ds["time"].values, t, rtol=0, atol=1e-9)
            if "--fields-at" in args:
                assert ds["fields"].shape == (1, 2, *res.learn.grid.shape)
    # the module runs as a command
    out = tmp_path / "cmd.nc"
    done = subprocess.run([sys.executable, "-m", "dynobs.estimate", str(path), str(tmp_path / "rec.csv"),
                           "--var", "probe", "--out", str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    with xr.open_dataset(out, engine=fmt.ENGINE) as ds:
        assert _rel(ds["Y_e"].values, want) <= 1e-12


def test_estimate_cli_names_file_variable_and_problem_in_one_line(gl_observer, tmp_path, capsys):
    import pandas as pd

    _, res, path, _ = gl_observer
    s = res.test.s[:50].copy()
    t = 0.5 * np.arange(50)
    pd.DataFrame({"t": t, "s": s}).to_csv(tmp_path / "ok.csv", index=False)
    pd.DataFrame({"t": 0.25 * np.arange(50), "s": s}).to_csv(tmp_path / "fast.csv", index=False)
    s_nan = s.copy()
    s_nan[7] = np.nan
    pd.DataFrame({"t": t, "s": s_nan}).to_csv(tmp_path / "nan.csv", index=False)
    xr.Dataset({"s": ("t", s)}).to_netcdf(tmp_path / "not_observer.nc", engine=fmt.ENGINE)
    (tmp_path / "broken.nc").write_bytes(path.read_bytes()[:500])
    cases = [
        ([path, tmp_path / "ok.csv", "--var", "probe"], ("ok.csv", "'probe'", "not found")),
        ([path, tmp_path / "fast.csv"], ("fast.csv", "'s'", "dt = 0.5")),
        ([path, tmp_path / "nan.csv"], ("nan.csv", "'s'", "NaN")),
        ([tmp_path / "not_observer.nc", tmp_path / "ok.csv"], ("not_observer.nc", "'format'", "dynobs-observer")),
        ([tmp_path / "broken.nc", tmp_path / "ok.csv"], ("broken.nc", "not a readable")),
        ([path, tmp_path / "missing.csv"], ("missing.csv", "no such file")),
    ]
    for args, words in cases:
        out = tmp_path / "est.nc"
        assert estimate_main([*map(str, args), "--out", str(out)]) == 2, args
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and all(w in err for w in words), (err, words)
        assert not out.exists()


def test_a_damaged_matrix_is_named_on_load(gl_observer, tmp_path):
    _, _, path, _ = gl_observer
    with xr.open_dataset(path, engine=fmt.ENGINE) as ds:
        ds = ds.load()
    bad = ds.drop_vars("L")
    bad.to_netcdf(tmp_path / "no_L.nc", engine=fmt.ENGINE)
    with pytest.raises(ValueError, match=r"no_L\.nc: variable 'L' is missing"):
        dynobs.load_observer(tmp_path / "no_L.nc")
    ds["A_w"][0, 0] = np.nan
    ds.to_netcdf(tmp_path / "nan.nc", engine=fmt.ENGINE)
    with pytest.raises(ValueError, match=r"nan\.nc: variable 'A_w' holds NaN"):
        dynobs.load_observer(tmp_path / "nan.nc")
    with pytest.raises(ValueError, match="expected 'dynobs-controller'"):
        dynobs.load_controller(path)


def test_a_file_without_the_modes_estimates_and_names_what_it_lacks(gl_observer, tmp_path):
    """``tracking.observer_modes=false`` (the sweeps): the matrices only; the fields are refused."""
    import dataclasses

    from tests.conftest import compose

    from dynobs.tracking.exports import observer_contents

    cfg, res, path, _ = gl_observer
    assert compose(["+sweep=fig10_nsnap"]).tracking.observer_modes is False
    c = observer_contents(dataclasses.replace(cfg, tracking=dataclasses.replace(cfg.tracking, observer_modes=False)),
                          res)
    assert c.basis is None
    small = fmt.write(c, tmp_path / "observer.nc")
    o, full = dynobs.load_observer(small), dynobs.load_observer(path)
    s = res.test.s[res.validation.n0:]
    assert np.array_equal(o.estimate(s).Y_e, full.estimate(s).Y_e)
    with xr.open_dataset(small, engine=fmt.ENGINE) as ds:
        assert "modes" not in ds and "weights" not in ds and "A_s" in ds
    with pytest.raises(ValueError, match=r"observer\.nc: holds no POD modes .*tracking\.observer_modes=false"):
        o.estimate(s, fields_at=[o.dt])
    assert "modes" not in scipy.io.loadmat(o.to_mat(tmp_path / "o.mat"))


def test_controller_file_repeats_the_closed_loop_actuator_signal(gl_control, tmp_path):
    import control

    cfg, res, path = gl_control
    c = dynobs.load_controller(path)
    cm = res.cmodel
    for name in ("A_s", "L", "B_u", "C", "C_p", "A_w"):
        assert np.array_equal(getattr(c, name), getattr(cm, name)), name
    assert np.array_equal(c.K, res.lqr.K) and c.dt == res.plan.dt
    assert c.modes.shape == (res.window.n_space, cm.k) and np.array_equal(c.weights, res.window.weights)
    assert c.attrs["objective"] == cfg.control.objective
    n0 = res.n0
    s_cl, u_cl = res.closed.s[n0:], res.closed.u[n0:]
    assert np.abs(u_cl).max() > 0
    u, Y = c.run(s_cl)  # the controller on the controlled flow's own sensor gives the run's u
    assert _rel(u, u_cl) <= 1e-12
    assert _rel(u, (c.K @ Y)[0]) <= 1e-12
    c.reset()
    u_step = np.array([c.step(x)[0] for x in s_cl[:500]])
    assert _rel(u_step, u_cl[:500]) <= 1e-12
    sysd = c.to_control()
    assert sysd.dt == res.plan.dt and sysd.input_labels == ["s"] and sysd.output_labels == ["u"]
    r = control.forced_response(sysd, sysd.dt * np.arange(s_cl.size), s_cl)
    assert _rel(r.outputs, u_cl) <= 1e-10
    m = scipy.io.loadmat(c.to_mat(tmp_path / "controller.mat"))
    for name in ("A_s", "L", "B_u", "K", "C_p", "A_w", "modes"):
        assert np.array_equal(m[name], getattr(c, name)), name


def test_import_dynobs_stays_light():
    code = ("import sys, dynobs; heavy = [m for m in ('xarray', 'dynobs.export', 'scipy', 'control') "
            "if m in sys.modules]; assert not heavy, heavy; assert callable(dynobs.load_observer)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


@pytest.mark.parametrize("overrides", [[], ["solver=ginzburg_landau"], CTL_OVERRIDES,
                                       ["experiment=compare_gl"], ["solver=ginzburg_landau", "control.window=[1,2]"]])
def test_the_config_text_of_a_file_is_that_of_the_structured_config(overrides):
    """observer.nc / controller.nc carry the typed config as the YAML OmegaConf writes for it."""
    from omegaconf import OmegaConf

    from tests.conftest import compose

    from dynobs.tracking.exports import config_yaml

    cfg = OmegaConf.to_object(compose(overrides))
    assert config_yaml(cfg) == OmegaConf.to_yaml(OmegaConf.structured(cfg))
