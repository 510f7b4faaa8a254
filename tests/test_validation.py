"""Validation on the testing run (§4.5-4.6): energy, FIT (4.9), transient length, Fig. 11."""

import numpy as np
import pytest

from dynobs.pod import compute_pod, project, reconstruct
from dynobs.validation import (ValidationConfig, energy, fit_percent, sensor_error_curve, transient_length,
                               validate_estimate)


def test_fit_of_a_perfect_and_of_a_mean_estimate():
    """Eq. (4.9): 100 for the truth, 0 for its mean, 100 (1 - |e| / |x - mean x|) in general."""
    t = np.linspace(0, 50, 1001)
    x = np.sin(t) + 0.3 * np.cos(3.1 * t) + 2.0
    assert fit_percent(x, x) == 100.0
    assert fit_percent(x, np.full_like(x, x.mean())) == pytest.approx(0.0, abs=1e-12)
    e = 0.05 * np.cos(7 * t)
    assert fit_percent(x, x + e) == pytest.approx(100 * (1 - np.linalg.norm(e) / np.linalg.norm(x - x.mean())))


def test_energy_is_the_inner_product_in_a_w_orthonormal_basis():
    """E = Y^T Y = <V', V'> for V' reconstructed from W-orthonormal POD modes (§4.5)."""
    rng = np.random.default_rng(0)
    w = rng.uniform(0.5, 2.0, 40)
    X = rng.standard_normal((40, 12))
    pod = compute_pod(X, w, 6)
    Y = project(pod, X)
    V = reconstruct(pod, Y)
    np.testing.assert_allclose(energy(Y), np.einsum("i,it,it->t", w, V, V), rtol=1e-12)


@pytest.mark.parametrize("T", [100.0, 300.0])
def test_transient_length_on_a_constructed_signal(T):
    """An estimate that is zero until t0 + T and exact afterwards: the local relative error
    falls through 0.1 at t0 + T + 0.4 w (w the averaging window)."""
    dt, t0, w = 1.0, 200.0, 50.0
    t = np.arange(t0, 2000.0, dt)
    E = 1.0 + 0.5 * np.sin(2 * np.pi * t / 400.0) ** 2 + 0.0 * t
    E_est = np.where(t >= t0 + T, E, 0.0)
    got = transient_length(t, E, E_est, t0, w)
    assert abs(got - (T + 0.4 * w)) <= 3 * dt + 0.1 * w


def test_no_transient_for_an_exact_estimate():
    t = np.arange(0.0, 500.0)
    E = 1.0 + np.sin(t / 20.0) ** 2
    assert transient_length(t, E, E, 0.0, 25.0) == 0.0


def test_validate_estimate_of_the_truth_gives_perfect_fits():
    rng = np.random.default_rng(1)
    Y = rng.standard_normal((12, 400)).cumsum(axis=1) * 0.1
    C_p = rng.standard_normal((1, 12))
    cp = (C_p @ Y)[0]
    t = np.arange(400) * 0.5
    Y_est = Y.copy()
    Y_est[:, :50] = np.nan
    v = validate_estimate(t, Y, Y_est, cp, C_p, 50, (100, 400), 10.0)
    for key in ("fit_energy", "fit_y1", "fit_y10", "fit_cp"):
        assert v.metrics[key] == pytest.approx(100.0)
    assert v.metrics["t_trans"] == 0.0


def test_sensor_error_curve_falls_once_the_modes_hold_the_sensor():
    """Fig. 11: s depends on modes 1..5 only; with j >= 5 modes the error vanishes."""
    rng = np.random.default_rng(2)
    Y = rng.standard_normal((10, 500))
    c = np.zeros(10)
    c[:5] = rng.standard_normal(5)
    s = c @ Y
    se = sensor_error_curve(s, Y, c[None, :])
    assert np.all(se.lstsq[se.modes >= 5] < 1e-12)
    assert np.all(se.lstsq[se.modes < 5] > 1e-3)
    np.testing.assert_allclose(se.exact[se.modes >= 5], 0.0, atol=1e-12)
    assert se.drop_modes <= 5


@pytest.mark.parametrize("change, key", [
    ({"window": [100.0, 50.0]}, "validation.window"),
    ({"window": [float("nan"), 500.0]}, "validation.window"),
    ({"t_start": -1.0}, "validation.t_start"),
    ({"fields_at": [1e9]}, "validation.fields_at"),
    ({"transient_window": 0.0}, "validation.transient_window"),
])
def test_config_names_the_bad_key(change, key):
    with pytest.raises(ValueError, match=key):
        ValidationConfig(**{**dict(t_start=10.0, window=[20.0, 90.0], fields_at=[50.0]), **change}).validate(100.0)
