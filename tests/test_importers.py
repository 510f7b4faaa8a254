"""Importers on files written by the other libraries' own writers, and the check command.

The flow is a GL-like one: the Ginzburg–Landau amplifier's field q(x, t) spread over a
wall-normal profile (u = Re q f(y), v = Im q g(y)) on a small (y, x) grid, or sampled at
the GLL points of a Nek5000 mesh or the cell centres of an OpenFOAM mesh; s is GL's input
sensor, cp a probe of the fields. Each import is identified by the file source.
"""

import numpy as np
import pytest
import xarray as xr
from omegaconf import OmegaConf

from dynobs import stages as P
from dynobs.tasks import observer as T_obs
from dynobs.config import make_plan
from dynobs.data.check import check_dataset
from dynobs.data.importers import ImportFailure, import_file
from dynobs.data.importers.roles import Roles, Sensor
from dynobs.data.importers.weights import gll_element_weights, gll_nodes_weights, trapezoid, trapezoid_1d
from dynobs.data.open_format import open_zarr

from .conftest import compose

Y = np.array([0.0, 0.3, 0.8, 1.5])  # a non-uniform wall-normal grid
N_TIME = 7201


def _cfg(cache, *extra):
    return OmegaConf.to_object(compose([f"data.cache_dir={cache}", "progress=false", *extra]))


@pytest.fixture(scope="module")
def flow(tmp_path_factory):
    """GL's learning run as (x, t, q (nx, n_time) complex, s)."""
    root = tmp_path_factory.mktemp("glflow")
    cfg = _cfg(root, "solver=ginzburg_landau")
    learn, _ = P.get_datasets(cfg, make_plan(cfg), root)
    f = learn.grid.to_fields(np.asarray(learn.snapshots, float))
    return learn.grid.coords["x"], learn.t, f[0] + 1j * f[1], learn.s


def fields_2d(flow):
    x, t, q, s = flow
    fy, gy = np.exp(-Y), Y * np.exp(-Y) + 0.2
    u = q.real[None] * fy[:, None, None]  # (ny, nx, n_time)
    v = q.imag[None] * gy[:, None, None]
    return x, t, u, v, s


def identify(path, tmp_path, *short):
    """FIT_E of the observer identified on the first 2000 time units, tested on the rest (or on a
    shorter record: ``short=SHORT``)."""
    parts = short or ("solver.split=2000", "data.learn_duration=1900")
    cfg = _cfg(tmp_path / "cache", "solver=file", f"solver.path={path}", "solver.sensor=s", "solver.cp=cp",
               "ident.section=0", *parts)
    return T_obs.run(cfg, make_plan(cfg)).metrics["fit_energy"]


#: a record of 1850 time units (3701 samples): learning 1100, testing 700
SHORT = ("solver.split=1150", "data.learn_duration=1100", "data.test_duration=700", "validation.window=[200,600]")
N_SHORT = 3701

ROLES_2D = dict(components=["u", "v"], time="t", grid={"y": "y", "x": "x"},
                sensors={"s": Sensor(var="s", x=-7.0), "cp": Sensor(probe={"component": "u", "at": {"x": 12.0, "y": 0.3}})},
                input_sensor="s", downstream_sensor="cp")


# ---- weights -------------------------------------------------------------------------------------


def test_trapezoid_on_a_non_uniform_grid_integrates_linear_functions_exactly():
    x = np.array([0.0, 0.1, 0.5, 1.7, 2.0])
    assert trapezoid_1d(x) @ (3 * x + 1) == pytest.approx(3 * 2.0**2 / 2 + 2.0, rel=1e-14)
    assert trapezoid_1d(x[::-1]) @ (3 * x[::-1] + 1) == pytest.approx(8.0, rel=1e-14)  # descending (PIV y)
    w = trapezoid([Y, x])
    assert w.sum() == pytest.approx(1.5 * 2.0, rel=1e-14)


@pytest.mark.parametrize("n", [2, 3, 5, 8])
def test_gll_rule_is_exact_to_degree_2n_minus_3(n):
    xg, wg = gll_nodes_weights(n)
    for d in range(2 * n - 2):
        assert wg @ xg**d == pytest.approx((1 - (-1) ** (d + 1)) / (d + 1), abs=1e-13)


def test_gll_mass_matrix_of_a_curved_element_integrates_its_area():
    xg, _ = gll_nodes_weights(6)
    r, s = np.meshgrid(xg, xg)  # (ly, lx)
    # an annular sector r in [1, 2], theta in [0, pi/4]: area = pi/4 * (4 - 1) / 2
    rad, th = 1.5 + 0.5 * r, np.pi / 8 * (1 + s)
    pos = np.stack([rad * np.cos(th), rad * np.sin(th)])
    assert gll_element_weights(pos).sum() == pytest.approx(np.pi / 4 * 3 / 2, rel=1e-8)


# ---- array files -----------------------------------------------------------------------------------


@pytest.mark.parametrize("fmt", ["mat-v5", "mat-v7.3"])
def test_matlab_files_import_and_identify(flow, fmt, tmp_path):
    """scipy.io.savemat (v5) and hdf5storage (v7.3): MATLAB's (ny, nx, nt) arrays, x and y as a meshgrid."""
    x, t, u, v, s = fields_2d(flow)
    X, Yg = np.meshgrid(x, Y)  # MATLAB's [X, Y] = meshgrid(x, y): (ny, nx)
    data = {"u": u, "v": v, "X": X, "Y": Yg, "t": t[None, :], "s": s[:, None]}
    path = tmp_path / "flow.mat"
    if fmt == "mat-v5":
        import scipy.io

        scipy.io.savemat(path, data)
    else:
        import hdf5storage

        hdf5storage.savemat(str(path), data, format="7.3", matlab_compatible=True)
    roles = Roles(**{**ROLES_2D, "grid": {"y": "Y", "x": "X"}})
    import_file(path, tmp_path / "flow.zarr", roles)
    ds = open_zarr(tmp_path / "flow.zarr")
    assert ds.grid.shape == (len(Y), len(x)) and ds.grid.components == ("u", "v")
    np.testing.assert_allclose(ds.grid.to_fields(ds.snapshot_data[5]), np.stack([u[..., 5], v[..., 5]]), rtol=1e-6)
    np.testing.assert_allclose(ds.weights.reshape(2, len(Y), len(x))[0], trapezoid([Y, x]))  # from the grid
    assert identify(tmp_path / "flow.zarr", tmp_path) > 90.0


def test_probe_sensors_are_functionals_of_the_fields(flow, tmp_path):
    """A point probe is the nearest grid value; a line probe the trapezoid average over its range."""
    x, t, u, v, s = fields_2d(flow)
    path = tmp_path / "f.nc"
    xr.Dataset({"u": (("y", "x", "t"), u), "v": (("y", "x", "t"), v), "s": (("t",), s)},
               coords={"x": x, "y": Y, "t": t}).to_netcdf(path)
    sensors = {"s": Sensor(var="s"), "cp": Sensor(probe={"component": "u", "at": {"x": 12.0, "y": 0.3}}),
               "line": Sensor(probe={"component": "v", "x": 12.0, "y": [0.0, 0.8]})}
    import_file(path, tmp_path / "f.zarr", Roles(**{**ROLES_2D, "sensors": sensors}))
    ds = open_zarr(tmp_path / "f.zarr")
    j = int(np.argmin(np.abs(x - 12.0)))
    np.testing.assert_allclose(ds.sensors["cp"], u[1, j], rtol=1e-6, atol=1e-7 * np.abs(u).max())
    w = trapezoid_1d(Y[:3])
    np.testing.assert_allclose(ds.sensors["line"], (w / w.sum()) @ v[:3, j], rtol=1e-6, atol=1e-7 * np.abs(v).max())
    assert set(ds.sensor_ops) == {"cp", "line"}  # C~_exact (4.5) is available for probes
    np.testing.assert_allclose(ds.sensor_ops["cp"] @ ds.snapshots, ds.sensors["cp"], rtol=1e-5, atol=1e-6)


# ---- PIV -------------------------------------------------------------------------------------------


def _masked_flow(flow):
    x, t, u, v, s = fields_2d(flow)
    bad = np.zeros(u.shape[:2], bool)
    bad[3, 2:4] = True  # a masked patch away from the probe
    return x, t, u, v, s, bad


def test_openpiv_text_frames_masked_vectors_get_zero_weight(flow, tmp_path, capsys):
    """OpenPIV's text frames (x y u v flags mask) read by pivpy: masked vectors are reported and weigh 0."""
    x, t, u, v, s, bad = _masked_flow(flow)
    n = 3000
    X, Yg = np.meshgrid(x, Y)
    for k in range(n):
        rows = np.column_stack([X.ravel(), Yg.ravel(), u[..., k].ravel(), v[..., k].ravel(),
                                np.zeros(X.size), bad.ravel().astype(float)])  # OpenPIV: mask = 1 is masked
        np.savetxt(tmp_path / f"frame_{k:05d}.txt", rows, header="x y u v flags mask")
    np.save(tmp_path / "s.npy", s)
    roles = Roles(dt=0.5, sensors={"cp": Sensor(probe={"component": "u", "at": {"x": 12.0, "y": 0.3}})})
    import_file(tmp_path / "frame_*.txt", tmp_path / "piv.zarr", roles, fmt="piv")
    report = capsys.readouterr().out
    assert f"{2 * bad.sum()} of {2 * bad.size} points hold NaN" in report
    ds = open_zarr(tmp_path / "piv.zarr")
    w = ds.grid.to_fields(ds.weights)
    assert np.all(w[:, bad] == 0) and np.all(w[:, ~bad] > 0)
    assert np.all(ds.grid.to_fields(ds.snapshot_data[10])[:, bad] == 0)  # stored as 0, not interpolated
    assert ds.n_time == n and ds.dt == 0.5
    assert any("masked" in line for line in check_dataset(tmp_path / "piv.zarr"))


def test_pivlab_mat_export_imports(flow, tmp_path):
    """PIVlab's MATLAB export: cell arrays x{n}, y{n}, u_original{n}, v_original{n}, typevector_original{n}."""
    import scipy.io

    x, t, u, v, s, bad = _masked_flow(flow)
    n = 200
    X, Yg = np.meshgrid(x, Y)

    def cell(frames):  # a MATLAB 1 x n cell array
        c = np.empty((1, len(frames)), dtype=object)
        for k, f in enumerate(frames):
            c[0, k] = f
        return c

    tv = (~bad).astype(float)
    scipy.io.savemat(tmp_path / "pivlab.mat", {
        "x": cell([X] * n), "y": cell([Yg] * n), "u_original": cell([u[..., k] for k in range(n)]),
        "v_original": cell([v[..., k] for k in range(n)]), "typevector_original": cell([tv] * n)})
    roles = Roles(dt=0.5, sensors={"cp": Sensor(probe={"component": "u", "at": {"x": 12.0, "y": 0.3}})})
    import_file(tmp_path / "pivlab.mat", tmp_path / "pivlab.zarr", roles, fmt="piv", report=lambda line: None)
    ds = open_zarr(tmp_path / "pivlab.zarr")
    f = ds.grid.to_fields(ds.snapshot_data[7])
    np.testing.assert_allclose(f[0][~bad], u[..., 7][~bad], rtol=1e-6)
    assert np.all(ds.grid.to_fields(ds.weights)[:, bad] == 0)


def test_davis_vector_frames_written_by_lvpyio(flow, tmp_path):
    """LaVision DaVis .vc7 frames written by lvpyio, read through pivpy: scales, masks, grid."""
    import lvpyio as lv
    from lvpyio.types.buffer import Buffer
    from lvpyio.types.frame import VectorFrame

    x, t, u, v, s, bad = _masked_flow(flow)
    n = 50
    one = lambda: lv.Scale(1.0, 0.0, "", "")
    for k in range(n):
        comps = {"U0": lv.Component(one(), [u[..., k].astype(np.float32)]),
                 "V0": lv.Component(one(), [v[..., k].astype(np.float32)]),
                 "MASK": lv.Component(one(), [(~bad).astype(np.uint8)]),
                 "ENABLED": lv.Component(one(), [np.ones(bad.shape, np.uint8)])}
        scales = lv.Scales(lv.Scale(0.125, 10.0, "mm", "x"), lv.Scale(0.125, 0.0, "mm", "y"), one(),
                           lv.Scale(2.0, 0.0, "m/s", ""))
        lv.write_buffer(Buffer([VectorFrame(comps, scales, {}, lv.Grid(8, 8, 1), 1)], {}), str(tmp_path / f"B{k:05d}.vc7"))
    roles = Roles(dt=0.5, sensors={"cp": Sensor(probe={"component": "u", "at": {"x": 12.0, "y": 1.0}})})
    import_file(tmp_path, tmp_path / "davis.zarr", roles, fmt="piv", report=lambda line: None)
    ds = open_zarr(tmp_path / "davis.zarr")
    assert ds.n_time == n and ds.grid.shape == bad.shape
    np.testing.assert_allclose(ds.grid.coords["x"], 10.0 + (np.arange(len(x)) + 0.5) * 0.125 * 8)
    f = ds.grid.to_fields(ds.snapshot_data[3])
    np.testing.assert_allclose(f[0][~bad], 2.0 * u[..., 3][~bad], rtol=1e-6)  # the intensity scale applied
    assert np.all(ds.grid.to_fields(ds.weights)[:, bad] == 0)


# ---- Nek5000 and OpenFOAM (unstructured) ------------------------------------------------------------


def _gl_at(flow, xp):
    x, t, q, s = flow
    re = np.stack([np.interp(xp, x, q.real[:, k]) for k in range(q.shape[1])])
    im = np.stack([np.interp(xp, x, q.imag[:, k]) for k in range(q.shape[1])])
    return re, im  # (n_time, n_points)


@pytest.mark.parametrize("n", [20, pytest.param(N_SHORT, marks=pytest.mark.slow)])
def test_nek5000_series_written_by_pymech_imports_with_gll_weights(flow, tmp_path, n):
    """A Nek5000 series of n field files written by pymech: the GLL mass matrix, the values, and
    (the long series, slow) an observer identified on it."""
    from pymech.core import HexaData
    import pymech

    x, t, q, s = flow
    nel, lx = 6, 5
    xg, _ = gll_nodes_weights(lx)
    edges = np.linspace(-8.0, 20.0, nel + 1)
    pts = []
    for e in range(nel):
        X = edges[e] + (xg + 1) / 2 * (edges[e + 1] - edges[e])
        Yy = 0.75 * (xg + 1)  # y in [0, 1.5]
        pts.append(np.meshgrid(X, Yy))
    xp = np.concatenate([p[0].ravel() for p in pts])
    re, im = _gl_at(flow, xp)
    yp = np.concatenate([p[1].ravel() for p in pts])
    for k in range(n):
        h = HexaData(2, nel, [lx, lx, 1], [2, 2, 0, 0, 0])
        h.time, h.istep, h.wdsz, h.endian = float(t[k]), k, 8, "little"
        h.lr1 = [lx, lx, 1]
        h.var = [2, 2, 0, 0, 0]
        h.ncurv = []
        off = 0
        for e in range(nel):
            m = lx * lx
            h.elem[e].pos[0, 0] = pts[e][0]
            h.elem[e].pos[1, 0] = pts[e][1]
            h.elem[e].vel[0, 0] = (re[k, off : off + m] * np.exp(-yp[off : off + m])).reshape(lx, lx)
            h.elem[e].vel[1, 0] = (im[k, off : off + m] * np.exp(-yp[off : off + m])).reshape(lx, lx)
            off += m
        pymech.writenek(str(tmp_path / f"gl0.f{k + 1:05d}"), h)
    probe = lambda x0: Sensor(probe={"component": "u", "at": {"x": x0, "y": 0.0}}, x=x0)
    roles = Roles(sensors={"s": probe(-7.0), "cp": probe(12.0)}, input_sensor="s", downstream_sensor="cp")
    import_file(tmp_path / "gl0.f00001", tmp_path / "nek.zarr", roles)
    ds = open_zarr(tmp_path / "nek.zarr")
    assert ds.n_time == n and ds.grid.components == ("u", "v") and ds.grid.shape == (nel * lx * lx,)
    assert ds.dt == pytest.approx(0.5)
    assert ds.weights[: lx * lx].sum() == pytest.approx((edges[1] - edges[0]) * 1.5, rel=1e-12)  # GLL mass matrix
    assert ds.weights.sum() == pytest.approx(2 * 28.0 * 1.5, rel=1e-12)  # two components over [-8, 20] x [0, 1.5]
    np.testing.assert_allclose(ds.snapshot_data[9, : nel * lx * lx], re[9] * np.exp(-yp), rtol=1e-6, atol=1e-7)
    if n == N_SHORT:
        assert identify(tmp_path / "nek.zarr", tmp_path, *SHORT) > 80.0


@pytest.mark.parametrize("n", [20, pytest.param(N_SHORT, marks=pytest.mark.slow)])
def test_openfoam_case_written_by_foamlib_imports_with_cell_volumes(flow, tmp_path, n):
    """A 2-D OpenFOAM case (U, C, V in its time directories, as foamlib writes them); the long one
    (slow) is identified."""
    from foamlib import FoamFieldFile

    x, t, q, s = flow
    xe = np.linspace(-8.0, 20.0, 29)
    ye = np.array([0.0, 0.4, 1.0, 1.5])
    xc, yc = (xe[1:] + xe[:-1]) / 2, (ye[1:] + ye[:-1]) / 2
    Xc, Yc = np.meshgrid(xc, yc)
    vol = np.outer(np.diff(ye), np.diff(xe)).ravel() * 0.1  # a slab 0.1 deep
    re, im = _gl_at(flow, Xc.ravel())
    case = tmp_path / "case"
    (case / "system").mkdir(parents=True)
    (case / "system" / "controlDict").write_text("FoamFile { format ascii; class dictionary; object controlDict; }\n"
                                                 "application icoFoam;\n")

    def write(d, name, cls, values, dims):
        d.mkdir(exist_ok=True)
        f = FoamFieldFile(d / name)
        f.header = {"version": 2.0, "format": "ascii", "class": cls, "object": name}  # type: ignore[assignment]
        f.dimensions = dims
        f.internal_field = values
        f.boundary_field = {}

    for k in range(1, n + 1):
        d = case / f"{t[k - 1] + 0.5:g}"
        U = np.column_stack([re[k - 1] * np.exp(-Yc.ravel()), im[k - 1] * np.exp(-Yc.ravel()), np.zeros(Xc.size)])
        write(d, "U", "volVectorField", U, [0, 1, -1, 0, 0, 0, 0])
        if k == 1:
            write(d, "C", "volVectorField", np.column_stack([Xc.ravel(), Yc.ravel(), np.full(Xc.size, 0.05)]),
                  [0, 1, 0, 0, 0, 0, 0])
            write(d, "V", "volScalarField::Internal", vol, [0, 3, 0, 0, 0, 0, 0])
    probe = lambda x0: Sensor(probe={"component": "Ux", "at": {"x": x0, "y": 0.2}}, x=x0)
    roles = Roles(sensors={"s": probe(-7.0), "cp": probe(12.0)}, input_sensor="s", downstream_sensor="cp")
    import_file(case, tmp_path / "foam.zarr", roles)
    ds = open_zarr(tmp_path / "foam.zarr")
    assert ds.grid.components == ("Ux", "Uy") and ds.n_time == n  # Uz is zero: a 2-D case
    np.testing.assert_allclose(ds.weights, np.concatenate([vol, vol]))
    np.testing.assert_allclose(ds.t, t[:n] + 0.5)
    if n == N_SHORT:
        assert identify(tmp_path / "foam.zarr", tmp_path, *SHORT) > 80.0


def test_bad_files_give_one_line_and_leave_nothing(flow, tmp_path):
    x, t, u, v, s = fields_2d(flow)
    path = tmp_path / "f.nc"
    xr.Dataset({"u": (("y", "x", "t"), u), "v": (("y", "x", "t"), v), "s": (("t2",), s[:-3])},
               coords={"x": x, "y": Y, "t": t}).to_netcdf(path)
    cases = [({**ROLES_2D, "components": ["u", "w"]}, "f.nc: w: no such variable"),
             ({**ROLES_2D, "sensors": {"s": Sensor(var="s")}}, "f.nc: s: sensor s: 7198 samples, the snapshots have 7201"),
             ({**ROLES_2D, "grid": {"y": "y"}}, "f.nc: u,v: spatial shape (4, 24) but coordinates for ['y'] only"),
             ({**ROLES_2D, "sensors": {"s": Sensor(probe={"component": "q", "at": {"x": 0}})}},
              "f.nc: sensors.s: probe component 'q' is not one of ['u', 'v']")]
    for roles, line in cases:
        with pytest.raises(ImportFailure) as exc:
            import_file(path, tmp_path / "x.zarr", Roles(**roles))
        assert str(exc.value).replace(str(tmp_path) + "/", "").startswith(line), str(exc.value)
        assert "\n" not in str(exc.value)
        assert not (tmp_path / "x.zarr").exists() and not (tmp_path / "x.zarr.partial").exists()


def test_check_reports_gaps_non_uniform_sampling_and_short_records(flow, tmp_path):
    x, t, u, v, s = fields_2d(flow)
    n = 400
    tt = t[:n].copy()
    tt[200:] += 5.0  # a gap of 10 samples
    tt[50] += 0.01  # jitter
    xr.Dataset({"u": (("y", "x", "t"), u[..., :n]), "v": (("y", "x", "t"), v[..., :n]), "s": (("t",), s[:n])},
               coords={"x": x, "y": Y, "t": tt}).to_netcdf(tmp_path / "g.nc")
    roles = Roles(**{**ROLES_2D, "sensors": {"s": Sensor(var="s", x=-7.0)}, "downstream_sensor": None})
    import_file(tmp_path / "g.nc", tmp_path / "g.zarr", roles)
    lines = check_dataset(tmp_path / "g.zarr", velocity=0.1)
    text = "\n".join(lines)
    assert "time: 1 gaps (first at t=99.5, 11 dt)" in text
    assert "non-uniform sampling" in text
    assert "shorter than the convective delay of sensor s" in text  # (20 - (-7)) / 0.1 = 270 > 204.5
    assert all(line.startswith(str(tmp_path / "g.zarr")) for line in lines)
    assert check_dataset(tmp_path / "g.zarr", velocity=2.0) == [l for l in lines if "convective" not in l]
