"""The Wiener oracle against closed forms and the Kalman filter of the true system; the
identified observer against both; sensor noise; a diverged observer is reported as such."""

import dataclasses
import shutil

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

from dynobs import stages as P
from dynobs.tasks import observer as T_obs
from dynobs.config import make_plan
from dynobs.kalman import kalman_predictor, run_kalman_predictor
from dynobs.oracle import wiener_predictor, wiener_predictor_sensors
from dynobs.pod import project
from dynobs.solver import ginzburg_landau as gl
from dynobs.validation import energy, fit_percent


def test_wiener_predictor_of_a_moving_average_is_the_closed_form():
    """s(n) = a w(n-1) + w(n-2), |a| < 1 (not minimum phase): the innovations model is
    M = 1 + a z^-1 with sigma^2 = 1, and the one-step predictor of s is 1 - 1/M."""
    a = 0.6
    h_s = np.array([0.0, a, 1.0])
    wp = wiener_predictor(h_s, h_s[None, :], floor=1e-14)
    assert wp.innovation_variance == pytest.approx(1.0, rel=1e-9)
    assert wp.sensor_variance == pytest.approx(1 + a**2, rel=1e-9)
    j = np.arange(1, 40)
    np.testing.assert_allclose(wp.taps[0, 1:40], -((-a) ** j), atol=1e-9)
    assert wp.taps[0, 0] == 0.0


@pytest.mark.parametrize("sensor_noise", [0.02])
def test_wiener_predictor_is_the_steady_state_kalman_predictor_on_gl(sensor_noise):
    cfg = dataclasses.replace(gl.Config(), sensor_noise=sensor_noise)
    sysd = gl.true_system(cfg)
    resp = gl.noise_response(cfg)
    assert sysd.G == pytest.approx(sensor_noise * resp.sensor_variance)
    L = kalman_predictor(sysd.A, sysd.B_w, sysd.C_s, sysd.W, sysd.G)
    out = sysd.C_sensors["cp"]  # an output: the downstream sensor
    h_out = np.einsum("s,wjs->wj", out[0], _state_response(sysd, resp.s.shape[1] - 1))  # (n_w, K+1)
    wp = wiener_predictor(resp.s, h_out[None], W=resp.W, G=sysd.G)
    A_s = sysd.A - L @ sysd.C_s  # Kalman predictor: taps out (A - L C)^(j-1) L
    taps, v = [0.0], L.copy()
    for _ in range(400):
        taps.append((out @ v).item())
        v = A_s @ v
    np.testing.assert_allclose(wp.taps[0, :401], taps, atol=1e-7 * np.abs(taps).max())


def _state_response(sysd, n):
    """x(j) = A^(j-1) B_w for each noise input, j = 0..n (x(0) = 0): (n_w, n+1, n_state)."""
    X = np.zeros((n + 1, *sysd.B_w.shape))
    v = sysd.B_w.copy()
    for j in range(1, n + 1):
        X[j] = v
        v = sysd.A @ v
    return np.moveaxis(X, 2, 0)


@pytest.fixture(scope="module")
def gl_cache(tmp_path_factory):
    return tmp_path_factory.mktemp("gl-cache")


def _kalman_fit(cfg, plan, res):
    sysd = gl.true_system(cfg.solver)
    Lk = kalman_predictor(sysd.A, sysd.B_w, sysd.C_s, sysd.W, sysd.G)
    n0 = plan.val_i0
    Xe = run_kalman_predictor(sysd.A, sysd.C_s, Lk, res.test.s[None, n0:])
    Yk = project(res.pod.pod, sysd.M_snap @ Xe)
    a, b = plan.window
    E = energy(res.pod.Y_test)[n0:]
    return fit_percent(E[a - n0 : b - n0], energy(Yk)[a - n0 : b - n0])


@pytest.mark.parametrize("sensor_noise", [0.0, 0.0205])  # 0.0205 var(s): G = 0.01 on GL
def test_identified_observer_matches_the_kalman_filter(compose_cfg, gl_cache, sensor_noise):
    """Where the truth is known: the oracle is the Kalman predictor of the true system, and the
    identified observer is within 1.5 points of it (N_snap = 2000)."""
    cfg = OmegaConf.to_object(compose_cfg(["solver=ginzburg_landau", f"data.cache_dir={gl_cache}",
                                           f"solver.sensor_noise={sensor_noise}", "progress=false"]))
    plan = make_plan(cfg)
    res = T_obs.run(cfg, plan)
    m = res.metrics
    fit_kalman = _kalman_fit(cfg, plan, res)
    print(f"G/var(s) = {sensor_noise}: FIT_E identified {m['fit_energy']:.2f}, oracle "
          f"{m['fit_energy_oracle']:.3f}, Kalman {fit_kalman:.3f}")
    assert m["fit_energy_oracle"] == pytest.approx(fit_kalman, abs=0.02)
    assert m["fit_energy"] >= fit_kalman - 1.5
    assert m["status"] == "ok" and m["rho_A_identified"] < 1.0 and m["rho_A_w"] < 1.0
    assert m["n_poles_stabilized"] == 0
    # white sensor noise is taken out of the fit, whose horizon is then cross-validated (dynobs.ident.noise)
    assert m["noise_modelled"] == (1 if sensor_noise > 0 else 0)
    assert m["horizon_criterion"] == ("cv" if sensor_noise > 0 else cfg.ident.horizon_criterion)


@pytest.mark.parametrize("sensor_noise", [0.205, 2.05, 6.15])
def test_the_oracle_bounds_the_mean_square_fit(compose_cfg, gl_cache, sensor_noise):
    """The Wiener predictor minimises the mean-square error of Y: on FIT_mse no observer from the
    same sensor beats it (on FIT_E, the FIT of the energy, it may: the oracle is a reference there)."""
    cfg = OmegaConf.to_object(compose_cfg(["solver=ginzburg_landau", f"data.cache_dir={gl_cache}",
                                           f"solver.sensor_noise={sensor_noise}", "progress=false"]))
    m = T_obs.run(cfg, make_plan(cfg)).metrics
    print(f"G/var(s) = {sensor_noise}: FIT_mse observer {m['fit_mse']:.3f}, oracle {m['fit_mse_oracle']:.3f}; "
          f"FIT_E {m['fit_energy']:.2f}, {m['fit_energy_oracle']:.2f}")
    assert m["fit_mse"] <= m["fit_mse_oracle"] + 0.02
    assert m["fit_mse_oracle"] < 100.0


def test_sensor_noise_is_added_after_simulation(compose_cfg, gl_cache):
    base = ["solver=ginzburg_landau", f"data.cache_dir={gl_cache}", "progress=false"]
    cfg0 = OmegaConf.to_object(compose_cfg(base))
    cfg1 = OmegaConf.to_object(compose_cfg([*base, "solver.sensor_noise=0.1"]))
    cfg2 = OmegaConf.to_object(compose_cfg([*base, "solver.sensor_noise=0.1", "solver.sensor_noise_seed=5"]))
    assert P.solver_key(cfg0, 1, 100) == P.solver_key(cfg1, 1, 100) == P.solver_key(cfg2, 1, 100)
    plan = make_plan(cfg0)
    learn0, test0 = P.get_datasets(cfg0, plan, gl_cache)
    learn1, test1 = P.get_datasets(cfg1, plan, gl_cache)
    again, _ = P.get_datasets(cfg1, plan, gl_cache)
    other, _ = P.get_datasets(cfg2, plan, gl_cache)
    assert learn1.path == learn0.path  # one dataset on disk for every noise level
    G = 0.1 * gl.noise_response(cfg1.solver).sensor_variance
    for g in (learn1.s - learn0.s, test1.s - test0.s):
        assert np.var(g) == pytest.approx(G, rel=0.06)
    np.testing.assert_array_equal(again.s, learn1.s)  # deterministic
    n = test0.n_time
    assert abs(np.corrcoef((learn1.s - learn0.s)[:n], test1.s - test0.s)[0, 1]) < 0.1  # learn and test independent
    assert abs(np.corrcoef(learn1.s - learn0.s, other.s - learn0.s)[0, 1]) < 0.1  # another seed, other noise
    np.testing.assert_array_equal(learn1.sensors["cp"], learn0.sensors["cp"])  # only s is noisy


def test_a_diverged_observer_is_reported_as_diverged(compose_cfg, gl_cache, tmp_path, monkeypatch):
    from dynobs import ident
    from dynobs.run import execute
    from dynobs.tracking.tables import summarize

    markov = ident.METHODS["markov"]

    def unstable(*args, **kwargs):  # the identified model with its poles pushed out
        m = markov(*args, **kwargs)
        return dataclasses.replace(m, A=1.05 * m.A)

    monkeypatch.setitem(ident.METHODS, "markov", unstable)
    overrides = ["solver=ginzburg_landau", f"data.cache_dir={gl_cache}", "tracking.figures=false",
                 "tracking.rerun=false", f"tracking.results_table={tmp_path / 'results'}", "progress=false"]
    with pytest.warns(RuntimeWarning) as caught:
        metrics = execute(compose_cfg(overrides), tmp_path / "run", overrides)
    assert any("A_s is unstable" in str(w.message) for w in caught)
    assert metrics["status"] == "diverged" and metrics["rho_A_s"] >= 1.0
    table = pd.read_parquet(tmp_path / "results.parquet")
    assert list(table["status"]) == ["diverged"]
    s = summarize(table, ["pod.k"])
    assert s.loc[0, "n_diverged"] == 1 and s.loc[0, "n_ok"] == 0


def test_an_oracle_that_cannot_be_computed_does_not_fail_the_run(compose_cfg, gl_cache, monkeypatch):
    """The oracle is a diagnostic: when the Wiener predictor cannot be formed (e.g. an
    impulse response that has not decayed on an unresolved grid) the run still ends ok,
    with the reason in ``oracle_error`` and no ``fit_energy_oracle``."""
    from dynobs import oracle

    def fails(*args, **kwargs):
        raise ValueError("the Wiener predictor has not decayed within 8192 taps; raise n_fft")

    monkeypatch.setattr(oracle, "wiener_predictor", fails)
    cfg = OmegaConf.to_object(compose_cfg(["solver=ginzburg_landau", f"data.cache_dir={gl_cache}", "progress=false"]))
    shutil.rmtree(gl_cache / "oracle", ignore_errors=True)  # an oracle another test cached is not computed again
    m = T_obs.run(cfg, make_plan(cfg)).metrics
    assert m["status"] == "ok" and np.isfinite(m["fit_energy"])
    assert "fit_energy_oracle" not in m and "has not decayed" in m["oracle_error"]


def test_sensors_wiener_predictor_is_the_scalar_one_for_one_sensor():
    rng = np.random.default_rng(0)
    h_s = np.r_[0.0, 0.8 ** np.arange(1, 40) * np.cos(0.5 * np.arange(1, 40))]
    h_Y = rng.standard_normal((3, 1, 40)) * 0.9 ** np.arange(40)
    wp1 = wiener_predictor(h_s, h_Y[:, 0], G=0.05)
    wpm = wiener_predictor_sensors(h_s[None, None], h_Y, G=0.05, n_taps=200)
    n = min(wp1.taps.shape[1], 150)
    np.testing.assert_allclose(wpm.taps[:, 0, :n], wp1.taps[:, :n], atol=1e-8 * np.abs(wp1.taps).max())


def test_sensors_wiener_predictor_is_the_kalman_predictor_from_two_sensors():
    """x(n+1) = A x + B w, z = C_z x + g (two sensors, independent noise), Y = C_Y x: the Wiener
    predictor from z is the steady-state Kalman predictor, F_j = C_Y (A - L C_z)^(j-1) L."""
    import scipy.linalg as sla

    rng = np.random.default_rng(1)
    A = np.array([[0.9, 0.3, 0.0], [-0.3, 0.9, 0.0], [0.0, 0.2, 0.7]])
    B = rng.standard_normal((3, 2))
    C_z, C_Y = rng.standard_normal((2, 3)), rng.standard_normal((4, 3))
    G = np.array([0.1, 0.3])
    K = 300
    Ak = [np.linalg.matrix_power(A, j) for j in range(K)]
    h_x = np.stack([np.zeros((3, 2))] + [Ak[j - 1] @ B for j in range(1, K + 1)], axis=-1)  # x(n) = sum_j A^(j-1) B w(n-j)
    h_z = np.einsum("ax,xwj->awj", C_z, h_x)
    h_Y = np.einsum("kx,xwj->kwj", C_Y, h_x)
    wp = wiener_predictor_sensors(h_z, h_Y, G=G, n_taps=150)
    P = sla.solve_discrete_are(A.T, C_z.T, B @ B.T, np.diag(G))
    L = A @ P @ C_z.T @ np.linalg.inv(C_z @ P @ C_z.T + np.diag(G))
    F = np.stack([C_Y @ np.linalg.matrix_power(A - L @ C_z, j - 1) @ L for j in range(1, 60)], axis=-1)
    np.testing.assert_allclose(wp.taps[:, :, 1:60], F, atol=1e-8 * np.abs(F).max())
    np.testing.assert_allclose(wp.error_variance, np.diag(C_Y @ P @ C_Y.T), rtol=1e-8)
    z = rng.standard_normal((2, 50))
    Ye = wp.estimate(z)
    assert Ye.shape == (4, 50)
    np.testing.assert_allclose(Ye[:, 5], sum(wp.taps[:, :, j] @ z[:, 5 - j] for j in range(1, 6)), atol=1e-12)


def test_the_oracle_grid_is_costed_before_it_is_formed_and_refused_past_the_limit(compose_cfg, tmp_path) -> None:
    """The oracle's largest array is announced and, past limits.memory_gib, refused in one line naming the
    key: the run reports oracle_error and still ends ok."""
    from omegaconf import OmegaConf

    from dynobs.config import make_plan
    from dynobs.oracle import default_n_fft, grid_bytes

    assert default_n_fft(10) == 2**14 and default_n_fft(5000) == 2**17
    cfg = OmegaConf.to_object(compose_cfg(["solver=ginzburg_landau", "solver.n_points=100", "progress=false",
                                           f"data.cache_dir={tmp_path}", "limits.memory_gib=0.01"]))
    plan = make_plan(cfg)
    learn, test = P.get_datasets(cfg, plan, tmp_path)
    pr = P.get_pod(cfg, plan, learn, test, tmp_path)
    need = grid_bytes(P.noise_response(cfg, tmp_path).s.shape[1], cfg.pod.k, cfg.solver.n_sub) / 2**30
    assert need > 0.01  # the grid of this flow does not fit the limit set here
    with pytest.raises(ValueError, match=r"frequency grid needs .* GiB .*limits.memory_gib=0.01"):
        P.oracle_metrics(cfg, plan, test, pr, tmp_path)


def test_the_predictor_in_blocks_of_outputs_is_the_same_and_its_peak_is_what_grid_bytes_says(monkeypatch) -> None:
    """Taking the outputs in blocks changes no bit of the predictor, and grid_bytes bounds the memory it
    allocates (tracemalloc sees NumPy's buffers)."""
    import tracemalloc

    from dynobs import oracle
    from dynobs.oracle import grid_bytes

    rng = np.random.default_rng(3)
    lags = np.arange(600)
    h_s = np.exp(-((lags - 150) / 40.0) ** 2) * np.cos(0.3 * lags)
    h_Y = np.stack([np.exp(-((lags - 150 - 5 * i) / 45.0) ** 2) * np.cos(0.3 * lags + 0.1 * i) for i in range(24)])
    h_Y += 1e-3 * rng.standard_normal(h_Y.shape) * np.exp(-lags / 100.0)
    whole = wiener_predictor(h_s, h_Y, G=0.01)
    n_fft = oracle.default_n_fft(lags.size)
    monkeypatch.setattr(oracle, "BLOCK_BYTES", 16 * 4 * n_fft * 5)  # blocks of 5 rows: 5 blocks of 24
    assert oracle._rows_per_block(24, 1, n_fft) == 5
    tracemalloc.start()
    blocks = wiener_predictor(h_s, h_Y, G=0.01)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    np.testing.assert_array_equal(blocks.taps, whole.taps)
    assert blocks.innovation_variance == whole.innovation_variance
    assert peak <= grid_bytes(lags.size, 24, 1) + h_Y.nbytes, (peak, grid_bytes(lags.size, 24, 1))


def test_the_oracle_of_a_cached_basis_is_computed_once_and_read_back_bitwise(compose_cfg, tmp_path, monkeypatch) -> None:
    """Jobs that share the flow, the POD basis, the testing run and the window (a sweep over N_snap or the
    section) share the oracle: the second reads it from the cache, bit for bit."""
    from omegaconf import OmegaConf

    from dynobs.config import make_plan

    cfg = OmegaConf.to_object(compose_cfg(["solver=ginzburg_landau", "solver.n_points=100", "progress=false",
                                           f"data.cache_dir={tmp_path}"]))
    plan = make_plan(cfg)
    learn, test = P.get_datasets(cfg, plan, tmp_path)
    pr = P.get_pod(cfg, plan, learn, test, tmp_path)
    first = P.oracle_metrics(cfg, plan, test, pr, tmp_path)
    monkeypatch.setattr(P, "_oracle_metrics", lambda *a: pytest.fail("the oracle was computed again"))
    again = P.oracle_metrics(cfg, plan, test, P.get_pod(cfg, plan, learn, test, tmp_path), tmp_path)
    assert again == first and all(type(again[k]) is type(first[k]) for k in first)
    other = dataclasses.replace(cfg, solver=dataclasses.replace(cfg.solver, sensor_noise=0.01))
    with pytest.raises(pytest.fail.Exception):  # another noise level is another oracle
        P.oracle_metrics(other, make_plan(other), test, pr, tmp_path)
