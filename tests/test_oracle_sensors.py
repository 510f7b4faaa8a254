"""The Wiener oracle from several sensors: the exact conditional mean from the samples an observer
has, the scalar oracle for one sensor, more sensors never worse, a bound on every multi-sensor
observer's mean-square FIT in the comparison, cached per sensor set, and never fatal."""

import dataclasses

import numpy as np
import pytest
from omegaconf import OmegaConf

from dynobs import oracle
from dynobs import stages as P
from dynobs.compare.config import EstimatorConfig
from dynobs.config import make_plan
from dynobs.oracle import wiener_estimate_from_start, wiener_predictor, wiener_predictor_sensors
from dynobs.solver import ginzburg_landau as gl
from dynobs.tasks import compare as T_cmp

from .conftest import compose


@pytest.mark.parametrize("running", [None, 0, 5])
def test_the_estimate_from_the_start_is_the_conditional_mean(running):
    """Against the covariances formed from the explicit map of every noise sample to the sensors and
    the outputs (a flow at rest ``running`` samples before the record, or stationary)."""
    rng = np.random.default_rng(0)
    K1, n_w, m, k, n_time = 30, 2, 2, 3, 25
    decay = 0.85 ** np.arange(K1)
    h_z = rng.standard_normal((m, n_w, K1)) * decay
    h_z[..., 0] = 0.0
    h_Y = rng.standard_normal((k, n_w, K1)) * decay
    W, G = 1.3, np.array([0.05, 0.2])
    z = rng.standard_normal((m, n_time))
    times = np.array([1, 7, 25])
    est = wiener_estimate_from_start(h_z, h_Y, z, times, W=W, G=G, running=running, floor=0.0)
    first = -(10 * K1 if running is None else running)  # the first noise sample (long before: stationary)
    noise_at = np.arange(first, n_time)

    def coefficients(h, t):  # (rows, noise samples x inputs): the output at t on w(i), lag t - i
        lag = t - noise_at
        ok = (lag >= 0) & (lag < K1)
        out = np.zeros((h.shape[0], noise_at.size, n_w))
        out[:, ok, :] = h[:, :, lag[ok]].transpose(0, 2, 1)
        return out.reshape(h.shape[0], -1)

    Hz = np.vstack([coefficients(h_z, t) for t in range(n_time)])  # rows (t, sensor)
    Sigma = W * Hz @ Hz.T + np.diag(np.tile(G, n_time))
    for col, n in enumerate(times):
        q = m * n
        c = W * coefficients(h_Y, n) @ Hz[:q].T
        ref = c @ np.linalg.solve(Sigma[:q, :q], z[:, :n].T.reshape(-1))
        np.testing.assert_allclose(est[:, col], ref, rtol=1e-9, atol=1e-12 * np.abs(est).max())


@pytest.fixture(scope="module")
def gl_setup(tmp_path_factory):
    """The Ginzburg-Landau flow with G / var(s) = 0.205 on s: config, plan, testing run, POD, cache."""
    cache = tmp_path_factory.mktemp("gl-oracle-sensors")
    cfg = OmegaConf.to_object(compose(["solver=ginzburg_landau", f"data.cache_dir={cache}", "progress=false",
                                       "solver.sensor_noise=0.205"]))
    plan = make_plan(cfg)
    learn, test = P.get_datasets(cfg, plan, cache)
    return cfg, plan, test, P.get_pod(cfg, plan, learn, test, cache), cache


def test_the_oracle_of_one_sensor_is_the_scalar_oracle(gl_setup):
    """From s alone, the Wiener-Hopf predictor of several sensors has the taps of the cepstral one, and
    the estimate from the start, once the record covers the predictor, is the scalar predictor's."""
    cfg, plan, test, pr, cache = gl_setup
    resp = P.noise_response(cfg, cache)
    h_Y = P._output_responses(resp, pr)
    G = P.sensor_noise_variances(cfg, resp, ("s",))
    assert G[0] == pytest.approx(P.sensor_noise_variance(cfg, cache))
    scalar = wiener_predictor(resp.s, h_Y, W=resp.W, G=float(G[0]))
    sensors = wiener_predictor_sensors(resp.sensor("s")[None], h_Y, W=resp.W, G=G, n_taps=1500)
    n = min(scalar.taps.shape[1], 1000)
    np.testing.assert_allclose(sensors.taps[:, 0, :n], scalar.taps[:, :n], atol=1e-8 * np.abs(scalar.taps).max())
    z = test.s[None, :]
    last = test.n_time
    est = wiener_estimate_from_start(resp.sensor("s")[None], h_Y, z, [last], W=resp.W, G=G)
    ref = scalar.estimate(np.r_[test.s, 0.0])[:, last]
    np.testing.assert_allclose(est[:, 0], ref, atol=1e-6 * np.abs(ref).max())


def test_more_sensors_never_give_a_worse_oracle(gl_setup):
    """The oracle of a sensor set is at least that of each of its subsets on FIT_mse (and more than the
    noisy s alone when the clean cp joins it)."""
    cfg, plan, test, pr, cache = gl_setup
    fit = {names: P.sensors_oracle_metrics(cfg, plan, test, pr, cache, names)["fit_mse_oracle"]
           for names in (("s",), ("cp",), ("s", "cp"))}
    assert fit[("s", "cp")] >= max(fit[("s",)], fit[("cp",)])
    assert fit[("s", "cp")] > fit[("s",)] + 1.0  # cp is noise-free in the runs: only s carries G


@pytest.mark.parametrize("sensor_noise", [0.205, 2.05])
def test_every_multi_sensor_observer_is_bounded_by_its_own_oracle(compose_cfg, tmp_path_factory, sensor_noise):
    """In the comparison each observer has the oracle of exactly its sensors: on FIT_mse the observer
    from (s, cp) does not beat it; that oracle beats the one of s alone."""
    cache = tmp_path_factory.getbasetemp() / "gl-oracle-compare"
    cfg = OmegaConf.to_object(compose_cfg(["solver=ginzburg_landau", "task=compare", "+estimator=[observer]",
                                           f"solver.sensor_noise={sensor_noise}", f"data.cache_dir={cache}",
                                           "compare.field_at=[500.0]", "progress=false"]))
    cfg.compare.estimators["observer_s_cp"] = EstimatorConfig(kind="observer", layout="custom", sensors=["s", "cp"])
    res = T_cmp.run(cfg, make_plan(cfg))
    rows = {r["estimator"]: r for r in res.table}
    two = rows["observer_s_cp"]
    print(f"G/var(s) = {sensor_noise}: FIT_mse {two['fit_mse']:.4f} against its oracle {two['fit_mse_oracle']:.4f}; "
          f"FIT_E {two['fit_energy']:.2f}, {two['fit_energy_oracle']:.2f}")
    assert two["fit_mse"] <= two["fit_mse_oracle"]
    assert two["fit_mse_oracle"] > rows["observer"]["fit_mse_oracle"]
    m = res.metrics
    assert m["fit_mse_oracle_observer_s_cp"] == two["fit_mse_oracle"] and "seconds_oracle_observer_s_cp" in m


def test_the_oracle_of_a_sensor_set_is_computed_once_and_kept(gl_setup, monkeypatch):
    """The jobs of a sweep over the learning section share it: the second call reads it back, bit for
    bit; another sensor set is another oracle."""
    cfg, plan, test, pr, cache = gl_setup
    first = P.sensors_oracle_metrics(cfg, plan, test, pr, cache, ("s", "cp"))
    monkeypatch.setattr(P, "_sensors_oracle_metrics", lambda *a: pytest.fail("the oracle was computed again"))
    assert P.sensors_oracle_metrics(cfg, plan, test, pr, cache, ("s", "cp")) == first
    with pytest.raises(pytest.fail.Exception):
        P.sensors_oracle_metrics(cfg, plan, test, pr, cache, ("cp", "s"))


def test_an_oracle_that_cannot_be_formed_is_reported_in_the_table(compose_cfg, tmp_path, monkeypatch):
    """Past limits.memory_gib, or when the Gram is not positive definite, the row says why and the run
    goes on."""
    def fails(*args, **kwargs):
        raise np.linalg.LinAlgError("the leading minor of order 3 is not positive")

    cfg = OmegaConf.to_object(compose_cfg(["solver=ginzburg_landau", "solver.n_points=100", "task=compare",
                                           "+estimator=[observer]", f"data.cache_dir={tmp_path}",
                                           "compare.field_at=[500.0]", "progress=false", "limits.memory_gib=0.01"]))
    cfg.compare.estimators["observer_s_cp"] = EstimatorConfig(kind="observer", layout="custom", sensors=["s", "cp"])
    rows = {r["estimator"]: r for r in T_cmp.run(cfg, make_plan(cfg)).table}
    assert "fit_mse_oracle" not in rows["observer_s_cp"] and np.isfinite(rows["observer_s_cp"]["fit_mse"])
    assert "limits.memory_gib=0.01" in rows["observer_s_cp"]["oracle_error"]
    monkeypatch.setattr(oracle, "wiener_estimate_from_start", fails)
    cfg = dataclasses.replace(cfg, limits=dataclasses.replace(cfg.limits, memory_gib=None))
    rows = {r["estimator"]: r for r in T_cmp.run(cfg, make_plan(cfg)).table}
    assert "not positive" in rows["observer_s_cp"]["oracle_error"] and "fit_mse_oracle" not in rows["observer"]


def test_every_source_with_noise_responses_gives_each_of_its_sensors():
    resp = gl.noise_response(gl.Config())
    assert set(resp.sensors) == set(gl.signal_names(gl.Config())) and resp.spinup == 0
    np.testing.assert_array_equal(resp.sensor("s"), resp.s)
    assert resp.sensor("cp").shape == resp.s.shape and np.abs(resp.sensor("cp")).max() > 0
    with pytest.raises(ValueError, match="no sensor 'x12'.*'cp'"):
        resp.sensor("x12")


def test_every_sensor_can_carry_its_own_noise_and_the_oracle_knows_it(gl_setup):
    """data.sensor_noise_on=all: cp gets independent noise of variance sensor_noise var(cp), s keeps its
    own, and the oracle from (s, cp) is formed with both (lower than with a clean cp)."""
    cfg, plan, test, pr, cache = gl_setup
    every = dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, sensor_noise_on="all"))
    clean = dataclasses.replace(cfg, solver=dataclasses.replace(cfg.solver, sensor_noise=0.0))
    _, test0 = P.get_datasets(clean, plan, cache)
    _, test_all = P.get_datasets(every, plan, cache)
    np.testing.assert_array_equal(test_all.s, test.s)  # s: the same noise as with sensor_noise_on=s
    np.testing.assert_array_equal(test.sensors["cp"], test0.sensors["cp"])
    g_cp, g_s = test_all.sensors["cp"] - test0.sensors["cp"], test_all.s - test0.s
    resp = P.noise_response(cfg, cache)
    G = P.sensor_noise_variances(every, resp, ("s", "cp"))
    assert G[1] == pytest.approx(0.205 * resp.W * np.sum(resp.sensor("cp") ** 2))
    assert np.var(g_cp) == pytest.approx(G[1], rel=0.1) and abs(np.corrcoef(g_cp, g_s)[0, 1]) < 0.1
    noisy = P.sensors_oracle_metrics(every, plan, test_all, pr, cache, ("s", "cp"))["fit_mse_oracle"]
    assert noisy < P.sensors_oracle_metrics(cfg, plan, test, pr, cache, ("s", "cp"))["fit_mse_oracle"]


def test_the_oracle_is_the_time_varying_kalman_predictor_of_the_true_system():
    """On a small Ginzburg-Landau flow run from rest, the estimate from the start (at n0, with the flow
    running since 0) is the Kalman predictor of the true sampled system started at n0 from the
    covariance the state has then, P(n0) = sum_{i < n0} A^i Q A^iT, with its time-varying gain."""
    cfg = dataclasses.replace(gl.Config(), n_points=60, sensor_noise=0.1)
    ts, resp = gl.true_system(cfg), gl.noise_response(cfg)
    rows = [3, 10, 17]  # three entries of the snapshot vector as the outputs
    h_Y = np.stack(resp.snapshots)[:, :, rows].transpose(2, 0, 1)  # (k, n_w, K+1)
    rng = np.random.default_rng(4)
    n0, n_time = 40, 240
    x, X = np.zeros(ts.A.shape[0]), np.empty((ts.A.shape[0], n_time))
    for n in range(n_time):
        X[:, n] = x
        x = ts.A @ x + ts.B_w @ rng.standard_normal(ts.B_w.shape[1])
    z = ts.C_s @ X + np.sqrt(ts.G) * rng.standard_normal((1, n_time))
    times = np.arange(1, n_time - n0)
    est = wiener_estimate_from_start(resp.s[None], h_Y, z[:, n0:], times, W=resp.W, G=ts.G, running=n0, floor=0.0)
    Q = ts.W * ts.B_w @ ts.B_w.T
    P_ = np.zeros_like(ts.A)
    for _ in range(n0):
        P_ = ts.A @ P_ @ ts.A.T + Q
    xe, ref = np.zeros(ts.A.shape[0]), []
    for n in range(n0, n_time - 1):  # x_e(n+1) from z(n0..n), the gain of P(n)
        K = ts.A @ P_ @ ts.C_s.T / (ts.C_s @ P_ @ ts.C_s.T + ts.G)
        xe = ts.A @ xe + K[:, 0] * (z[0, n] - ts.C_s[0] @ xe)
        P_ = ts.A @ P_ @ ts.A.T + Q - K @ (ts.C_s @ P_ @ ts.A.T)
        ref.append(ts.M_snap[rows] @ xe)
    ref = np.array(ref).T
    np.testing.assert_allclose(est, ref, atol=1e-9 * np.abs(ref).max())
