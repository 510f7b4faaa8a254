"""§6: the actuator model (6.1), the LQR, the fast closed loop and the true-system LQG reference."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg as sla
from omegaconf import OmegaConf

from dynobs.control.closed_loop import (Controller, ObserverController, add_response, close_loop,
                                        loop_spectral_radius, window_energy)
from dynobs.control.config import ControlConfig, ExcitationConfig
from dynobs.control.excitation import excitation_signal
from dynobs.control.lqr import dare_residual, lqr_gain, weight_matrix
from dynobs.control.model import control_model
from dynobs.control.reference import exact_loop_spectral_radius
from dynobs.control.window import restrict_window
from dynobs.data import SnapshotGrid, load_dataset
from dynobs.ident import identify_subspace
from dynobs.solver import ginzburg_landau as gl
from dynobs.sources.base import TrueSystem


def random_stable(n, n_u, n_y, seed, radius=(0.3, 0.95)):
    rng = np.random.default_rng(seed)
    blocks = []
    while sum(b.shape[0] for b in blocks) < n:
        r, th = rng.uniform(*radius), rng.uniform(0.1, 3.0)
        if n - sum(b.shape[0] for b in blocks) >= 2:
            blocks.append(r * np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]))
        else:
            blocks.append(np.array([[r]]))
    T = rng.standard_normal((n, n))
    A = T @ sla.block_diag(*blocks) @ np.linalg.inv(T)
    return A, rng.standard_normal((n, n_u)), rng.standard_normal((n_y, n))


# ---- LQR ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("objective", ["energy", "cp"])
def test_lqr_gain_is_python_controls_dlqr_with_the_papers_sign(objective):
    import control as ct

    A, B, C = random_stable(8, 1, 1, seed=4, radius=(0.6, 1.05))  # some poles outside the unit circle
    weight = 0.7
    Q = weight_matrix(objective, 8, C)
    lq = lqr_gain(A, B, Q, weight)
    K_pc, P_pc, _ = ct.dlqr(A, B, Q, np.array([[weight**2]]))
    np.testing.assert_allclose(lq.K, -K_pc, rtol=1e-10, atol=1e-12)  # u = K x, python-control u = -K_pc x
    P = sla.solve_discrete_are(A, B, Q, np.array([[weight**2]]))
    np.testing.assert_allclose(lq.P, P, rtol=1e-9, atol=1e-12 * np.abs(P).max())
    assert dare_residual(A, B, Q, weight, lq.P) < 1e-10
    # a nearby P is not a solution: the residual is a real test
    assert dare_residual(A, B, Q, weight, 1.01 * lq.P) > 1e-4
    np.testing.assert_allclose(np.sort_complex(lq.eigenvalues), np.sort_complex(np.linalg.eigvals(A + B @ lq.K)),
                               atol=1e-10)
    assert np.abs(np.linalg.eigvals(A)).max() > 1.0 > lq.rho
    # the optimal cost from x0 is x0^T P x0: sum of x^T Q x + l^2 u^2 along the closed loop
    x = np.ones(8)
    J = 0.0
    for _ in range(3000):
        u = lq.K @ x
        J += x @ Q @ x + weight**2 * float(u @ u)
        x = A @ x + B @ u
    assert J == pytest.approx(np.ones(8) @ lq.P @ np.ones(8), rel=1e-9)


def test_lqr_without_a_stabilising_solution_names_the_weight():
    A = np.diag([1.2, 0.5])
    B = np.array([[0.0], [1.0]])  # the unstable mode cannot be reached
    with pytest.raises(ValueError, match="control.weight=1"):
        lqr_gain(A, B, np.eye(2), 1.0)


# ---- the controlled observer (6.1) --------------------------------------------------------------------


def test_B_u_recovered_exactly_from_noiseless_data_with_two_inputs():
    """A known system with inputs (s, u) and as many outputs as states: the observer (6.1)
    written in output coordinates is unique, A~_s = C A C^-1 and [L~ B~_u] = C B, and noiseless
    data recover it to round-off."""
    n = 6
    A, B, C = random_stable(n, 2, n, seed=7)
    rng = np.random.default_rng(2)
    N = 1500
    inputs = rng.standard_normal((2, N))
    x = np.zeros(n)
    Y = np.empty((n, N))
    for t in range(N):
        Y[:, t] = C @ x
        x = A @ x + B @ inputs[:, t]
    m = identify_subspace(inputs, Y, n, past_horizon=8, future_horizon=4, stabilize="none")
    cm = control_model(m, inputs[0], inputs[1], Y)
    CB = C @ B
    np.testing.assert_allclose(cm.B_u[:, 0], CB[:, 1], atol=1e-8 * np.abs(CB).max())
    np.testing.assert_allclose(cm.L[:, 0], CB[:, 0], atol=1e-8 * np.abs(CB).max())
    np.testing.assert_allclose(cm.A_s, C @ A @ np.linalg.inv(C), atol=1e-8)
    # the observer (6.1) driven by both inputs reproduces the outputs
    np.testing.assert_allclose(cm.estimate(inputs[0], inputs[1]), Y, atol=1e-7 * np.abs(Y).max())


# ---- the fast closed loop -----------------------------------------------------------------------------


def small_controller(n_y_state: int = 4, seed: int = 3, gain: float = 0.3) -> Controller:
    A_s, L, K = random_stable(n_y_state, 1, 1, seed=seed, radius=(0.5, 0.9))
    B_u = np.random.default_rng(seed).standard_normal((n_y_state, 1))
    return Controller(A_s, L, 0.1 * B_u, gain * K)


def test_fir_loop_spectral_radius_is_exact_for_an_fir_plant():
    """A shift-register plant: its response u -> s is exactly finite, so the loop closed on the
    impulse response has the spectrum of the full interconnection."""
    n = 12
    A = np.diag(np.ones(n - 1), -1)  # nilpotent: x_1 <- u, x_{i+1} <- x_i
    B_u = np.zeros((n, 1))
    B_u[0] = 1.0
    C_s = np.random.default_rng(1).standard_normal((1, n))
    sysd = TrueSystem(A=A, B_w=np.zeros((n, 1)), C_s=C_s, C_sensors={}, M_snap=np.eye(n), W=1.0, G=0.0, B_u=B_u)
    h = np.concatenate([[0.0], [(C_s @ np.linalg.matrix_power(A, j - 1) @ B_u).item() for j in range(1, n + 1)]])
    for gain in (0.3, 3.0):
        ctrl = small_controller(gain=gain)
        exact = exact_loop_spectral_radius(sysd, ctrl)
        assert loop_spectral_radius(ctrl, h) == pytest.approx(exact, rel=1e-9)
    assert exact > 1.0  # the large gain destabilises the loop: the radius sees it


@pytest.fixture(scope="module")
def gl_test_run(tmp_path_factory):
    cfg = gl.Config()
    path = tmp_path_factory.mktemp("gl") / "test"
    gl.simulate(cfg, n_time=900, rng=np.random.default_rng(2), path=path)
    return cfg, load_dataset(path), gl.actuator_response(cfg)


def test_actuator_response_is_the_response_to_a_held_pulse(tmp_path):
    cfg = dataclasses.replace(gl.Config(), W=0.0)
    u = np.zeros(300)
    u[0] = 1.0
    gl.simulate(cfg, n_time=300, rng=np.random.default_rng(0), path=tmp_path / "pulse", u=u)
    ds = load_dataset(tmp_path / "pulse")
    ir = gl.actuator_response(cfg)
    np.testing.assert_allclose(ds.s, ir.signals["s"][:300], atol=1e-13)
    np.testing.assert_allclose(ds.sensors["cp"], ir.signals["cp"][:300], atol=1e-12)
    np.testing.assert_allclose(ds.snapshot_data, ir.snapshots[:300], atol=1e-6 * np.abs(ir.snapshots).max())
    np.testing.assert_array_equal(ds.sensors["u"], u)
    assert ir.signals["s"][0] == 0.0  # strictly causal


def test_fast_closed_loop_equals_direct_stepping_on_gl(gl_test_run):
    """The loop closed on impulse-response convolutions of the testing run against the sampled
    system stepped with the same controller: same u, s and c_p to round-off (900 samples = 450
    time units, shorter than the stored response: no truncation)."""
    cfg, test, ir = gl_test_run
    ctrl = small_controller(gain=0.5)
    n0 = 40
    fast = close_loop(ctrl, test.s, ir.signals["s"], n0)
    cp_fast = add_response(test.sensors["cp"], ir.signals["cp"], fast.u)
    direct = gl.simulate_closed_loop(cfg, ObserverController(ctrl, n0), n_time=900, rng=np.random.default_rng(2))
    assert np.abs(direct["u"]).max() > 0.1 * np.abs(test.s).max()  # the actuator matters
    for name, a, b in (("u", fast.u, direct["u"]), ("s", fast.s, direct["s"]), ("cp", cp_fast, direct["cp"])):
        err = np.abs(a - b).max() / np.abs(b).max()
        assert err < 1e-9, (name, err)
    mask = np.ones(test.weights.size, dtype=bool)
    _, E = window_energy(test.snapshot_data, ir.snapshots, fast.u, test.weights, mask)
    np.testing.assert_allclose(E, direct["energy"], rtol=1e-5, atol=1e-6 * direct["energy"].max())


# ---- small pieces -------------------------------------------------------------------------------------


def test_window_restriction_integrates_over_the_smaller_window():
    x = np.linspace(150.0, 950.0, 801)
    y = np.linspace(0.0, 40.0, 5)
    grid = SnapshotGrid(("u", "v"), (5, 801), {"y": y, "x": x})
    from dynobs.solver.spectral import trapezoid_weights

    w2 = (trapezoid_weights(y)[:, None] * trapezoid_weights(x)[None, :]).ravel()
    win = restrict_window(grid, np.concatenate([w2, w2]), [200.0, 700.0])
    assert win.grid.shape == (5, 501) and win.n_space == 2 * 5 * 501
    # int 1 dx dy over (200, 700) x (0, 40), each component; and int x dx dy
    assert win.weights.sum() == pytest.approx(2 * 500.0 * 40.0, rel=1e-12)
    xs = np.broadcast_to(win.grid.coords["x"], (2, 5, 501)).ravel()
    assert win.weights @ xs == pytest.approx(2 * 40.0 * (700.0**2 - 200.0**2) / 2, rel=1e-12)
    with pytest.raises(ValueError, match="control.window"):
        restrict_window(grid, np.concatenate([w2, w2]), [2000.0, 3000.0])


@pytest.mark.parametrize("kind", ["white", "prbs"])
def test_excitation_signal(kind):
    cfg = ExcitationConfig(kind=kind, amplitude=0.5, hold=3, seed=4)
    u = excitation_signal(cfg, 30000, np.random.default_rng(cfg.seed))
    np.testing.assert_array_equal(u, excitation_signal(cfg, 30000, np.random.default_rng(cfg.seed)))
    assert u.std() == pytest.approx(0.5, rel=0.03)
    assert np.all(u[0::3] == u[1::3]) and np.all(u[0::3] == u[2::3])
    if kind == "prbs":
        assert set(np.unique(u)) == {-0.5, 0.5}


@pytest.mark.parametrize("key, value", [("weight", -1.0), ("objective", "lift"), ("method", "mpc"),
                                        ("window", [700.0, 200.0]), ("t_start", -1.0), ("design", "hinf")])
def test_control_config_errors_name_the_key(key, value):
    with pytest.raises(ValueError, match=f"control.{key}"):
        dataclasses.replace(ControlConfig(method="lqr"), **{key: value}).validate()
    with pytest.raises(ValueError, match="control.excitation.amplitude"):
        ExcitationConfig(amplitude=0.0).validate()


def test_experiment_control_composes_for_both_flows(compose_cfg):
    from dynobs.config import make_plan
    from dynobs.tasks.control import check as check_control

    for overrides, k, window in ((["experiment=control"], 50, [200.0, 700.0]),
                                 (["experiment=control", "solver=ginzburg_landau"], 12, None),
                                 (["experiment=control", "control=lqr_cp"], 50, [200.0, 700.0])):
        cfg = OmegaConf.to_object(compose_cfg(overrides))
        assert cfg.task == "control" and cfg.control.method == "lqr" and cfg.pod.k == k
        assert cfg.control.window == window
        check_control(cfg, make_plan(cfg))
    cfg = OmegaConf.to_object(compose_cfg(["experiment=control", "control.window=[100,700]"]))
    with pytest.raises(ValueError, match="control.window"):
        check_control(cfg, make_plan(cfg))
    cfg = OmegaConf.to_object(compose_cfg(["experiment=control", "control=none"]))
    with pytest.raises(ValueError, match="control.method=lqr"):
        check_control(cfg, make_plan(cfg))


# ---- the boundary layer: the actuator through the fast path ------------------------------------------


@pytest.mark.filterwarnings("ignore:impulse response not decayed")  # tiny grid, short stored response
def test_blasius_actuator_fast_path_equals_direct_stepping(tmp_path):
    """Tiny grid, 200 time units: the learning-run path (w and u convolved with their impulse
    responses) against Crank-Nicolson stepping with both forces, and the fast closed loop
    against ``simulate_closed_loop``; no truncation (the run is as long as the stored response)."""
    from dynobs.solver import blasius as bl

    n_time = 40
    cfg = bl.Config(grid="tiny", impulse_time=n_time * 5.0, impulse_cache=str(tmp_path / "ir"))
    u = excitation_signal(ExcitationConfig(amplitude=0.5), n_time, np.random.default_rng(3))
    for method in ("impulse", "direct"):
        bl.simulate(dataclasses.replace(cfg, method=method), n_time=n_time, rng=np.random.default_rng(7),
                    path=tmp_path / method, progress=False, u=u)
    a, d = load_dataset(tmp_path / "impulse"), load_dataset(tmp_path / "direct")
    np.testing.assert_array_equal(a.sensors["u"], u)
    for x, y in ((a.s, d.s), (a.sensors["cp"], d.sensors["cp"])):
        np.testing.assert_allclose(x, y, atol=1e-9 * np.abs(y).max())
    np.testing.assert_allclose(a.snapshot_data, d.snapshot_data, atol=1e-6 * np.abs(d.snapshot_data).max())
    # the closed loop on the open-loop run and the actuator's response, against direct stepping
    bl.simulate(cfg, n_time=n_time, rng=np.random.default_rng(7), path=tmp_path / "open", progress=False)
    test = load_dataset(tmp_path / "open")
    ir = bl.actuator_response(cfg, progress=False)
    ctrl = small_controller(gain=1.0)
    ctrl = dataclasses.replace(ctrl, L=ctrl.L / np.abs(test.s).max())  # u of the order of the excitation
    fast = close_loop(ctrl, test.s, ir.signals["s"], 5)
    cp_fast = add_response(test.sensors["cp"], ir.signals["cp"], fast.u)
    direct = bl.simulate_closed_loop(cfg, ObserverController(ctrl, 5), n_time=n_time,
                                     rng=np.random.default_rng(7), progress=False)
    assert np.abs(cp_fast - test.sensors["cp"]).max() > 0.01 * np.abs(test.sensors["cp"]).max()
    for a_, b_ in ((fast.u, direct["u"]), (fast.s, direct["s"]), (cp_fast, direct["cp"])):
        assert np.abs(a_ - b_).max() < 1e-9 * np.abs(b_).max()


# ---- the task end to end on the Ginzburg–Landau flow -------------------------------------------------

GL_FAST = ["solver.n_points=100"]  # the 196-state system: its Riccati equations in seconds


@pytest.fixture(scope="module")
def gl_control_runs(tmp_path_factory):
    """experiment=control on GL, both objectives, through the app (artefacts, results table)."""
    from tests.conftest import compose

    from dynobs.run import execute

    root = tmp_path_factory.mktemp("control")
    out = {}
    for objective in ("energy", "cp"):
        overrides = ["experiment=control", "solver=ginzburg_landau", f"control=lqr_{objective}", *GL_FAST,
                     f"data.cache_dir={root / 'cache'}", f"tracking.results_table={root / 'results'}"]
        run_dir = root / objective
        out[objective] = (execute(compose(overrides), run_dir, overrides), run_dir)
    return root, out


def test_identified_lqg_is_within_two_points_of_the_true_system_lqg(gl_control_runs):
    """The observer identified from (s, u) data, with its LQR, against the LQG of the full
    discretised GL (Kalman predictor + LQR of the full state): same sensor, actuator, weights."""
    _, runs = gl_control_runs
    for objective, key in (("energy", "energy_reduction"), ("cp", "cp_rms_reduction")):
        m = runs[objective][0]
        assert m["status"] == "ok"
        print(objective, m[key], m[f"ref_{key}"])
        assert m[f"ref_{key}"] > 80.0  # control works at all
        assert abs(m[f"ref_{key}"] - m[key]) <= 2.0, (objective, m[key], m[f"ref_{key}"])
        assert m["rho_closed_loop"] < 1.0 and m["ref_rho_closed_loop"] < 1.0
        assert m["dare_residual"] < 1e-10
        assert m["fit_energy_both"] > 90.0  # the model (6.1) predicts the flow driven by both inputs
        assert 0.05 < m["excitation_energy_ratio"] < 20.0  # both inputs matter in the learning data


@pytest.mark.filterwarnings("ignore:ident.n_snap=2000 is too short")  # two inputs on the 100-point GL
def test_feedforward_design_on_the_markov_model_is_stable_and_near_the_true_lqg(tmp_path):
    """(6.1) identified by the Markov method, the LQR on (A~_s, B~_u): the controller's own loop
    A~_s + B~_u K is the design's, stable by construction, and with the actuator downstream of
    the sensor it is the closed loop; the reductions are within a point of the true system's LQG."""
    from tests.conftest import compose

    from dynobs.config import make_plan
    from dynobs.tasks import control as T_ctrl

    cfg = OmegaConf.to_object(compose(["experiment=control", "solver=ginzburg_landau", "ident=markov",
                                       "control.design=feedforward", *GL_FAST, f"data.cache_dir={tmp_path}"]))
    m = T_ctrl.run(cfg, make_plan(cfg)).metrics
    print({k: m[k] for k in ("energy_reduction", "ref_energy_reduction", "rho_design", "rho_closed_loop")})
    assert m["design"] == "feedforward" and m["rho_design"] == pytest.approx(m["rho_feedforward"], rel=1e-12)
    assert m["rho_design"] < 1.0 and m["rho_closed_loop"] < 1.0
    assert abs(m["ref_energy_reduction"] - m["energy_reduction"]) <= 1.0
    assert m["fit_energy_both"] > 95.0


def test_control_run_writes_figure_16_recording_report_and_a_row(gl_control_runs):
    import pandas as pd

    from dynobs.tracking.readback import read_recording

    root, runs = gl_control_runs
    metrics, run_dir = runs["energy"]
    for fig in ("fig16_control", "fig16_fields"):
        assert (run_dir / f"{fig}.png").stat().st_size > 1000
    rows = read_recording(run_dir / "run.rrd")
    n = int(round(1100 / 0.5)) + 1
    for e in ("control/energy/open", "control/energy/closed", "control/energy/reference", "control/u/closed",
              "control/s/closed",
              "control/cp/open", "control/cp/closed"):
        assert rows[e] == n, e
    assert rows["control/fields/open"] == rows["control/fields/closed"] == 2
    assert "mean window energy reduction" in (run_dir / "report.md").read_text()
    table = pd.read_parquet(root / "results.parquet")
    assert set(table["task"]) == {"control"} and set(table["solver"]) == {"ginzburg_landau"}
    assert set(table["control.objective"]) == {"energy", "cp"}
    got = table.set_index("control.objective").loc["energy", "energy_reduction"]
    assert np.isclose(got, metrics["energy_reduction"])


# ---- slow: the boundary layer (quick grid) ----------------------------------------------------------


@pytest.mark.slow
def test_quick_grid_fast_closed_loop_equals_direct_stepping_over_2000_time_units(compose_cfg):
    """experiment=control on the quick grid: the identified controller's closed loop on
    impulse-response convolutions against ``simulate_closed_loop`` (Crank-Nicolson with the
    controller in the loop) over 2,000 time units: same u, s, c_p to 1e-6 relative.

    Uses the project's dataset cache (``outputs/cache``), so that the quick grid's impulse
    responses and runs are computed once (~15 min the first time on 2 cores, then ~4 min).
    """
    from pathlib import Path

    from dynobs.config import make_plan
    from dynobs.tasks.control import run as run_control_task
    from dynobs.solver import blasius as bl

    cache = Path(__file__).resolve().parents[1] / "outputs" / "cache"
    cfg = OmegaConf.to_object(compose_cfg(["experiment=control", "solver.grid=quick", "progress=false",
                                           f"data.cache_dir={cache}"]))
    plan = make_plan(cfg)
    res = run_control_task(cfg, plan)
    assert res.metrics["rho_closed_loop"] < 1.0
    ctrl = Controller(res.cmodel.A_s, res.cmodel.L, res.cmodel.B_u, res.lqr.K)
    n = int(round(2000.0 / plan.dt)) + 1
    direct = bl.simulate_closed_loop(cfg.solver, ObserverController(ctrl, res.n0), n_time=n,
                                     rng=np.random.default_rng(cfg.data.seed_test), progress=False)
    assert np.abs(direct["u"]).max() > 0.1 * np.abs(res.closed.u).max() > 0
    for name, fast, ref in (("u", res.closed.u, direct["u"]), ("s", res.closed.s, direct["s"]),
                            ("cp", res.closed.cp, direct["cp"])):
        err = np.abs(fast[:n] - ref).max() / np.abs(ref).max()
        print(f"{name}: max relative difference {err:.2e}")
        assert err < 1e-6, (name, err)
