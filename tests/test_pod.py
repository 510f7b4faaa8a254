"""POD by the method of snapshots in a weighted inner product (§4.2)."""

import numpy as np
import pytest

from dynobs.pod import compute_pod, project, reconstruct


def travelling_wave(nx=200, nt=400):
    """u(x, t) = sin(x - t) + 0.1 sin(3x - 2t), periodic, on the non-uniform grid
    x = xi + 0.5 sin(xi) with its exact (spectrally accurate) trapezoidal weights."""
    xi = 2 * np.pi * np.arange(nx) / nx
    x = xi + 0.5 * np.sin(xi)
    w = (1 + 0.5 * np.cos(xi)) * 2 * np.pi / nx
    t = 2 * np.pi * 3 * np.arange(nt) / nt  # whole periods of both waves
    X = np.sin(x[:, None] - t[None, :]) + 0.1 * np.sin(3 * x[:, None] - 2 * t[None, :])
    return X, w


def test_modes_are_weight_orthonormal_and_ranked():
    X, w = travelling_wave()
    pod = compute_pod(X, w, 4)
    G = pod.modes.T @ (w[:, None] * pod.modes)
    np.testing.assert_allclose(G, np.eye(4), atol=1e-10)
    lam = pod.eigenvalues
    assert np.all(np.diff(lam[:10]) <= 1e-12)
    # a travelling wave is a pair of modes: two equal eigenvalues, then the harmonic's pair
    # <sin, sin> = pi over the period and the time average of sin^2 is 1/2
    np.testing.assert_allclose(lam[:4], [np.pi / 2, np.pi / 2, 0.01 * np.pi / 2, 0.01 * np.pi / 2], rtol=1e-9)
    assert lam[4] < 1e-10 * lam[0]
    assert pod.energy_fraction(4) == pytest.approx(1.0, abs=1e-10)


def test_exact_reconstruction_of_a_rank_r_field():
    X, w = travelling_wave()
    pod = compute_pod(X, w, 4)
    Y = project(pod, X)  # Eq. (4.2a)
    np.testing.assert_allclose(reconstruct(pod, Y), X, atol=1e-9)  # Eq. (4.2b)
    # the eigenvalues are the mean squared coefficients
    np.testing.assert_allclose((Y**2).mean(axis=1), pod.eigenvalues[:4], rtol=1e-9)


def test_energy_inner_product_weights_matter():
    X, w = travelling_wave()
    p1 = compute_pod(X, w, 2)
    p2 = compute_pod(X, np.ones_like(w), 2)
    # unit weights are a different inner product: different modes on a non-uniform grid
    assert not np.allclose(np.abs(p1.modes[:, 0]), np.abs(p2.modes[:, 0]), atol=1e-3)


def test_signs_are_deterministic_and_chunking_is_invisible():
    # distinct eigenvalues (a travelling wave's pairs are degenerate: any rotation is a basis)
    rng = np.random.default_rng(0)
    _, w = travelling_wave()
    X = rng.standard_normal((200, 4)) @ np.diag([4.0, 3.0, 2.0, 1.0]) @ rng.standard_normal((4, 300))
    a = compute_pod(X, w, 4, chunk=7)
    b = compute_pod(-X, w, 4, chunk=10_000)
    np.testing.assert_allclose(a.modes, b.modes, atol=1e-10)
    idx = np.argmax(np.abs(a.modes), axis=0)
    assert np.all(a.modes[idx, np.arange(4)] > 0)


def test_errors_name_the_key():
    X, w = travelling_wave()
    with pytest.raises(ValueError, match=r"pod.k=500 must lie in \[1, 400\]"):
        compute_pod(X, w, 500)
    with pytest.raises(ValueError, match="numerical rank"):
        compute_pod(X, w, 10)
    with pytest.raises(ValueError, match="positive"):
        compute_pod(X, -w, 2)
    with pytest.raises(ValueError, match="positive"):
        compute_pod(X, 0 * w, 2)


def test_zero_weights_leave_points_out():
    """Points of zero weight (masked vectors, stored as 0) change nothing: the modes elsewhere are those
    of the record without them, and they are 0 on the masked points."""
    X, w = travelling_wave()
    masked = np.zeros(X.shape[0], dtype=bool)
    masked[10:25] = True
    Xm, wm = X.copy(), w.copy()
    Xm[masked], wm[masked] = 0.0, 0.0
    a = compute_pod(Xm, wm, 2)
    b = compute_pod(X[~masked], w[~masked], 2)
    np.testing.assert_allclose(a.modes[~masked], b.modes, atol=1e-12)
    assert np.all(a.modes[masked] == 0) and np.allclose(a.eigenvalues[:2], b.eigenvalues[:2], rtol=1e-12)
