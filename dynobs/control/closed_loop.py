"""The closed loop of §6 of [1] on impulse-response convolutions, and its spectral radius.

The plant is linear and time invariant and its inputs are held over each sampling
interval, so every sampled output is its open-loop value (the response to the noise w,
i.e. the testing run) plus the response to the actuator,

    y(n) = y_ol(n) + sum_{j=1}^{K} h_y(j) u(n - j),                    (*)

with h_y the response to one held unit pulse of u (h_y(0) = 0: strictly causal). The
controller is the observer (6.1) with the gain of :mod:`dynobs.control.lqr`:

    u(n) = K Y_e(n),   Y_e(n+1) = A_s Y_e(n) + L s(n) + B_u u(n),   Y_e(n0) = 0,

so the loop needs only the input sensor sample by sample, s(n) by (*), which depends
on u up to n - 1: :func:`close_loop` marches it in O(K + k^2) per sample. Every other
output (c_p, the POD coefficients, the fields and the energy in the window) follows
after the loop by (*) as an FFT convolution (:func:`add_response`,
:func:`window_energy`). This is exact for the sampled system up to the truncation of h
at K lags; :class:`ObserverController` runs the same controller inside a direct time
stepper (``simulate_closed_loop`` of the solvers) for the comparison.

The spectral radius of the closed loop (:func:`loop_spectral_radius`) is that of the
controller in feedback with the finite impulse response u -> s: state
[Y_e(n); u(n-1), ..., u(n-K)]; the rest of the plant is the open-loop flow (globally
stable) driven by u, and does not feed back. Written by hand: no library closes a loop
on a measured impulse response.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft


@dataclass(frozen=True)
class Controller:
    """Observer-based controller: u(n) = K x(n), x(n+1) = A_s x(n) + L s(n) + B_u u(n).

    Attributes
    ----------
    A_s : (m, m), L : (m, 1), B_u : (m, 1), K : (1, m)
        The observer (6.1) (or a Kalman predictor of the true system) and the LQR gain.
    """

    A_s: np.ndarray
    L: np.ndarray
    B_u: np.ndarray
    K: np.ndarray

    @property
    def n_state(self) -> int:
        return self.A_s.shape[0]


@dataclass(frozen=True)
class LoopSignals:
    """The input sensor and the actuator of a closed loop.

    Attributes
    ----------
    u : (n_time,) ndarray
        u(n), zero before ``n0``.
    s : (n_time,) ndarray
        s(n) of the controlled flow.
    x : (m, n_time) ndarray
        The controller's state x(n) (= Y_e for the identified observer), zero before ``n0``.
    n0 : int
        Sample at which the controller starts from x = 0.
    """

    u: np.ndarray
    s: np.ndarray
    x: np.ndarray
    n0: int


def close_loop(ctrl: Controller, s_ol: np.ndarray, h_s: np.ndarray, n0: int) -> LoopSignals:
    """March the closed loop sample by sample on the input sensor.

    Parameters
    ----------
    ctrl : Controller
    s_ol : (n_time,) ndarray
        The input sensor of the uncontrolled run (its noise g included).
    h_s : (K+1,) ndarray
        Response of s to a unit pulse of u held on [0, dt); ``h_s[0]`` must be 0.
    n0 : int
        First sample of the controller (x(n0) = 0, u = 0 before).
    """
    s_ol = np.asarray(s_ol, dtype=float)
    h_s = np.asarray(h_s, dtype=float)
    if h_s[0] != 0.0:
        raise ValueError("h_s[0] must be 0: the response to u held over [n dt, (n+1) dt) is strictly causal")
    N, K = s_ol.size, h_s.size - 1
    if not 0 <= n0 < N:
        raise ValueError(f"control.t_start falls at sample {n0}, outside the testing run (0..{N - 1})")
    m = ctrl.n_state
    A_s, L, B_u, Kg = ctrl.A_s, ctrl.L[:, 0], ctrl.B_u[:, 0], ctrl.K[0]
    hrev = h_s[1:][::-1].copy()  # hrev[K - j] = h_s(j)
    ubuf = np.zeros(N + K)  # u(n) at ubuf[K + n]; K zeros in front
    s = s_ol.copy()
    X = np.zeros((m, N))
    x = np.zeros(m)
    for n in range(n0, N):
        s[n] = s_ol[n] + hrev @ ubuf[n : n + K]  # Eq. (*): u(n-K) .. u(n-1)
        un = Kg @ x  # u(n) = K Y_e(n)
        ubuf[K + n] = un
        X[:, n] = x
        x = A_s @ x + L * s[n] + B_u * un  # Eq. (6.1)
    return LoopSignals(ubuf[K:].copy(), s, X, n0)


def add_response(y_ol: np.ndarray, h: np.ndarray, u: np.ndarray) -> np.ndarray:
    """y_ol + (h * u), the causal convolution (*) over the last axis, by FFT.

    ``y_ol`` (..., n_time), ``h`` (..., K+1) with h[..., 0] = 0, ``u`` (n_time,).
    """
    u = np.asarray(u, dtype=float)
    N = u.size
    K = h.shape[-1] - 1
    nfft = sfft.next_fast_len(N + K, real=True)
    conv = sfft.irfft(sfft.rfft(h, nfft, axis=-1) * sfft.rfft(u, nfft), nfft, axis=-1)[..., :N]
    return np.asarray(y_ol, dtype=float) + conv


def window_energy(V_ol, h_V, u: np.ndarray, weights: np.ndarray, mask: np.ndarray,
                  *, chunk: int = 4096) -> tuple[np.ndarray, np.ndarray]:
    """Energy in the window of the open and the closed loop, E(n) = <V(n), V(n)>.

    Parameters
    ----------
    V_ol : (n_time, n_space) array-like
        Open-loop snapshots, time-major (a memmap is read in column chunks).
    h_V : (K+1, n_space) array-like
        Snapshot response to a unit pulse of u.
    u : (n_time,) ndarray
    weights : (n_keep,) ndarray
        Quadrature weights on the entries ``mask`` of the window.
    mask : (n_space,) bool ndarray

    Returns
    -------
    E_ol, E_cl : (n_time,) ndarray
    """
    cols = np.flatnonzero(mask)
    N = u.size
    K = h_V.shape[0] - 1
    nfft = sfft.next_fast_len(N + K, real=True)
    uf = sfft.rfft(u, nfft)
    E_ol = np.zeros(N)
    E_cl = np.zeros(N)
    for i in range(0, cols.size, chunk):
        c = cols[i : i + chunk]
        w = weights[i : i + chunk]
        v = np.asarray(V_ol[:, c], dtype=float)
        dv = sfft.irfft(sfft.rfft(np.asarray(h_V[:, c], dtype=float), nfft, axis=0) * uf[:, None],
                        nfft, axis=0)[:N]
        E_ol += (v**2) @ w
        E_cl += ((v + dv) ** 2) @ w
    return E_ol, E_cl


def field_at(V_ol_n: np.ndarray, h_V, u: np.ndarray, n: int) -> np.ndarray:
    """The closed-loop snapshot at sample n: V_ol(n) + sum_{j=1}^{K} h_V(j) u(n-j), by (*)."""
    K = h_V.shape[0] - 1
    j = np.arange(1, min(K, n) + 1)
    return np.asarray(V_ol_n, dtype=float) + u[n - j] @ np.asarray(h_V[j], dtype=float)


def loop_spectral_radius(ctrl: Controller, h_s: np.ndarray, *, rtol: float = 1e-12) -> float:
    """Spectral radius of the controller in feedback with the FIR u -> s (module docstring).

    The lags beyond the last |h_s(j)| > ``rtol`` max|h_s| are dropped (they do not change
    the loop by more than that); without any feedback (h_s = 0) this is rho(A_s + B_u K).
    """
    h = np.asarray(h_s, dtype=float)
    A_cl0 = ctrl.A_s + ctrl.B_u @ ctrl.K
    peak = np.abs(h).max()
    if peak == 0:
        return float(np.abs(np.linalg.eigvals(A_cl0)).max())
    K = int(np.flatnonzero(np.abs(h) > rtol * peak)[-1])
    m = ctrl.n_state
    n = m + K
    T = np.zeros((n, n))
    T[:m, :m] = A_cl0
    T[:m, m:] = ctrl.L @ h[None, 1 : K + 1]  # L s(n) with s from u(n-1..n-K)
    T[m, :m] = ctrl.K[0]  # the new u(n) enters the delay line
    T[m + 1 :, m : n - 1] = np.eye(K - 1)
    return float(np.abs(np.linalg.eigvals(T)).max())


class ObserverController:
    """The :class:`Controller` as a callback for a solver's direct ``simulate_closed_loop``.

    Called as ``ctrl(n, history)`` at each sample n with the sensors up to n and u up to
    n - 1; advances its state from s(n-1), u(n-1) and returns u(n) = K x(n) (0 before n0).
    """

    def __init__(self, ctrl: Controller, n0: int) -> None:
        self.ctrl = ctrl
        self.n0 = int(n0)
        self.x = np.zeros(ctrl.n_state)

    def __call__(self, n: int, history) -> float:
        c = self.ctrl
        if n < self.n0:
            return 0.0
        if n > self.n0:
            s_prev, u_prev = history["s"][n - 1], history["u"][n - 1]
            self.x = c.A_s @ self.x + c.L[:, 0] * s_prev + c.B_u[:, 0] * u_prev  # Eq. (6.1)
        return float(c.K[0] @ self.x)
