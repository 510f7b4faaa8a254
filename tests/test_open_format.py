"""The open dataset format (zarr v3), its content id, and the file source (solver=file) on GL data."""

import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
from omegaconf import OmegaConf

from dynobs import stages as P
from dynobs.tasks import observer as T_obs
from dynobs.config import check_known_keys, make_plan
from dynobs.data import DamagedEntry
from dynobs.data.check import check_dataset
from dynobs.data.importers import import_file
from dynobs.data.importers.roles import Roles, Sensor
from dynobs.data.open_format import FORMAT_NAME, export_zarr, open_zarr, time_chunk, write_zarr

from .conftest import compose


def _cfg(cache, *extra):
    return OmegaConf.to_object(compose([f"data.cache_dir={cache}", "progress=false", *extra]))


@pytest.fixture(scope="module")
def gl(tmp_path_factory):
    """The native GL observer run, and its two datasets exported to the open format."""
    root = tmp_path_factory.mktemp("gl")
    cfg = _cfg(root / "cache", "solver=ginzburg_landau")
    plan = make_plan(cfg)
    learn, test = P.get_datasets(cfg, plan, root / "cache")
    fit = T_obs.run(cfg, plan).metrics["fit_energy"]
    meta = {"sensor_x": {"s": cfg.solver.x_s, "cp": cfg.solver.x_cp}}
    for name, ds in (("learn", learn), ("test", test)):
        export_zarr(dataclasses.replace(ds, meta={**ds.meta, **meta}), root / f"{name}.zarr")
    return root, learn, test, fit


def _file_run(root, learn, test, *extra):
    cfg = _cfg(root / "cache", "solver=file", f"solver.path={learn}", f"solver.path_test={test}",
               "solver.sensor=s", "solver.cp=cp", *extra)
    return T_obs.run(cfg, make_plan(cfg)).metrics


def test_round_trip_is_exact_and_readable_by_xarray(gl):
    root, learn, _, _ = gl
    ds = open_zarr(root / "learn.zarr")
    assert np.array_equal(ds.snapshot_data, learn.snapshot_data)
    assert np.array_equal(ds.weights, learn.weights)
    assert np.array_equal(ds.s, learn.s) and np.array_equal(ds.sensors["cp"], learn.sensors["cp"])
    assert set(ds.sensor_ops) == set(learn.sensor_ops)
    for k in ds.sensor_ops:
        assert np.array_equal(ds.sensor_ops[k], learn.sensor_ops[k])
    assert ds.grid.components == learn.grid.components and ds.grid.shape == learn.grid.shape
    assert ds.dt == learn.dt and ds.content_id is not None
    x = xr.open_zarr(root / "learn.zarr", consolidated=False)  # any xarray user reads it
    assert x.attrs["format"] == FORMAT_NAME
    assert x["snapshots"].dims == ("time", "component", "x")
    chunks = x["snapshots"].encoding["chunks"]  # chunked along time only, about 8 MiB each
    assert chunks == (time_chunk(ds.grid.n_space), *x["snapshots"].shape[1:])


def test_content_id_is_reproducible_and_damage_is_detected(gl, tmp_path):
    root, learn, _, _ = gl
    a = export_zarr(learn, tmp_path / "a.zarr")
    b = export_zarr(learn, tmp_path / "b.zarr")
    assert a.content_id == b.content_id  # identical content, identical id, whenever written
    chunk = tmp_path / "a.zarr" / "snapshots" / "c" / "0" / "0" / "0"
    raw = bytearray(chunk.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    chunk.write_bytes(bytes(raw))  # same size, other content: caught by the time stamps
    with pytest.raises(DamagedEntry, match="snapshots/c/0/0/0"):
        open_zarr(tmp_path / "a.zarr")
    (tmp_path / "b.zarr" / "signals" / "c" / "0" / "0").write_bytes(b"junk")
    with pytest.raises(DamagedEntry, match="signals"):
        open_zarr(tmp_path / "b.zarr")
    assert any("signals" in line for line in check_dataset(tmp_path / "b.zarr"))


def test_verify_checks_zarr_datasets_in_full(gl, tmp_path, capsys):
    """python -m dynobs.data verify finds .zarr datasets among cache entries and hashes every chunk."""
    from dynobs.data.__main__ import main

    root, learn, _, _ = gl
    export_zarr(learn, tmp_path / "c" / "imported" / "a.zarr")
    assert main(["verify", str(tmp_path / "c")]) == 0
    out = capsys.readouterr().out
    assert "ok       zarr" in out and "1 entries: 1 sound" in out
    chunk = tmp_path / "c" / "imported" / "a.zarr" / "snapshots" / "c" / "0" / "0" / "0"
    raw = bytearray(chunk.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    stamp = chunk.stat()
    chunk.write_bytes(bytes(raw))
    os.utime(chunk, ns=(stamp.st_atime_ns, stamp.st_mtime_ns))  # same size and mtime: only a full hash sees it
    assert main(["verify", "--remove", str(tmp_path / "c" / "imported" / "a.zarr")]) == 1
    out = capsys.readouterr().out
    assert "DAMAGED  zarr" in out and "snapshots/c/0/0/0: content differs" in out and "import its file again" in out
    assert chunk.exists()  # a user's dataset is never removed: no run rebuilds it


def test_snapshot_reader_gives_zarrs_values_on_any_range(gl, tmp_path, monkeypatch):
    """The direct Blosc reader returns what zarr reads, bit for bit: whole, partial and padded last chunks."""
    import zarr

    from dynobs.data import open_format as fmt

    _, learn, _, _ = gl
    monkeypatch.setattr(fmt, "CHUNK_BYTES", 4 * learn.grid.n_space * 7)  # 7 snapshots a chunk
    export_zarr(learn, tmp_path / "a.zarr")
    arr = zarr.open_array(tmp_path / "a.zarr" / "snapshots", mode="r")
    assert arr.chunks[0] == 7 and learn.n_time % 7 != 0  # the last chunk is padded
    n = learn.n_time
    for i0, i1 in ((0, n), (0, 7), (3, 5), (5, 30), (n - 9, n), (n - 1, n)):
        got = fmt.read_snapshots(tmp_path / "a.zarr", i0, i1)
        assert got.dtype == np.float32 and np.array_equal(got, arr[i0:i1].reshape(i1 - i0, -1))
        assert np.array_equal(got, np.asarray(learn.snapshot_data[i0:i1], dtype=np.float32))


def test_interrupted_write_leaves_nothing(gl, tmp_path):
    _, learn, _, _ = gl

    class Boom:
        shape = learn.snapshot_data.shape

        def __getitem__(self, i):
            raise RuntimeError("disk full")  # after the metadata, before the snapshots

    from dynobs.data.open_format import dataset_to_xarray

    xds = dataset_to_xarray(learn, with_snapshots=False)
    with pytest.raises(RuntimeError, match="disk full"):
        write_zarr(xds, tmp_path / "x.zarr", snapshots=Boom())
    assert not (tmp_path / "x.zarr").exists() and not (tmp_path / "x.zarr.partial").exists()


def test_file_source_gives_the_native_fit(gl):
    """The observer identified from the exported datasets is the native one (same FIT_E to 1e-10),
    and the oracle, which needs the flow's noise responses, is reported as not available."""
    root, _, _, fit = gl
    m = _file_run(root, root / "learn.zarr", root / "test.zarr")
    assert m["fit_energy"] == pytest.approx(fit, abs=1e-10)
    assert m["oracle"].startswith("not available")


@pytest.mark.parametrize("fmt", ["netcdf", "hdf5"])
def test_export_to_a_format_and_import_gives_the_native_fit(gl, fmt, tmp_path):
    """GL datasets written by xarray (netCDF) or h5py, imported, identified: FIT_E as native to 1e-10."""
    import h5py

    root, learn, test, fit = gl
    paths = {}
    for name, ds in (("learn", learn), ("test", test)):
        f = ds.grid.to_fields(np.asarray(ds.snapshots))  # (2, nx, n_time)
        w = ds.grid.to_fields(ds.weights)
        arrays = {"ur": (("x", "t"), f[0]), "ui": (("x", "t"), f[1]), "wr": (("x",), w[0]),
                  "sig_s": (("t",), ds.s), "sig_cp": (("t",), ds.sensors["cp"])}
        path = tmp_path / f"{name}.{'nc' if fmt == 'netcdf' else 'h5'}"
        if fmt == "netcdf":
            xr.Dataset(arrays, coords={"x": ds.grid.coords["x"], "t": ds.t}).to_netcdf(path)
        else:
            with h5py.File(path, "w") as h:
                h["grid/x"], h["t"] = ds.grid.coords["x"], ds.t
                for k, (_, v) in arrays.items():
                    h[f"fields/{k}" if k[0] in "uw" else f"probes/{k}"] = v
        pre = "" if fmt == "netcdf" else "fields/"
        pro = "" if fmt == "netcdf" else "probes/"
        roles = Roles(components=[f"{pre}ur", f"{pre}ui"], time="t", grid={"x": "x" if fmt == "netcdf" else "grid/x"},
                      weights=f"{pre}wr", sensors={"s": Sensor(var=f"{pro}sig_s", x=-7.0),
                                                   "cp": Sensor(var=f"{pro}sig_cp", x=12.0)},
                      input_sensor="s", downstream_sensor="cp")
        import_file(path, tmp_path / f"{name}.zarr", roles)
        paths[name] = tmp_path / f"{name}.zarr"
    assert np.array_equal(open_zarr(paths["learn"]).snapshot_data, learn.snapshot_data)
    m = _file_run(root, paths["learn"], paths["test"])
    assert m["fit_energy"] == pytest.approx(fit, abs=1e-10)


def test_masked_vectors_get_zero_weight_and_the_observer_runs(gl, tmp_path):
    """NaN at some points of every snapshot (masked PIV vectors): imported as 0 with zero weight, reported,
    and the whole pipeline (POD, identification, validation) runs on what is left."""
    root, learn, test, fit = gl
    masked = [3, 4]  # grid points near the input sensor's end of the window
    lines = []
    for name, ds in (("learn", learn), ("test", test)):
        f = ds.grid.to_fields(np.asarray(ds.snapshots, dtype=float))  # (2, nx, n_time)
        f[:, masked] = np.nan
        xr.Dataset({"ur": (("x", "t"), f[0]), "ui": (("x", "t"), f[1]), "s": (("t",), ds.s),
                    "cp": (("t",), ds.sensors["cp"])},
                   coords={"x": ds.grid.coords["x"], "t": ds.t}).to_netcdf(tmp_path / f"{name}.nc")
        roles = Roles(components=["ur", "ui"], time="t", grid=["x"],
                      sensors={"s": Sensor(var="s", x=-7.0), "cp": Sensor(var="cp", x=12.0)},
                      input_sensor="s", downstream_sensor="cp")
        import_file(tmp_path / f"{name}.nc", tmp_path / f"{name}.zarr", roles, report=lines.append)
    assert len(lines) == 2 and all("4 of 48 points hold NaN" in line and "zero weight" in line for line in lines)
    ds = open_zarr(tmp_path / "learn.zarr")
    w = ds.grid.to_fields(ds.weights)
    assert np.all(w[:, masked] == 0) and np.all(np.delete(w, masked, axis=1) > 0)
    assert np.all(ds.grid.to_fields(np.asarray(ds.snapshot_data).T)[:, masked] == 0)
    m = _file_run(root, tmp_path / "learn.zarr", tmp_path / "test.zarr")
    assert m["status"] == "ok" and np.isfinite(m["fit_energy"])


def test_one_record_split_in_two(gl):
    """Learning and testing as two parts of one record: the run reads each part from t = 0."""
    root, learn, _, _ = gl
    cfg = _cfg(root / "cache", "solver=file", f"solver.path={root / 'learn.zarr'}", "solver.split=2000",
               "data.learn_duration=1900", "data.test_duration=1100", "ident.section=0")
    plan = make_plan(cfg)
    lr, te = P.get_datasets(cfg, plan, root / "cache")
    assert te.t[0] == 0.0 and np.array_equal(te.s, learn.s[4000 : 4000 + plan.n_test])
    assert lr.content_id != te.content_id
    assert T_obs.run(cfg, plan).metrics["fit_energy"] > 90.0


def test_file_source_config_errors_name_the_key(gl, tmp_path):
    root, *_ = gl
    bad = [(["solver.path=nowhere.zarr"], "solver.path="),
           ([f"solver.path={root / 'learn.zarr'}", "solver.sensor=nope"], "solver.sensor='nope'"),
           ([f"solver.path={root / 'learn.zarr'}", "solver.dt=0.3"], "solver.dt=0.3"),
           ([f"solver.path={root / 'learn.zarr'}"], "solver.split"),
           ([f"solver.path={root / 'learn.zarr'}", f"solver.path_test={root / 'test.zarr'}",
             "solver.sensor_noise=0.1"], "solver.sensor_noise"),
           ([f"solver.path={root / 'learn.zarr'}", f"solver.path_test={root / 'test.zarr'}",
             "data.learn_duration=9000"], "data.learn_duration")]
    for overrides, key in bad:
        cfg = _cfg(tmp_path, "solver=file", *overrides)
        with pytest.raises(ValueError, match=key.replace("(", r"\(").replace(".", r"\.")):
            plan = make_plan(cfg)
            P.get_datasets(cfg, plan, tmp_path)


def test_source_file_is_solver_file_with_its_keys_under_source(tmp_path):
    """source=file source.KEY=... composes the same run as solver=file solver.KEY=...; typos name the key."""
    keys = {"path": "L.zarr", "path_test": "T.zarr", "sensor": "s1", "cp": "c2", "dt": "0.5"}
    a = _cfg(tmp_path, "source=file", *(f"source.{k}={v}" for k, v in keys.items()))
    b = _cfg(tmp_path, "solver=file", *(f"solver.{k}={v}" for k, v in keys.items()))
    assert a.solver == b.solver and a.solver.path == "L.zarr" and a.solver.dt == 0.5
    assert dataclasses.replace(a, source=None) == b  # the file's time scales (conf/solver/file.yaml) too
    with pytest.raises(Exception, match="pat"):
        _cfg(tmp_path, "source=file", "source.pat=L.zarr")
    with pytest.raises(ValueError, match=r"source\.pat is not a config key; did you mean source\.path"):
        check_known_keys({"solver": {"name": "file"}, "source": {"name": "file", "pat": "L.zarr"}})


def test_cli_readme_commands(tmp_path):
    """The README's commands on the example file: import a netCDF record, check it, run source=file on it."""
    from dynobs.solver.example import write_example_netcdf

    write_example_netcdf(tmp_path / "example")
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    run = lambda *a: subprocess.run([sys.executable, "-m", *a], capture_output=True, text=True, env=env,
                                    cwd=tmp_path)
    r = run("dynobs.data", "import", "example/run.nc", "--to", "example/run.zarr", "--time", "t", "--components",
            "ur,ui", "--grid", "x", "--weights", "w", "--sensor", "s=s@-7", "--sensor", "cp=cp@12")
    assert r.returncode == 0, r.stderr
    r = run("dynobs.data", "check", "example/run.zarr")
    assert r.returncode == 0 and r.stdout.strip().endswith("ok"), r.stdout
    r = run("dynobs.data", "import", "example/run.nc", "--to", "bad.zarr", "--time", "t", "--components", "ur,uq",
            "--grid", "x", "--sensor", "s=s")
    assert r.returncode == 1 and r.stderr.strip() == "example/run.nc: uq: no such variable (the file holds " \
        "['cp', 's', 't', 'ui', 'ur', 'w', 'x'])"
    assert not (tmp_path / "bad.zarr").exists() and not (tmp_path / "bad.zarr.partial").exists()
    r = run("dynobs.run", "source=file", "source.path=example/run.zarr", "source.sensor=s", "source.cp=cp",
            "source.split=3650", f"data.cache_dir={tmp_path / 'cache'}", "progress=false", "tracking.rerun=false",
            "tracking.figures=false", f"hydra.run.dir={tmp_path / 'run'}")
    assert r.returncode == 0, r.stderr[-2000:]
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["status"] == "ok" and m["fit_energy"] > 90  # the amplifier's observer, as on the built-in flow
    assert (tmp_path / "run" / "observer.nc").exists()


def test_example_datasets_carry_their_sensors(tmp_path):
    """python -m dynobs.solver.example writes open-format GL runs with the sensors' positions."""
    from dynobs.solver.example import write_example

    (path,) = write_example(tmp_path, runs=(("short.zarr", 1, 50.0),))
    ds = open_zarr(path)
    assert ds.n_time == 101 and ds.meta["sensor_x"] == {"s": -7.0, "cp": 12.0}
    assert ds.meta["input_sensor"] == "s" and "cp" in ds.sensors
