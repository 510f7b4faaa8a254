"""The Galerkin model and its Kalman filter (§3 of the paper): exact recoveries and library cross-checks."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.integrate as si
import scipy.linalg as sla

from dynobs import galerkin as gal
from dynobs.kalman import kalman_predictor, run_kalman_predictor
from dynobs.solver import ginzburg_landau as gl

GL_SMALL = gl.Config(n_points=72)  # 140 real states, globally stable: Riccati equations in a fraction of a second


def gramian_modes(full: gal.FullSystem, A_d: np.ndarray, B_d: np.ndarray) -> np.ndarray:
    """The exact POD modes of the controllability Gramian, W-orthonormal, all n of them."""
    P = sla.solve_discrete_lyapunov(A_d, B_d @ B_d.T)
    sw = np.sqrt(full.weights)
    lam, V = np.linalg.eigh(sw[:, None] * P * sw[None, :])
    return V[:, ::-1] / sw[:, None]


@pytest.mark.parametrize("riccati", gal.RICCATI)
def test_galerkin_kalman_on_the_true_modes_with_k_n_is_the_true_kalman_filter(riccati):
    full, extra = gl.full_operator(GL_SMALL)
    true = extra["true"]
    Phi = gramian_modes(full, true.A, true.B_w)
    assert Phi.shape == (full.n, full.n)
    np.testing.assert_allclose(full.inner(Phi, Phi), np.eye(full.n), atol=1e-10)
    go = gal.galerkin_observer(full, Phi, method=riccati)
    # the projected, discretised model is the sampled system in the modal basis (Eq. 3.2)
    np.testing.assert_allclose(Phi @ go.rom.A_w, true.A @ Phi, atol=1e-10)
    np.testing.assert_allclose(Phi @ go.rom.B_w * np.sqrt(full.noise_var), true.B_w, atol=1e-10)
    np.testing.assert_allclose(go.rom.C, true.C_s @ Phi, atol=1e-12)
    # and its Kalman gain (3.4) is the true system's
    L_true = kalman_predictor(true.A, true.B_w, true.C_s, true.W, true.G)
    np.testing.assert_allclose(Phi @ go.L, L_true, rtol=0, atol=1e-8 * np.abs(L_true).max())
    # so the estimates coincide, state for state, on any signal
    s = np.random.default_rng(0).standard_normal((1, 400))
    x_true = run_kalman_predictor(true.A, true.C_s, L_true, s)
    np.testing.assert_allclose(Phi @ go.estimate(s), x_true, atol=1e-8 * np.abs(x_true).max())
    assert go.rom.rho < 1 and go.rho_A_s < 1 and go.growth_rate < 0


def test_dlqe_and_the_scipy_riccati_agree_and_solve_3_4():
    rng = np.random.default_rng(3)
    A = rng.standard_normal((6, 6))
    A *= 0.95 / np.abs(np.linalg.eigvals(A)).max()
    B, C = rng.standard_normal((6, 2)), rng.standard_normal((1, 6))
    W, G = 0.7, 0.05
    L_sp = gal.kalman_gain(A, B, C, W, G, "scipy")
    L_ct = gal.kalman_gain(A, B, C, W, G, "control")
    np.testing.assert_allclose(L_ct, L_sp, rtol=1e-9)
    P = sla.solve_discrete_are(A.T, C.T, W * B @ B.T, np.atleast_2d(G))
    residual = A @ P @ A.T - A @ P @ C.T @ np.linalg.inv(C @ P @ C.T + G) @ C @ P @ A.T + W * B @ B.T - P  # (3.4a)
    assert np.abs(residual).max() < 1e-9 * np.abs(P).max()
    np.testing.assert_allclose(L_sp, A @ P @ C.T / (C @ P @ C.T + G), rtol=1e-9)  # (3.4b)
    with pytest.raises(ValueError, match="galerkin.riccati"):
        gal.kalman_gain(A, B, C, W, G, "bogus")


@pytest.mark.parametrize("n_sub", [1, 3])
def test_zero_order_hold_is_exact(n_sub):
    rng = np.random.default_rng(1)
    A = rng.standard_normal((4, 4)) - 2 * np.eye(4)
    rom = gal.ContinuousROM(A, rng.standard_normal(4), rng.standard_normal((1, 4)))
    dt = 0.7
    d = gal.discretise(rom, dt, n_sub)
    np.testing.assert_allclose(d.A_w, sla.expm(A * dt), rtol=1e-12)
    h = dt / n_sub
    for j in range(n_sub):  # B_w column j: the input held on [j h, (j+1) h), seen at dt
        col = si.quad_vec(lambda tau: sla.expm(A * (dt - tau)) @ rom.B, j * h, (j + 1) * h)[0]
        np.testing.assert_allclose(d.B_w[:, j], col, rtol=1e-9, atol=1e-12)


def test_impulse_response_pod_is_the_gramian_pod():
    """The POD of the sampled impulse response is the POD of the controllability Gramian (Barbagallo et al.)."""
    cfg = dataclasses.replace(GL_SMALL, dt=2.0)  # 750 snapshots
    full, extra = gl.full_operator(cfg)
    X = gl.full_impulse(cfg, full, extra["A"], 1500.0)[:, 1:]  # decayed to 1e-11
    ip = gal.impulse_pod(full, X, 6)
    np.testing.assert_allclose(full.inner(ip.modes, ip.modes), np.eye(6), atol=1e-10)
    A_d = extra["true"].A
    Phi = gramian_modes(full, A_d, X[:, :1])  # the Gramian of (A_d, h(1))
    sw = np.sqrt(full.weights)[:, None]
    for j in range(6):  # modes agree up to sign, the eigenvalues up to the 1/m of the correlation matrix
        assert abs(abs(full.inner(ip.modes[:, j : j + 1], Phi[:, j : j + 1])[0, 0]) - 1) < 1e-6
    assert np.max(sla.subspace_angles(sw * ip.modes, sw * Phi[:, :6])) < 1e-4
    # with too few snapshots for the k asked, the error names the key
    with pytest.raises(ValueError, match="galerkin.k=12"):
        gal.impulse_pod(full, X[:, :8], 12)


def test_galerkin_model_converges_to_the_true_kalman_filter_with_k():
    full, extra = gl.full_operator(GL_SMALL)
    true = extra["true"]
    X = gl.full_impulse(GL_SMALL, full, extra["A"], 200.0)[:, 1:]
    L_true = kalman_predictor(true.A, true.B_w, true.C_s, true.W, true.G)
    rng = np.random.default_rng(5)
    w = rng.standard_normal((true.B_w.shape[1], 3000))
    x = np.zeros((full.n, 3000))
    for n in range(2999):
        x[:, n + 1] = true.A @ x[:, n] + true.B_w @ w[:, n]
    s = true.C_s @ x
    win = true.M_snap
    ref = win @ run_kalman_predictor(true.A, true.C_s, L_true, s)
    err_true = np.linalg.norm(win @ x - ref)
    errs = {}
    for k in (4, 8, 16):
        go = gal.galerkin_observer(full, gal.impulse_pod(full, X, k).modes)
        errs[k] = np.linalg.norm(win @ x - win @ go.Phi @ go.estimate(s))
    assert errs[16] < errs[8] < errs[4]
    assert errs[16] < 1.05 * err_true


def test_blasius_full_system_uses_the_solvers_maps(tmp_path):
    from dynobs.solver import blasius as bl
    from dynobs.solver.blasius import full as bl_full
    from dynobs.solver.blasius.responses import impulse_response_state
    from dynobs.solver.blasius.run import impulse_response

    cfg = bl.Config(grid="tiny", impulse_cache="", impulse_time=200.0)
    system = bl.build_system(cfg)
    full = bl_full.full_operator(system)
    rng = np.random.default_rng(2)
    psi = rng.standard_normal((system.n, 3))
    # the energy inner product is symmetric and positive, and the operator is M^-1 L
    G = full.inner(psi, psi)
    np.testing.assert_allclose(G, G.T, rtol=1e-10)
    assert np.all(np.linalg.eigvalsh(G) > 0)
    np.testing.assert_allclose(system.M @ full.apply_A(psi), system.L @ psi, atol=1e-8 * np.abs(system.L @ psi).max())
    np.testing.assert_allclose(system.M @ full.f, system.F_w, atol=1e-10 * np.abs(system.F_w).max())
    # the whole-domain velocity restricted to the window is the solver's snapshot
    u_all = full.Q @ psi[:, 0]
    ny_all = len(system.wn.y)
    u = u_all[: ny_all * system.n_x].reshape(ny_all, system.n_x)
    snap = system.snap_grid.to_fields(system.snapshot(psi[:, 0]))[0]
    cols = np.flatnonzero(np.isin(system.x, system.snap_grid.coords["x"]))
    rows = np.flatnonzero(np.isin(system.wn.y, system.snap_grid.coords["y"]))
    np.testing.assert_allclose(u[np.ix_(rows, cols)], snap, atol=1e-12 * np.abs(snap).max())
    # the full-state impulse response, cached, is the solver's impulse response on the window
    with pytest.warns(RuntimeWarning, match="not decayed"):  # built with w's and u's responses, checked
        states = impulse_response_state(system, cache_dir=tmp_path, progress=False)
    again = impulse_response_state(system, cache_dir=tmp_path, progress=False)
    np.testing.assert_array_equal(states, again)
    with pytest.warns(RuntimeWarning, match="not decayed"):  # 200 time units: short, on purpose
        ir = impulse_response(system, progress=False)
    K = states.shape[0] - 1
    assert K == 40
    np.testing.assert_allclose(system.snapshot(np.asarray(states).T).T, ir.snapshots, atol=1e-12)


@pytest.mark.parametrize("key, value", [("k", 0), ("impulse_stride", 0), ("impulse_length", -1.0), ("G", -1.0),
                                        ("riccati", "lapack"), ("k_study", [0]), ("stride_study", [0]),
                                        ("length_study", [0.0])])
def test_galerkin_config_names_the_key(key, value):
    with pytest.raises(ValueError, match=f"galerkin.{key}"):
        dataclasses.replace(gal.GalerkinConfig(), **{key: value}).validate()
