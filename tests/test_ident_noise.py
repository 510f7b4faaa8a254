"""White sensor noise taken out of the Markov fit (dynobs.ident.noise): the whiteness measure, the
noise estimate, the cross-validated horizon against direct fits, and on Ginzburg-Landau the
mean-square FIT against the fit as measured and the oracle; noise-free runs unchanged bit for bit."""

import numpy as np
import pytest
import scipy.linalg as sla
from omegaconf import OmegaConf

from dynobs import ident
from dynobs.config import make_plan
from dynobs.ident.markov import add_input_noise, cv_horizon, lagged_inputs, markov_parameters
from dynobs.tasks import observer as T_obs


def _ar1(rng, n, a, size=1):
    x = np.zeros((size, n))
    e = rng.standard_normal((size, n))
    for t in range(1, n):
        x[:, t] = a * x[:, t - 1] + e[:, t]
    return x


def test_the_whiteness_measure_is_the_predictable_fraction_of_the_residual():
    """AR(1) with coefficient a: its past predicts a^2 of its variance; white noise ~ lags / N."""
    rng = np.random.default_rng(0)
    assert ident.colour(rng.standard_normal(20000)) < 0.002
    for a in (0.3, 0.9):
        assert ident.colour(_ar1(rng, 20000, a)[0]) == pytest.approx(a**2, abs=0.01)
    # white noise with a small coloured part stays below the threshold, a mostly coloured residual does not
    mixed = rng.standard_normal(2000) + 0.02 * _ar1(rng, 2000, 0.99)[0]  # 2 % of the variance coloured
    assert ident.colour(mixed) < ident.noise.MAX_COLOUR < ident.colour(_ar1(rng, 2000, 0.5)[0])
    with pytest.raises(ValueError, match="more than 80 samples"):
        ident.colour(np.ones(50))


def test_sensor_noise_is_modelled_only_where_the_residual_is_white():
    rng = np.random.default_rng(1)
    N, G = 4000, 0.3
    y = _ar1(rng, N, 0.95, size=6)
    C = rng.standard_normal((2, 6))
    clean = C @ y
    u = clean + np.vstack([np.sqrt(G) * rng.standard_normal(N), _ar1(rng, N, 0.9)[0]])  # white, coloured
    sn = ident.sensor_noise(u, y, C, "auto")
    assert sn.modelled.tolist() == [True, False]
    assert sn.variance[0] == pytest.approx(G, rel=0.06)
    np.testing.assert_array_equal(sn.clean[0], C[0] @ y)
    np.testing.assert_array_equal(sn.clean[1], u[1])  # used as measured
    assert ident.sensor_noise(u, y, C, "white").modelled.tolist() == [True, True]
    assert ident.sensor_noise(u, y, C, "none") is None
    # an input that is not a sensor of the flow (the actuator): a NaN row, used as measured
    C_u = np.vstack([C[0], np.full(6, np.nan)])
    sn = ident.sensor_noise(u, y, C_u, "white")
    assert sn.modelled.tolist() == [True, False] and np.isnan(sn.colour[1])
    # a white input the snapshots do not see at the same instant (an excitation): not a sensor
    w = rng.standard_normal(N)
    sn = ident.sensor_noise(w[None], y, np.linalg.lstsq(y.T, w, rcond=None)[0][None], "auto")
    assert sn.colour[0] < ident.noise.MAX_COLOUR and sn.explained[0] < 1.0 and not sn.modelled[0]
    with pytest.raises(ValueError, match="ident.noise_model='gauss'"):
        ident.sensor_noise(u, y, C, "gauss")
    with pytest.raises(ValueError, match="C_sensors has shape"):
        ident.sensor_noise(u, y, C[:, :5], "auto")


def test_the_noise_model_fit_is_the_noisy_fit_averaged_over_the_noise():
    """E over g of Phi Phi^T is Phi_0 Phi_0^T + M G I and E of Phi Y^T is Phi_0 Y^T: the mean of
    the noisy normal equations over many draws approaches the noise-modelled ones."""
    rng = np.random.default_rng(2)
    N, P, G = 600, 8, 0.5
    s0 = _ar1(rng, N, 0.8)
    y = np.vstack([np.convolve(s0[0], rng.standard_normal(5))[:N] for _ in range(3)])
    M = N - P
    Phi0 = lagged_inputs(s0, P, P)
    A_mean, b_mean, K = 0.0, 0.0, 4000
    for _ in range(K):
        Phi = lagged_inputs(s0 + np.sqrt(G) * rng.standard_normal(N), P, P)
        A_mean = A_mean + Phi @ Phi.T / K
        b_mean = b_mean + Phi @ y[:, P:].T / K
    A = add_input_noise(Phi0 @ Phi0.T, np.array([G]), M)
    assert np.abs(A_mean - A).max() < 0.02 * np.abs(A).max()
    assert np.abs(b_mean - Phi0 @ y[:, P:].T).max() < 0.02 * np.abs(b_mean).max()
    H = markov_parameters(s0, y, P, 0.0, noise_variance=np.array([G])).H
    np.testing.assert_allclose(H, sla.solve(A, Phi0 @ y[:, P:].T, assume_a="pos").T, rtol=1e-9, atol=1e-12)


def test_the_cross_validated_error_of_every_horizon_equals_direct_fits():
    rng = np.random.default_rng(3)
    N, P_max, G, ridge = 500, 12, 0.4, 1e-6
    u0 = _ar1(rng, N, 0.7, size=2)
    u = u0 + np.sqrt(G) * rng.standard_normal((2, N))
    y = np.vstack([np.convolve(u0[0], rng.standard_normal(6))[:N] + np.convolve(u0[1], rng.standard_normal(4))[:N]
                   for _ in range(3)])
    var = np.array([G, 0.0])
    P, err = cv_horizon(u, u0, y, var, 1, P_max, ridge, folds=2)
    Yr = y[:, P_max:]
    Phi0, Phim = lagged_inputs(u0, P_max, P_max), lagged_inputs(u, P_max, P_max)
    parts = np.array_split(np.arange(Yr.shape[1]), 2)
    for p in (1, 5, P_max):
        k = 2 * p  # lag-major: the first p lags of both inputs
        total = 0.0
        for part in parts:
            train = np.setdiff1d(np.arange(Yr.shape[1]), part)
            Gm = add_input_noise(Phi0[:k, train] @ Phi0[:k, train].T, var, train.size)
            Gm = Gm + ridge * np.trace(Gm) / k * np.eye(k)
            H = sla.solve(Gm, Phi0[:k, train] @ Yr[:, train].T, assume_a="pos").T
            total += np.sum((Yr[:, part] - H @ Phim[:k, part]) ** 2)
        assert err[p - 1] == pytest.approx(total / np.sum(Yr**2), rel=1e-8)
    assert P == int(np.argmin(err)) + 1


@pytest.fixture(scope="module")
def gl_cache(tmp_path_factory):
    return tmp_path_factory.mktemp("gl-cache-noise")


def _gl(compose_cfg, gl_cache, *overrides):
    cfg = OmegaConf.to_object(compose_cfg(["solver=ginzburg_landau", f"data.cache_dir={gl_cache}", "progress=false",
                                           *overrides]))
    return T_obs.run(cfg, make_plan(cfg))


def test_noise_free_runs_are_fitted_as_measured_bit_for_bit(compose_cfg, gl_cache):
    auto = _gl(compose_cfg, gl_cache)
    none = _gl(compose_cfg, gl_cache, "ident.noise_model=none")
    assert auto.metrics["noise_modelled"] == 0 and auto.metrics["noise_colour"] > 0.1  # POD truncation: coloured
    assert auto.metrics["fit_energy"] == none.metrics["fit_energy"]
    for a, b in zip((auto.observer.A_s, auto.observer.L, auto.observer.C), (none.observer.A_s, none.observer.L,
                                                                           none.observer.C)):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("sensor_noise", [1.0, 3.0])
def test_the_noise_model_brings_the_mean_square_fit_to_the_oracle(compose_cfg, gl_cache, sensor_noise):
    m = _gl(compose_cfg, gl_cache, f"solver.sensor_noise={sensor_noise}").metrics
    none = _gl(compose_cfg, gl_cache, f"solver.sensor_noise={sensor_noise}", "ident.noise_model=none").metrics
    print(f"G/var(s) = {sensor_noise}: FIT_mse modelled {m['fit_mse']:.3f}, as measured {none['fit_mse']:.3f}, "
          f"oracle {m['fit_mse_oracle']:.3f}")
    assert m["noise_modelled"] == 1 and m["horizon_criterion"] == "cv"
    assert m["sensor_noise_estimated"] == pytest.approx(m["sensor_noise_G"], rel=0.1)
    assert m["fit_mse"] <= m["fit_mse_oracle"] + 0.02
    gap, gap_none = m["fit_mse_oracle"] - m["fit_mse"], none["fit_mse_oracle"] - none["fit_mse"]
    assert gap < 0.8 * gap_none
