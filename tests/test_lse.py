"""Linear stochastic estimation (§5.2 of the paper): exact recoveries, the layouts, and the time-delay
estimator against the Kalman filter of the true Ginzburg–Landau system."""

from __future__ import annotations

import numpy as np
import pytest

from dynobs import lse
from dynobs.kalman import kalman_predictor, run_kalman_predictor
from dynobs.solver import ginzburg_landau as gl


def test_delay_matrix_lags_with_zeros_before_the_record():
    S = np.array([[1.0, 2.0, 3.0, 4.0], [10.0, 20.0, 30.0, 40.0]])
    D = lse.delay_matrix(S, q=2, first_lag=1)
    np.testing.assert_array_equal(D, [[0, 1, 2, 3], [0, 10, 20, 30], [0, 0, 1, 2], [0, 0, 10, 20]])
    np.testing.assert_array_equal(lse.delay_matrix(S, 1), S)


@pytest.mark.parametrize("q, first_lag", [(1, 0), (4, 0), (3, 1)])
def test_fit_recovers_an_exact_finite_impulse_response(q, first_lag):
    rng = np.random.default_rng(0)
    S = rng.standard_normal((2, 500))
    R = rng.standard_normal((5, 2 * q))
    Y = R @ lse.delay_matrix(S, q, first_lag)
    est = lse.fit_lse(S, Y, q, first_lag)
    np.testing.assert_allclose(est.R, R, atol=1e-10)
    assert est.n_parameters == 5 * 2 * q
    np.testing.assert_allclose(est.estimate(S), Y, atol=1e-9)


def test_static_lse_is_the_least_squares_solution_of_5_1():
    rng = np.random.default_rng(1)
    S = rng.standard_normal((3, 200))
    Y = rng.standard_normal((4, 200))
    R = lse.fit_lse(S, Y).R
    np.testing.assert_allclose(R, Y @ np.linalg.pinv(S), atol=1e-12)  # R~ = Y S^+
    # ridge shrinks the estimator and tends to least squares as it vanishes
    assert np.linalg.norm(lse.fit_lse(S, Y, ridge=1.0).R) < np.linalg.norm(R)
    np.testing.assert_allclose(lse.fit_lse(S, Y, ridge=1e-12).R, R, atol=1e-9)


def test_too_many_regressors_and_bad_arguments_are_errors():
    S = np.zeros((10, 100))
    with pytest.raises(ValueError, match="lower q"):
        lse.fit_lse(S, np.zeros((2, 100)), q=10)
    with pytest.raises(ValueError, match="q >= 1"):
        lse.fit_lse(S, np.zeros((2, 100)), q=0)


def test_the_layouts_of_figure_15_are_signals_the_blasius_solver_writes():
    from dynobs.solver import blasius as bl

    names = set(bl.build_system(bl.Config(grid="tiny", impulse_cache="")).sensor_names)
    for layout, (_, signals) in lse.LAYOUTS.items():
        assert set(signals) <= names, layout
    assert len(lse.LAYOUTS["c"][1]) == 17 and len(lse.LAYOUTS["d"][1]) == 10 and len(lse.LAYOUTS["e"][1]) == 10
    with pytest.raises(ValueError, match="compare.x.layout='z'"):
        lse.layout_signals("z", key="compare.x.layout")
    with pytest.raises(ValueError, match="sensors"):
        lse.layout_signals("custom", key="layout")
    with pytest.raises(ValueError, match="no sensor 'lse2_1_2_00'"):
        lse.sensor_matrix(np.zeros(3), {"cp": np.zeros(3)}, ["s", "lse2_1_2_00"])


def test_time_delay_lse_from_s_approaches_the_kalman_filter_of_the_true_system():
    """From s(n-1), ..., s(n-q), the least-squares FIR estimator tends to the Kalman predictor
    (the best linear estimator from the whole past of s) as q grows."""
    cfg = gl.Config(n_points=72)
    true = gl.true_system(cfg)
    rng = np.random.default_rng(4)

    def run(n):  # from rest, as the estimators assume
        w = rng.standard_normal((true.B_w.shape[1], n))
        x = np.zeros((true.A.shape[0], n))
        for i in range(n - 1):
            x[:, i + 1] = true.A @ x[:, i] + true.B_w @ w[:, i]
        return true.C_s @ x, true.M_snap[::8] @ x  # s and a few window points as targets

    (s_l, z_l), (s_t, z_t) = run(6000), run(2500)
    L = kalman_predictor(true.A, true.B_w, true.C_s, true.W, true.G)
    z_kf = true.M_snap[::8] @ run_kalman_predictor(true.A, true.C_s, L, s_t)
    a = 300  # skip the first samples of the testing run

    def mse(z):
        return float(np.mean((z_t[:, a:] - z[:, a:]) ** 2))

    mse_kf = mse(z_kf)
    mse_q = {q: mse(lse.fit_lse(s_l, z_l, q, first_lag=1).estimate(s_t)) for q in (25, 100, 300, 600)}
    print(f"relative MSE: Kalman {mse_kf / np.mean(z_t[:, a:] ** 2):.3g}; "
          + ", ".join(f"q={q}: {m / np.mean(z_t[:, a:] ** 2):.3g}" for q, m in mse_q.items()))
    qs = sorted(mse_q)
    assert all(mse_q[q1] > mse_q[q2] for q1, q2 in zip(qs, qs[1:]))  # more delays, better
    assert mse_q[25] > 10 * mse_kf  # few delays miss most of it
    assert mse_kf * 0.95 < mse_q[600] < 1.2 * mse_kf  # many delays: the Kalman filter
