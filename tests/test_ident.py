"""Identification: Markov parameters, stable realization, the flow-model correction, the past
horizon, and the subspace method (exact recovery, consistency, stabilisation)."""

import warnings

import numpy as np
import pytest
from scipy.linalg import block_diag

from dynobs import ident
from dynobs.ident import (IdentConfig, block_hankel, fpe_horizon, hankel_gram, identify_markov,
                          identify_subspace, lagged, lagged_gram, markov_parameters, stabilize_flow,
                          stabilize_poles, stable_realization)
from dynobs.ident.realize import condition_output


def simulate(A, B, C, D, u, x0=None, w=None, v=None):
    n = A.shape[0]
    N = u.shape[1]
    x = np.zeros(n) if x0 is None else x0.copy()
    y = np.empty((C.shape[0], N))
    for t in range(N):
        y[:, t] = C @ x + D @ u[:, t] + (0 if v is None else v[:, t])
        x = A @ x + B @ u[:, t] + (0 if w is None else w[:, t])
    return y


def markov(A, B, C, D, n):
    out, v = [D], B
    for _ in range(n - 1):
        out.append(C @ v)
        v = A @ v
    return np.stack(out)


def sorted_eigs(A):
    lam = np.linalg.eigvals(A)
    return lam[np.lexsort((lam.imag, lam.real))]


def rho(A):
    return float(np.abs(np.linalg.eigvals(A)).max())


SISO3 = dict(
    A=np.array([[0.9, 0.2, 0.0], [-0.2, 0.9, 0.0], [0.0, 0.0, 0.5]]),
    B=np.array([[1.0], [0.5], [-1.0]]),
    C=np.array([[1.0, 0.0, 1.0]]),
    D=np.array([[0.3]]),
)


def random_system(n, n_u, n_y, seed, r_lo=0.3, r_hi=0.95):
    rng = np.random.default_rng(seed)
    # real block-diagonal modal form with poles in r_lo < |z| < r_hi, then a random basis
    blocks = []
    while sum(b.shape[0] for b in blocks) < n:
        r, th = rng.uniform(r_lo, r_hi), rng.uniform(0.1, 3.0)
        if n - sum(b.shape[0] for b in blocks) >= 2:
            blocks.append(r * np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]))
        else:
            blocks.append(np.array([[r]]))
    T = rng.standard_normal((n, n))
    A = T @ block_diag(*blocks) @ np.linalg.inv(T)
    return A, rng.standard_normal((n, n_u)), rng.standard_normal((n_y, n)), np.zeros((n_y, n_u))


# ---- markov: least squares, realization, flow correction, horizon -------------------------------------


def test_lagged_regressors_and_their_gram():
    s = np.random.default_rng(0).standard_normal(300)
    for P, n0 in ((1, 1), (5, 5), (7, 20), (40, 100)):
        Phi = np.ascontiguousarray(lagged(s, P, n0))
        assert Phi.shape == (P, 300 - n0)
        assert Phi[0, 0] == s[n0 - 1] and Phi[P - 1, 0] == s[n0 - P] and Phi[0, -1] == s[298]
        np.testing.assert_allclose(lagged_gram(s, P, n0), Phi @ Phi.T, rtol=0, atol=1e-12 * np.abs(Phi @ Phi.T).max())


def test_hankel_gram_is_that_of_the_zero_padded_hankel():
    rng = np.random.default_rng(1)
    H = rng.standard_normal((3, 6))
    P = H.shape[1]
    Hfull = np.zeros((3 * P, P))  # block (i, a) = h_{i+a+1}, zero beyond P
    for i in range(P):
        for a in range(P - i):
            Hfull[3 * i : 3 * i + 3, a] = H[:, i + a]
    Q = hankel_gram(H)
    np.testing.assert_allclose(Q[:P, :P], Hfull.T @ Hfull, atol=1e-12)
    S = np.eye(3 * P, k=3)  # block shift up: (S O) drops the first block row
    np.testing.assert_allclose(Q[:P, 1:], Hfull.T @ S @ Hfull, atol=1e-12)


def test_markov_parameters_are_recovered_exactly_from_noiseless_data():
    A, B, C, D = random_system(6, 1, 4, seed=2, r_hi=0.5)  # |lambda| <= 0.5: h_j ~ 0.5^j, negligible after 60
    u = np.random.default_rng(3).standard_normal((1, 1500))
    y = simulate(A, B, C, D, u)
    fit = markov_parameters(u, y, 60, ridge=0.0)
    h = markov(A, B, C, D, 61)[1:, :, 0].T  # (n_y, 60): h_1..h_60
    np.testing.assert_allclose(fit.H, h, atol=1e-9 * np.abs(h).max())


def test_realization_recovers_poles_and_markov_parameters():
    A, B, C, D = random_system(6, 1, 4, seed=2, r_hi=0.5)
    u = np.random.default_rng(3).standard_normal((1, 1500))
    y = simulate(A, B, C, D, u)
    m = identify_markov(u, y, 6, past_horizon=60, ridge=0.0)
    np.testing.assert_allclose(sorted_eigs(m.A), sorted_eigs(A), atol=1e-7)
    np.testing.assert_allclose(m.markov(30)[1:], markov(A, B, C, D, 30)[1:], atol=1e-8 * np.abs(C @ B).max())
    assert m.rho_raw == pytest.approx(rho(A)) and m.n_stabilized == 0


@pytest.mark.parametrize("seed", range(6))
def test_realization_is_stable_for_any_data(seed):
    """rho(A) < 1 for any Markov parameters, weighting and order (the zero-padded shift)."""
    rng = np.random.default_rng(seed)
    P, n_y = int(rng.integers(5, 40)), int(rng.integers(1, 6))
    H = rng.standard_normal((n_y, P)) * np.exp(rng.uniform(-1, 3, P))  # growing as well as decaying
    W = np.tril(rng.standard_normal((P, P))) + 3 * np.eye(P)
    for n in (1, P // 2, P):
        try:
            r = stable_realization(H, n, W)
        except ValueError as exc:  # full order may exceed the numerical rank: said so, never unstable
            assert n == P and "exceeds the rank" in str(exc)
            continue
        assert rho(r.A) < 1.0
        assert np.all(np.diff(r.hankel_singular_values) <= 0)


def test_realization_of_an_exact_fir_is_exact_at_full_order():
    rng = np.random.default_rng(4)
    H = rng.standard_normal((2, 8))
    r = stable_realization(H, 8)
    m = [r.C @ np.linalg.matrix_power(r.A, j) @ r.B for j in range(12)]
    np.testing.assert_allclose(np.hstack(m), np.hstack([H, np.zeros((2, 4))]), atol=1e-10)


def test_flow_correction_stabilises_along_c_tilde_only():
    A, B, C, _ = random_system(8, 1, 8, seed=5, r_hi=0.9)
    C_w = np.random.default_rng(6).standard_normal((1, 8)) * 5.0
    assert rho(A + B @ C_w @ C) > 1.0  # the flow model of this observer is unstable
    fc = stabilize_flow(A, B, C, C_w, 0.99)
    assert fc.rho_before > 1.0 and fc.n_mirrored > 0
    assert rho(A + B @ C_w @ fc.C) <= 0.99 + 1e-9 and fc.rho_after <= 0.99 + 1e-9
    dC = fc.C - C  # rank one, along C~^T: the estimate moves only where C~ sees it
    np.testing.assert_allclose(dC, C_w.T @ (C_w @ dC) / np.sum(C_w**2), atol=1e-12 * np.abs(dC).max())
    # the stable poles of A + B C~ C are kept, the unstable ones mirrored: lambda -> r^2 / conj(lambda)
    lam0 = np.linalg.eigvals(A + B @ C_w @ C)
    lam1 = np.linalg.eigvals(A + B @ C_w @ fc.C)
    expect = np.where(np.abs(lam0) > 0.99, 0.99**2 / np.conj(lam0), lam0)
    np.testing.assert_allclose(np.sort_complex(lam1), np.sort_complex(expect), atol=1e-8)
    same = stabilize_flow(A, B, fc.C, C_w, 0.99)  # nothing to do the second time
    assert same.n_mirrored == 0 and same.C is fc.C


def test_condition_output_floors_only_weak_directions():
    rng = np.random.default_rng(7)
    U, _ = np.linalg.qr(rng.standard_normal((5, 5)))
    V, _ = np.linalg.qr(rng.standard_normal((5, 5)))
    scale = np.array([1.0, 0.1, 1e-2, 1e-3, 1e-4])
    C = scale[:, None] * (U * np.array([1.0, 0.5, 0.1, 1e-9, 1e-12])) @ V.T
    C2, n = condition_output(C, scale, max_cond=1e6)
    assert n == 2 and np.linalg.cond(C2 / scale[:, None]) == pytest.approx(1e6, rel=1e-6)
    C3, n3 = condition_output(C2, scale, max_cond=1e6)
    assert n3 == 0 and C3 is C2


def test_fpe_finds_a_convective_delay():
    """y(n) = h s(n - D) + noise: the nested FIR fits stop improving at P = D."""
    rng = np.random.default_rng(8)
    N, D = 3000, 37
    s = np.convolve(rng.standard_normal(N + 50), np.ones(4) / 2, "same")[:N]  # a coloured input
    y = np.zeros((3, N))
    y[:, D:] = np.array([[1.0], [-0.5], [0.2]]) * s[None, : N - D]
    y += 1e-2 * rng.standard_normal(y.shape)
    P, fpe = fpe_horizon(s[None], y, 1, 200, ridge=1e-8)
    assert D <= P <= D + 3
    assert fpe[D - 2] > 10 * fpe[P - 1]  # one lag short of the delay explains little


def test_identify_dispatches_and_reports():
    A, B, C, D = random_system(4, 1, 4, seed=9, r_hi=0.6)
    rng = np.random.default_rng(10)
    u = rng.standard_normal((1, 1200))
    y = simulate(A, B, C, D, u) + 1e-3 * rng.standard_normal((4, 1200))
    m = ident.identify(u, y, 4, IdentConfig(), C_w=np.ones((1, 4)))
    assert m.horizon_criterion == IdentConfig().horizon_criterion and 8 <= m.past_horizon <= 400
    assert {"rho_A_w_uncorrected", "n_flow_poles_mirrored", "max_rho_w", f"{m.horizon_criterion}_relative"} <= set(m.info)
    assert m.info["max_rho_w"] == pytest.approx(np.exp(-1 / 1200))
    assert rho(m.A + m.B @ np.ones((1, 4)) @ m.C) <= m.info["max_rho_w"] + 1e-9
    m2 = ident.identify(u, y, 4, IdentConfig(method="subspace", past_horizon=10, stabilize="reflect"))
    np.testing.assert_allclose(sorted_eigs(m2.A), sorted_eigs(A), atol=0.05)
    with pytest.raises(ValueError, match="ident.method='magic'"):
        ident.identify(u, y, 4, IdentConfig(method="magic"))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(method="x"), "ident.method='x'"),
        (dict(ridge=-1.0), "ident.ridge=-1.0"),
        (dict(max_rho_w=1.0), "ident.max_rho_w=1.0"),
        (dict(max_past_horizon=5000), "ident.max_past_horizon=5000"),
        (dict(stabilize="maybe"), "ident.stabilize='maybe'"),
    ],
)
def test_config_errors_name_the_key(kwargs, match):
    with pytest.raises(ValueError, match=match):
        IdentConfig(**kwargs).validate()


def test_markov_errors_name_the_key():
    u = np.random.default_rng(0).standard_normal((1, 60))
    y = np.vstack([u, u])
    with pytest.raises(ValueError, match="ident.n_snap=60 is too short"):
        identify_markov(u, y, 30)
    with pytest.raises(ValueError, match=r"ident.past_horizon=3 must lie in \[ceil\(order / n_inputs\) = 4"):
        identify_markov(u, np.vstack([y, y]), 4, past_horizon=3)
    with pytest.raises(ValueError, match="ident.regularization='tc' takes one input"):
        identify_markov(np.vstack([u, u]), y, 2, regularization="tc")


# ---- subspace (the paper's route) ---------------------------------------------------------------------


@pytest.mark.parametrize("instruments", ["past_inputs", "past_inputs_outputs"])
def test_subspace_exact_recovery_siso3(instruments):
    rng = np.random.default_rng(0)
    u = rng.standard_normal((1, 800))
    S = SISO3
    y = simulate(S["A"], S["B"], S["C"], S["D"], u, x0=np.array([1.0, -2.0, 0.5]))
    m = identify_subspace(u, y, 3, past_horizon=6, future_horizon=6, instruments=instruments, feedthrough=True)
    np.testing.assert_allclose(sorted_eigs(m.A), sorted_eigs(S["A"]), atol=1e-8)
    np.testing.assert_allclose(m.markov(30), markov(S["A"], S["B"], S["C"], S["D"], 30), atol=1e-8)
    # the initial state is recovered too: the simulated output matches exactly
    y_sim = simulate(m.A, m.B, m.C, m.D, u, x0=m.x0)
    np.testing.assert_allclose(y_sim, y, atol=1e-7 * np.abs(y).max())


def test_subspace_exact_recovery_20_states_5_outputs():
    A, B, C, D = random_system(20, 1, 5, seed=3)
    u = np.random.default_rng(1).standard_normal((1, 2000))
    y = simulate(A, B, C, D, u)
    m = identify_subspace(u, y, 20, past_horizon=30, future_horizon=8)
    np.testing.assert_allclose(sorted_eigs(m.A), sorted_eigs(A), atol=1e-8)
    scale = np.abs(markov(A, B, C, D, 40)).max()
    np.testing.assert_allclose(m.markov(40), markov(A, B, C, D, 40), atol=1e-8 * scale)
    np.testing.assert_array_equal(m.D, 0.0)


def test_subspace_consistent_with_process_and_measurement_noise():
    """Errors shrink as the record grows (consistency), for exogenous u with noise."""
    S = SISO3
    errs = []
    for N in (2000, 32000):
        rng = np.random.default_rng(5)
        u = rng.standard_normal((1, N))
        w = 0.1 * rng.standard_normal((3, N))
        v = 0.1 * rng.standard_normal((1, N))
        y = simulate(S["A"], S["B"], S["C"], S["D"], u, w=w, v=v)
        m = identify_subspace(u, y, 3, past_horizon=10, future_horizon=10, feedthrough=True)
        errs.append((np.abs(sorted_eigs(m.A) - sorted_eigs(S["A"])).max(),
                     np.abs(m.markov(20) - markov(S["A"], S["B"], S["C"], S["D"], 20)).max()))
    (e_eig1, e_mk1), (e_eig2, e_mk2) = errs
    assert e_eig2 < 0.02 and e_mk2 < 0.02
    assert e_eig2 < e_eig1 and e_mk2 < e_mk1


def test_block_hankel_layout():
    x = np.arange(20.0).reshape(2, 10)
    H = block_hankel(x, 1, 3, 4)
    assert H.shape == (6, 4)
    np.testing.assert_array_equal(H[0], x[0, 1:5])
    np.testing.assert_array_equal(H[1], x[1, 1:5])
    np.testing.assert_array_equal(H[4], x[0, 3:7])


@pytest.mark.parametrize("how", ["reflect", "clip"])
def test_stabilize_poles(how):
    A = np.array([[1.2, 0.3], [-0.3, 1.2]])
    As = stabilize_poles(A, how)
    assert np.isrealobj(As)
    assert np.abs(np.linalg.eigvals(As)).max() < 1.0
    # the argument of the poles (the frequency) is kept
    np.testing.assert_allclose(
        np.sort(np.angle(np.linalg.eigvals(As))), np.sort(np.angle(np.linalg.eigvals(A))), atol=1e-12
    )


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(past_horizon=2, future_horizon=6), "ident.past_horizon=2 too short"),
        (dict(past_horizon=6, future_horizon=1), "ident.future_horizon=1 too short"),
        (dict(past_horizon=6, future_horizon=6, instruments="magic"), "ident.instruments='magic'"),
        (dict(past_horizon=6, future_horizon=6, stabilize="maybe"), "ident.stabilize='maybe'"),
        (dict(past_horizon=300, future_horizon=6), "too few"),
    ],
)
def test_subspace_bad_parameters_name_the_key(kwargs, match):
    u = np.random.default_rng(0).standard_normal((1, 400))
    S = SISO3
    y = simulate(S["A"], S["B"], S["C"], S["D"], u)
    with pytest.raises(ValueError, match=match):
        identify_subspace(u, y, 3, **kwargs)


def test_unstable_model_is_flagged():
    from dynobs.observer import flag_unstable

    with pytest.warns(RuntimeWarning, match="A_s is unstable.*1.010000"):
        assert flag_unstable("A_s", 1.01) == 1.01
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        flag_unstable("A_w", 0.99)


def test_subspace_reduced_rank_instruments_keep_exact_recovery():
    A, B, C, D = random_system(20, 1, 5, seed=3)
    u = np.random.default_rng(1).standard_normal((1, 2000))
    y = simulate(A, B, C, D, u)
    m = identify_subspace(u, y, 20, past_horizon=60, future_horizon=8, instrument_energy=0.9)
    np.testing.assert_allclose(sorted_eigs(m.A), sorted_eigs(A), atol=1e-8)
    with pytest.raises(ValueError, match="ident.instrument_energy=1.5"):
        identify_subspace(u, y, 20, past_horizon=60, future_horizon=8, instrument_energy=1.5)


# ---- several inputs, the horizon rules, the criteria and the priors -----------------------------------


def test_multi_input_markov_recovers_a_two_input_system():
    """Two inputs: the lag-major Markov parameters and the block-shift realization are exact, rho(A) < 1."""
    A, B, C, D = random_system(6, 2, 5, seed=11, r_hi=0.5)
    u = np.random.default_rng(12).standard_normal((2, 2000))
    y = simulate(A, B, C, D, u)
    fit = markov_parameters(u, y, 50, ridge=0.0)
    h = markov(A, B, C, D, 51)[1:]  # (50, n_y, 2)
    np.testing.assert_allclose(fit.H, np.hstack(list(h)), atol=1e-9 * np.abs(h).max())
    m = ident.identify(u, y, 6, IdentConfig(past_horizon=50, ridge=0.0))
    assert m.B.shape == (6, 2) and m.D.shape == (5, 2)
    np.testing.assert_allclose(sorted_eigs(m.A), sorted_eigs(A), atol=1e-7)
    np.testing.assert_allclose(m.markov(20)[1:], markov(A, B, C, D, 20)[1:], atol=1e-8 * np.abs(C @ B).max())
    assert rho(m.A) < 1.0


@pytest.mark.parametrize("seed", range(3))
def test_multi_input_realization_is_stable_for_any_data(seed):
    rng = np.random.default_rng(20 + seed)
    P, n_y, n_u = int(rng.integers(5, 20)), int(rng.integers(1, 5)), int(rng.integers(2, 4))
    H = rng.standard_normal((n_y, P * n_u)) * np.exp(rng.uniform(-1, 3, P * n_u))
    W = np.tril(rng.standard_normal((P * n_u, P * n_u))) + 3 * np.eye(P * n_u)
    Q = hankel_gram(H, n_u)  # block (a, b) = sum_i h_{a+i+1}^T h_{b+i+1}: that of the zero-padded Hankel
    Hfull = np.zeros((n_y * P, n_u * P))
    for i in range(P):
        for a in range(P - i):
            Hfull[n_y * i : n_y * (i + 1), n_u * a : n_u * (a + 1)] = H[:, n_u * (i + a) : n_u * (i + a + 1)]
    np.testing.assert_allclose(Q[: P * n_u, : P * n_u], Hfull.T @ Hfull, atol=1e-9 * np.abs(Q).max())
    for n in (1, P):
        r = stable_realization(H, n, W, n_u)
        assert r.B.shape == (n, n_u) and rho(r.A) < 1.0


def test_identify_takes_several_inputs_with_every_method():
    A, B, C, D = random_system(4, 2, 4, seed=13, r_hi=0.6)
    rng = np.random.default_rng(14)
    u = rng.standard_normal((2, 1500))
    y = simulate(A, B, C, D, u) + 1e-4 * rng.standard_normal((4, 1500))
    for cfg in (IdentConfig(), IdentConfig(method="subspace", stabilize="reflect")):
        m = ident.identify(u, y, 4, cfg)
        assert m.B.shape == (4, 2)
        np.testing.assert_allclose(sorted_eigs(m.A), sorted_eigs(A), atol=0.02)


def test_plan_horizons_is_the_one_rule():
    hz = ident.plan_horizons(2000, 90, 1, IdentConfig())
    assert (hz.past, hz.past_min, hz.past_max) == (None, 180, 666)
    hz2 = ident.plan_horizons(2000, 90, 2, IdentConfig())
    assert (hz2.past_min, hz2.past_max) == (90, 500)  # ceil(2n / n_u), n_snap // (n_u + 2)
    with pytest.raises(ValueError, match=r"ident.n_snap=200 is too short for order 90 .* at least 270"):
        ident.plan_horizons(200, 90, 1, IdentConfig(n_snap=200))
    with pytest.raises(ValueError, match=r"ident.past_horizon=40 must lie in \[ceil\(order / n_inputs\) = 45"):
        ident.plan_horizons(2000, 90, 2, IdentConfig(past_horizon=40))
    sub = IdentConfig(method="subspace")
    hs = ident.plan_horizons(2000, 90, 2, sub)
    assert hs.past_min == 45 and hs.past_max == ident.max_past_horizon(2000, sub.future_horizon, 2, 90)
    with pytest.raises(ValueError, match="ident.future_horizon=2 too short"):
        ident.plan_horizons(2000, 90, 1, IdentConfig(method="subspace", future_horizon=2), n_outputs=10)
    with pytest.raises(ValueError, match="ident.n_snap=300 samples are too few"):
        ident.plan_horizons(300, 90, 1, IdentConfig(method="subspace", instruments="past_inputs_outputs"))
    # identify() applies the same rule to the data it receives
    u = np.random.default_rng(0).standard_normal((2, 200))
    with pytest.raises(ValueError, match="ident.n_snap=200 is too short for order 120 from 2 input"):
        ident.identify(u, np.zeros((120, 200)), 120, IdentConfig())


def test_short_record_warning_names_the_numbers():
    """A response 120 lags long in a record of 300: the default bound (100) is passed, with a
    warning that names the record, the horizon and the record that would hold it."""
    rng = np.random.default_rng(9)
    N, D = 300, 120
    s = rng.standard_normal(N)
    h = np.r_[0.0, np.cos(0.1 * np.arange(1, D + 1))]
    y = np.array([[1.0], [0.3]]) * np.convolve(s, h)[None, :N]
    hz = ident.plan_horizons(N, 2, 1, IdentConfig(n_snap=N))
    assert (hz.past_max, hz.past_longest) == (100, 149)
    with pytest.warns(RuntimeWarning, match=r"ident.n_snap=300: the past horizon the data ask for \(12\d samples\)"
                                            r".*ident.n_snap >= 3\d\d would hold it"):
        m = identify_markov(s[None], y, 2)
    assert D <= m.past_horizon < 149
    msg = ident.short_record_warning(N, 149, hz)
    assert "ident.n_snap=300 is too short" in msg and "may be longer" in msg and ">= 447" in msg
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        identify_markov(s[None], y, 2, max_past_horizon=140)  # a bound given by the user is kept, silently


@pytest.mark.parametrize("criterion", ["fpe", "hq", "bic"])
def test_horizon_criteria_find_a_convective_delay_under_noise(criterion):
    """A delay of 37 lags and a noisy output: every criterion stops at the delay; BIC never beyond FPE."""
    rng = np.random.default_rng(8)
    N, D = 3000, 37
    s = np.convolve(rng.standard_normal(N + 50), np.ones(4) / 2, "same")[:N]
    y = np.zeros((3, N))
    y[:, D:] = np.array([[1.0], [-0.5], [0.2]]) * s[None, : N - D]
    y += 0.3 * rng.standard_normal(y.shape)
    P, crit = fpe_horizon(s[None], y, 1, 400, 1e-8, criterion)
    assert D <= P <= D + 10
    P_fpe, _ = fpe_horizon(s[None], y, 1, 400, 1e-8, "fpe")
    assert criterion != "bic" or P <= P_fpe


@pytest.mark.parametrize("how", ["ml", "gcv", "tc", "dc", "delay"])
def test_priors_choose_their_hyperparameters_from_the_data(how):
    """A decaying FIR under strong output noise: the chosen prior predicts new data better than plain LS."""
    rng = np.random.default_rng(30)
    N, P = 300, 80
    h = (0.9 ** np.arange(1, P + 1)) * np.cos(0.4 * np.arange(1, P + 1))
    s = rng.standard_normal(N + 400)
    y = np.convolve(s, np.r_[0.0, h])[: N + 400][None] + 3.0 * rng.standard_normal((1, N + 400))
    u = s[None, :N]
    fit_ls = markov_parameters(u, y[:, :N], P, 0.0)
    m = identify_markov(u, y[:, :N], 2, past_horizon=P, regularization=how) if how != "ml" else None
    from dynobs.ident.regularization import choose_prior
    Phi = lagged(s[:N], P, P)
    Yr = y[:, P:N]
    prior = choose_prior(lagged_gram(s[:N], P, P), Phi @ Yr.T, np.sum(Yr**2, 1), Yr.shape[1], how, P_min=10)
    assert np.isfinite(prior.gamma) and prior.gamma > 0 and 10 <= prior.P <= P
    fit = markov_parameters(u, y[:, :N], prior.P, prior.gamma, prior.Kinv)
    err = np.sum((np.pad(fit.H[0], (0, P - prior.P)) - h) ** 2)
    assert err < np.sum((fit_ls.H[0] - h) ** 2)
    assert m is None or rho(m.A) < 1.0
