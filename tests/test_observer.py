"""The dynamic observer of §4.3: A~_s, L~ in POD coordinates, C~ by (4.5) and (4.6), A~_w by (4.8)."""

import numpy as np
import pytest
import scipy.linalg as sla
from omegaconf import OmegaConf

from dynobs import stages as P
from dynobs.tasks import observer as T_obs
from dynobs.config import make_plan
from dynobs.ident import StateSpace
from dynobs.observer import build_observer, c_exact, c_least_squares, observer_from_model, run_observer
from dynobs.solver import ginzburg_landau as gl


def random_model(n, n_u=1, seed=0):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    A *= 0.9 / np.abs(np.linalg.eigvals(A)).max()
    return StateSpace(A, rng.standard_normal((n, n_u)), rng.standard_normal((n, n)), np.zeros((n, n_u)),
                      np.zeros(n), np.zeros(1), 1, 1)


def test_observer_in_pod_coordinates_reproduces_the_model_output():
    """A~_s = C A C^-1, L~ = C B: the observer's state is the model's output C x (§4.3)."""
    m = random_model(5, seed=1)
    s = np.random.default_rng(2).standard_normal(200)
    x = np.zeros(5)
    y = np.empty((5, 200))
    for n in range(200):
        y[:, n] = m.C @ x
        x = m.A @ x + m.B[:, 0] * s[n]
    A_s, L = observer_from_model(m)
    np.testing.assert_allclose(run_observer(A_s, L, s), y, atol=1e-10)


def test_non_square_output_matrix_is_refused():
    m = random_model(4)
    m = StateSpace(m.A, m.B, m.C[:3], m.D[:3], m.x0, m.singular_values, 1, 1)
    with pytest.raises(ValueError, match="ident.order=4 must equal pod.k=3"):
        observer_from_model(m)


def test_c_least_squares_is_exact_for_a_linear_sensor():
    """Eq. (4.6): with s = c Y exactly, the pseudo-inverse returns c."""
    rng = np.random.default_rng(3)
    Y = rng.standard_normal((6, 300))
    c = rng.standard_normal((1, 6))
    np.testing.assert_allclose(c_least_squares((c @ Y)[0], Y), c, atol=1e-12)


def test_build_observer_forms_A_w_by_eq_4_8():
    m = random_model(4, seed=4)
    rng = np.random.default_rng(5)
    Y = rng.standard_normal((4, 100))
    s = rng.standard_normal(100)
    ob = build_observer(m, s, Y)
    np.testing.assert_allclose(ob.A_w, ob.A_s + ob.L @ ob.C, atol=0)
    np.testing.assert_allclose(ob.C, c_least_squares(s, Y))


@pytest.mark.parametrize("method", [
    pytest.param("subspace", marks=pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
        "past-input subspace identification is not a consistent estimator of the Kalman predictor when s is "
        "a noisy measurement of a non-convective state: A~_w is off by ~100%"))),
    pytest.param("markov", marks=pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
        "the Wiener-filter Markov parameters realized at order n give A~_w 22% off on this "
        "non-convective system (C~ is right to 1%)"))),
])
def test_A_w_recovers_the_flow_matrix_of_a_markov_system(method):
    """Where the POD coefficients are the whole state, Y(n+1) = A_w Y(n) + B_w w(n),
    s = C Y + g, identification gives the Kalman predictor A_s = A_w - L C, C~ (4.6) is
    consistent, and (4.8) gives A_w back."""
    from dynobs.ident import identify_markov, identify_subspace

    rng = np.random.default_rng(6)
    n, N = 4, 40000
    A_w = np.array([[0.95, 0.2, 0.0, 0.0], [-0.2, 0.95, 0.0, 0.0], [0.3, 0.0, 0.7, 0.1], [0.0, 0.2, -0.1, 0.7]])
    B_w = rng.standard_normal((n, 2))
    C = np.array([[1.0, 0.5, -0.3, 0.2]])
    w = rng.standard_normal((2, N))
    Y = np.zeros((n, N))
    for k in range(N - 1):
        Y[:, k + 1] = A_w @ Y[:, k] + B_w @ w[:, k]
    s = (C @ Y)[0]
    s = s + 0.1 * s.std() * rng.standard_normal(N)
    if method == "subspace":
        model = identify_subspace(s[None], Y, n, past_horizon=40, future_horizon=4, stabilize="none")
    else:
        model = identify_markov(s[None], Y, n, C_w=c_least_squares(s, Y))
    ob = build_observer(model, s, Y)
    err = np.linalg.norm(ob.A_w - A_w) / np.linalg.norm(A_w)
    print(f"|A~_w - A_w| / |A_w| = {err:.4f}; |C~ - C| / |C| = {np.linalg.norm(ob.C - C) / np.linalg.norm(C):.4f}")
    assert err < 0.03
    assert np.linalg.norm(ob.C - C) / np.linalg.norm(C) < 0.01


def _gl_cfg(cache, *extra):
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from conftest import compose

    return OmegaConf.to_object(compose(["solver=ginzburg_landau", f"data.cache_dir={cache}", "progress=false", *extra]))


@pytest.fixture(scope="module")
def gl_run(tmp_path_factory):
    """The observer task on GL (defaults)."""
    cfg = _gl_cfg(tmp_path_factory.mktemp("cache"))
    return cfg, T_obs.run(cfg, make_plan(cfg))


def test_c_tilde_by_least_squares_matches_its_definition(tmp_path):
    """Eq. (4.6) against (4.5) on GL, with a snapshot window that holds the input sensor's
    kernel: C~ from the learning section is the sensor functional applied to the modes."""
    cfg = _gl_cfg(tmp_path, "solver.window=[-12,20]")
    plan = make_plan(cfg)
    learn, test = P.get_datasets(cfg, plan, tmp_path)
    pr = P.get_pod(cfg, plan, learn, test, tmp_path)
    sec = plan.section
    C = c_least_squares(learn.s[sec], pr.Y_learn[:, sec])  # Eq. (4.6)
    C_ex = c_exact(learn.sensor_ops["s"], pr.pod.modes)  # Eq. (4.5)
    print(f"|C~ - C~_exact| / |C~_exact| = {np.linalg.norm(C - C_ex) / np.linalg.norm(C_ex):.2e}")
    assert np.linalg.norm(C - C_ex) / np.linalg.norm(C_ex) < 0.01


@pytest.mark.parametrize("energy", [
    0.99,
    0.999,
])
def test_A_w_tracks_the_projected_dynamics_of_ginzburg_landau(gl_run, energy):
    """Eq. (4.8) on GL, where the truth is known.

    The true projected dynamics: the best linear one-step map of the POD coefficients
    Y = Phi^T W M x of the true system, A_proj = Q A P Q^T (Q P Q^T)^-1 with P the
    stationary state covariance. On the leading r modes holding ``energy`` of the
    energy, A~_w must predict the true Y(n+1) from Y(n) on the testing run about as well
    as A_proj, and ten times better than persistence.
    """
    cfg, res = gl_run
    sysd = gl.true_system(cfg.solver)
    pod = res.pod.pod
    Q = pod.modes.T @ (pod.weights[:, None] * sysd.M_snap)
    P_ss = sla.solve_discrete_lyapunov(sysd.A, sysd.B_w @ sysd.B_w.T)
    A_proj = Q @ sysd.A @ P_ss @ Q.T @ np.linalg.inv(Q @ P_ss @ Q.T)
    r = int(np.searchsorted(np.cumsum(pod.eigenvalues) / pod.eigenvalues.sum(), energy) + 1)
    Y = res.pod.Y_test
    Yr = Y.copy()
    Yr[r:] = 0.0

    def one_step(M):
        return np.linalg.norm(Y[:r, 1:] - (M @ Yr[:, :-1])[:r]) / np.linalg.norm(Y[:r, 1:])

    persistence = np.linalg.norm(Y[:r, 1:] - Y[:r, :-1]) / np.linalg.norm(Y[:r, 1:])
    e_w, e_proj = one_step(res.observer.A_w), one_step(A_proj)
    print(f"r = {r} modes: one-step error A~_w {e_w:.4f}, A_proj {e_proj:.4f}, persistence {persistence:.4f}")
    assert e_w < 1.25 * e_proj + 1e-3
    assert e_w < 0.1 * persistence
