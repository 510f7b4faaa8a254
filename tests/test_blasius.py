"""Tests of the Blasius LNS solver (dynobs.solver.blasius) on a tiny grid."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from dynobs.data import load_dataset
from dynobs.paper import PAPER
from dynobs.solver import blasius as bl
from dynobs.solver.blasius import run as blrun
from dynobs.solver.blasius.operators import (central_stencils, fd_weights, gaussian_force,
                                             wall_normal_grid)

TINY = bl.Config(grid="tiny", impulse_cache="")


@pytest.fixture(scope="module")
def system():
    return bl.build_system(TINY)


def test_shapes_and_band(system):
    n = system.n
    assert system.M.shape == system.L.shape == (n, n)
    assert system.F_w.shape == system.B_u.shape == (n,)
    assert system.C.shape == (len(system.sensor_names), n)
    assert system.M_snap.shape == (system.snap_grid.n_space, n)
    assert system.snap_weights.shape == (system.snap_grid.n_space,)
    for A in (system.M, system.L):
        r, c = A.nonzero()
        assert np.max(np.abs(r - c)) <= system.bandwidth
        assert A.nnz <= n * (9 + 7 * system.n_y)
    assert system.sensor_names[:2] == ("s", "cp")
    assert "lse10_500_950_03" in system.sensor_names
    assert len([s for s in system.sensor_names if s.startswith("lse17_150_950_")]) == 17


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_central_differences_exact_on_polynomials(k):
    w = central_stencils()[f"d{k}"]
    offs = np.arange(-4, 5)
    for p in range(0, 7):
        x0 = 0.3
        exact = 0.0 if p < k else np.prod(np.arange(p, p - k, -1)) * x0 ** (p - k)
        assert w @ (x0 + offs) ** p == pytest.approx(exact, abs=1e-9)


def test_fornberg_weights():
    w = fd_weights(0.0, np.array([-1.0, 0.0, 1.0]), 2)
    np.testing.assert_allclose(w[1], [-0.5, 0, 0.5], atol=1e-14)
    np.testing.assert_allclose(w[2], [1, -2, 1], atol=1e-14)


def test_chebyshev_derivative_and_boundary_conditions():
    wn = wall_normal_grid(24, 40.0, 4.0)
    a = 4.0 * 40.0 / (40.0 - 8.0)
    b = 1.0 + 2.0 * a / 40.0
    y = wn.y
    xi = (b * y - a) / (y + a)  # inverse map
    dxidy = a * (b + 1) / (y + a) ** 2
    for p in range(1, 6):
        np.testing.assert_allclose(wn.Dy @ xi**p, p * xi ** (p - 1) * dxidy, atol=1e-10)
    # quadrature: int_0^40 exp(-y/5) dy
    assert wn.quad @ np.exp(-y / 5) == pytest.approx(5 * (1 - np.exp(-8)), rel=1e-8)
    q = np.random.default_rng(0).standard_normal(len(wn.free))
    psi = wn.E @ q
    assert psi[0] == 0 and psi[-1] == 0  # psi = 0 at wall and top
    u = wn.U1 @ q
    assert abs(u[0]) < 1e-10 * np.abs(u).max() and abs(u[-1]) < 1e-10 * np.abs(u).max()  # u = 0
    np.testing.assert_allclose(wn.E[wn.free], np.eye(len(wn.free)), atol=1e-14)
    np.testing.assert_allclose(wn.D[1], wn.U1[wn.free], atol=1e-12)
    # exact on psi = (1 - xi^2)^2 xi^3, which satisfies psi = psi_y = 0 at both ends
    P = np.polynomial.Polynomial([0, 0, 0, 1]) * np.polynomial.Polynomial([1, 0, -1]) ** 2
    s1 = dxidy
    s2 = -2.0 * a * (b + 1) / (y + a) ** 3
    vals = P(xi)[wn.free]
    np.testing.assert_allclose(wn.U1 @ vals, s1 * P.deriv(1)(xi), atol=1e-9)
    d2 = (s1**2 * P.deriv(2)(xi) + s2 * P.deriv(1)(xi))[wn.free]
    np.testing.assert_allclose(wn.D[2] @ vals, d2, atol=1e-8)


def test_snapshot_divergence_free_and_no_slip(system):
    # a smooth streamfunction satisfying psi = psi_y = 0 at the wall and the top
    X, Y = np.meshgrid(system.x, system.wn.y[system.wn.free], indexing="ij")
    psi = (np.sin(0.05 * X) * Y**2 * (system.cfg.y_max - Y) ** 2 * np.exp(-Y / 2)).ravel()
    u, v = system.snap_grid.to_fields(system.snapshot(psi))
    scale = np.abs(u).max()
    assert np.all(np.abs(u[0]) < 1e-12 * scale) and np.all(np.abs(v[0]) < 1e-12 * scale)  # no slip
    assert np.all(np.abs(v[-1]) < 1e-12 * scale)  # top: v = 0
    # du/dx with the same stencil (interior window columns) + dv/dy (Chebyshev) = 0
    d1 = central_stencils()["d1"] / system.grid.dx
    dudx = sum(d1[o] * u[:, 4 + o - 4: u.shape[1] - 4 + o - 4] for o in range(9) if d1[o])
    # d/dy of the clamped interpolant (the basis the solver uses), from v at the interior nodes
    dvdy = system.wn.U1 @ v[system.wn.free]
    np.testing.assert_allclose(dudx + dvdy[:, 4:-4], 0.0, atol=1e-10 * np.abs(dvdy).max())


def test_snapshot_matrix_matches_fast_map(system):
    psi = np.random.default_rng(2).standard_normal(system.n)
    np.testing.assert_allclose(system.M_snap @ psi, system.snapshot(psi), atol=1e-10)


def test_mass_matrix_is_zero_extended_laplacian(system):
    """Inflow/outflow columns: M acts as -lap on psi extended by zeros (psi = psi_x = 0)."""
    rng = np.random.default_rng(3)
    psi = rng.standard_normal(system.n)
    P = np.pad(psi.reshape(system.n_x, system.n_y), ((4, 4), (0, 0)))
    d2 = central_stencils()["d2"] / system.grid.dx**2
    pxx = sum(d2[o] * P[o: o + system.n_x] for o in range(9))
    ref = -(pxx + psi.reshape(system.n_x, system.n_y) @ system.wn.D[2].T)
    np.testing.assert_allclose(system.M @ psi, ref.ravel(), atol=1e-10)
    np.testing.assert_allclose(system.apply_M(psi), ref.ravel(), atol=1e-10)


def test_sensor_functional_on_snapshot_equals_solver_sensor(system):
    psi = np.random.default_rng(4).standard_normal(system.n)
    snap = system.snapshot(psi)
    sens = system.sensors(psi)
    for j, name in enumerate(("s", "cp")):
        assert system.snap_ops[name] @ snap == pytest.approx(sens[j], rel=1e-10, abs=1e-12)


def test_solenoidal_forcing_is_divergence_free_and_curl_consistent():
    fc = bl.Config().forcing
    h = 1e-4
    x, y = np.meshgrid(np.linspace(40, 60, 9), np.linspace(0.5, 1.4, 9))
    fu, fv, curl = gaussian_force(fc, x, y)
    div = ((gaussian_force(fc, x + h, y)[0] - gaussian_force(fc, x - h, y)[0])
           + (gaussian_force(fc, x, y + h)[1] - gaussian_force(fc, x, y - h)[1])) / (2 * h)
    assert np.abs(div).max() < 1e-6 * np.abs(fu).max() / 0.25
    c = ((gaussian_force(fc, x + h, y)[1] - gaussian_force(fc, x - h, y)[1])
         - (gaussian_force(fc, x, y + h)[0] - gaussian_force(fc, x, y - h)[0])) / (2 * h)
    np.testing.assert_allclose(c, curl, atol=1e-5 * np.abs(curl).max())


def test_block_tridiagonal_solver_matches_sparse(system):
    from dynobs.solver.blasius.stepper import BlockTridiagLU
    A = system.M - 0.5 * system.L
    lu = BlockTridiagLU(system.blocks_M - 0.5 * system.blocks_L)
    b = np.random.default_rng(5).standard_normal((system.n, 3))
    x = lu.solve(b)
    np.testing.assert_allclose(A @ x, b, atol=1e-9 * np.abs(b).max())


def test_validate_names_the_key():
    with pytest.raises(ValueError, match="solver.grid"):
        bl.validate(bl.Config(grid="huge"))
    with pytest.raises(ValueError, match="solver.dt_internal"):
        bl.validate(bl.Config(dt_internal=0.7))
    with pytest.raises(ValueError, match="solver.method"):
        bl.validate(bl.Config(method="magic"))
    with pytest.raises(ValueError, match="solver.forcing.kind"):
        bl.validate(dataclasses.replace(bl.Config(), forcing=bl.config.GaussianForceConfig(kind="x")))


N_TIME = 120  # 600 time units < impulse_time of the tiny preset


def _run(tmp_path, name, cfg=TINY, seed=7):
    bl.simulate(cfg, n_time=N_TIME, rng=np.random.default_rng(seed), path=tmp_path / name,
                progress=False)
    return load_dataset(tmp_path / name)


@pytest.mark.filterwarnings("ignore:impulse response not decayed")  # tiny grid; n_time*dt < impulse_time
def test_determinism_and_fast_path_equals_direct(tmp_path):
    a = _run(tmp_path, "a")
    b = _run(tmp_path, "b")
    np.testing.assert_array_equal(a.s, b.s)
    np.testing.assert_array_equal(np.asarray(a.snapshot_data), np.asarray(b.snapshot_data))
    d = _run(tmp_path, "d", dataclasses.replace(TINY, method="direct"))
    np.testing.assert_allclose(a.s, d.s, atol=1e-9 * np.abs(d.s).max())
    np.testing.assert_allclose(a.sensors["cp"], d.sensors["cp"], atol=1e-9 * np.abs(d.sensors["cp"]).max())
    np.testing.assert_allclose(a.snapshot_data, d.snapshot_data, atol=1e-6 * np.abs(d.snapshot_data).max())
    assert a.snapshot_data.shape == (N_TIME, a.grid.n_space)
    assert a.grid.components == ("u", "v") and list(a.grid.coords) == ["y", "x"]
    assert abs(a.s[0]) < 1e-12 * np.abs(a.s).max()  # from rest
    # sensor functional on the stored float32 snapshots reproduces s
    np.testing.assert_allclose(a.sensor_ops["s"] @ np.asarray(a.snapshot_data, float).T, a.s,
                               atol=1e-5 * np.abs(a.s).max())


class _Boom(RuntimeError):
    pass


@pytest.mark.filterwarnings("ignore:impulse response not decayed")  # tiny grid; n_time*dt < impulse_time
@pytest.mark.parametrize("method", ["direct", "impulse"])
def test_resume_after_interruption_is_bit_identical(tmp_path, monkeypatch, method):
    cfg = dataclasses.replace(TINY, method=method, checkpoint_seconds=1e-9)
    ref = _run(tmp_path, "ref", cfg)
    calls = {"n": 0}
    if method == "direct":
        orig = blrun.DatasetWriter.write

        def write(self, *a, **k):
            calls["n"] += 1
            if calls["n"] == 3:
                raise _Boom
            return orig(self, *a, **k)
        monkeypatch.setattr(blrun.DatasetWriter, "write", write)
    else:
        orig = blrun._fft_conv
        monkeypatch.setattr(blrun, "_CHUNK_BYTES", 1.0)

        def conv(*a, **k):
            calls["n"] += 1
            if calls["n"] == 5:
                raise _Boom
            return orig(*a, **k)
        monkeypatch.setattr(blrun, "_fft_conv", conv)
    with pytest.raises(_Boom):
        _run(tmp_path, "run", cfg)
    assert not (tmp_path / "run").exists()  # never a half-written dataset
    assert (tmp_path / "run.partial" / "checkpoint.npz").exists()
    monkeypatch.undo()
    if method == "impulse":
        monkeypatch.setattr(blrun, "_CHUNK_BYTES", 1.0)
    res = _run(tmp_path, "run", cfg)
    np.testing.assert_array_equal(ref.s, res.s)
    np.testing.assert_array_equal(np.asarray(ref.snapshot_data), np.asarray(res.snapshot_data))
    assert not (tmp_path / "run.partial").exists()


def test_closed_loop_with_zero_controller_equals_open_loop(tmp_path):
    cfg = dataclasses.replace(TINY, method="direct")
    ref = _run(tmp_path, "ol", cfg)
    seen = []

    def ctrl(n, hist):
        assert len(hist["s"]) == n + 1 and len(hist["u"]) == n
        seen.append(n)
        return 0.0
    out = bl.simulate_closed_loop(cfg, ctrl, n_time=N_TIME, rng=np.random.default_rng(7),
                                  progress=False)
    np.testing.assert_allclose(out["s"], ref.s, atol=1e-12 * np.abs(ref.s).max())
    assert seen == list(range(N_TIME))
    # a non-zero control changes the downstream sensor
    out2 = bl.simulate_closed_loop(cfg, lambda n, h: 1.0 if n == 10 else 0.0, n_time=N_TIME,
                                   rng=np.random.default_rng(7), progress=False)
    assert np.abs(out2["cp"] - ref.sensors["cp"]).max() > 0


@pytest.mark.slow
def test_verification_quick_grid():
    from dynobs.stability.verify import run_verification
    r = run_verification("quick", frequencies=(0.05, 0.04), skip=("grid",),
                         eigen_shifts=(0.05, 0.2), progress=False)
    # TS waves against parallel Orr-Sommerfeld theory (N-factor within 10%, wavenumber within 2%)
    assert r["ts_nfactor_rel_err"] < 0.10
    assert r["ts_wavenumber_rel_err"] < 0.02
    # the impulse wave packet travels at the paper's 0.375 +- 10%
    assert abs(r["packet_group_velocity"] - PAPER["group_velocity"].value) < 0.1 * PAPER["group_velocity"].value
    # no reflected wave from the fringe above 1e-3 of the incident one
    assert r["reflection_ratio"] < 1e-3
    assert r["max_growth_rate"] < 0


@pytest.mark.filterwarnings("ignore:impulse response not decayed")
def test_one_stepping_gives_every_impulse_response_bitwise_as_separate_steppings(tmp_path):
    """w and u as two columns of the same solves, w's full state kept: each response is bitwise what a
    stepping of its input alone gives, and the three are cache entries built by the first request."""
    import dataclasses

    from dynobs.solver.blasius.responses import entry_paths, impulse_response, impulse_response_state
    from dynobs.solver.blasius.stepper import CrankNicolson

    cfg = dataclasses.replace(TINY, impulse_time=300.0)
    system = bl.build_system(cfg)
    cn = CrankNicolson(system, system.grid.dt_internal)
    alone = {i: impulse_response(system, input=i, stepper=cn, progress=False) for i in ("w", "u")}
    state_alone = impulse_response_state(system, stepper=cn, progress=False)
    w = impulse_response(system, input="w", cache_dir=tmp_path, stepper=cn, progress=False)
    assert all(p.is_dir() for p in entry_paths(cfg, tmp_path).values())  # u and the state came with w
    u = impulse_response(system, input="u", cache_dir=tmp_path, stepper=cn, progress=False)
    state = impulse_response_state(system, cache_dir=tmp_path, stepper=cn, progress=False)
    for i, got in (("w", w), ("u", u)):
        np.testing.assert_array_equal(got.snapshots, alone[i].snapshots)
        np.testing.assert_array_equal(got.signals, alone[i].signals)
    np.testing.assert_array_equal(state, state_alone)
    np.testing.assert_array_equal(system.snapshot(np.asarray(state[5])), w.snapshots[5])
    # a column of a joint solve is a solve on its own, bit for bit
    b = np.random.default_rng(0).standard_normal((system.n, 3))
    np.testing.assert_array_equal(cn.lu.solve_columns(b), np.stack([cn.lu.solve(b[:, j]) for j in range(3)], axis=1))


def test_the_fft_convolution_is_bitwise_the_same_on_one_thread_or_two():
    import scipy.fft as sfft

    rng = np.random.default_rng(4)
    h, w = rng.standard_normal((300, 257)), rng.standard_normal(4000)
    nfft = sfft.next_fast_len(w.size + 300, real=True)
    wf = sfft.rfft(w, n=nfft)
    one = blrun._fft_conv(h, wf, nfft, 100, 3000, workers=1)
    np.testing.assert_array_equal(blrun._fft_conv(h, wf, nfft, 100, 3000, workers=2), one)
    np.testing.assert_allclose(one[:, 7], np.convolve(w, h[:, 7])[100:3100], atol=1e-10)
