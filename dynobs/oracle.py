"""The best possible observer: the causal Wiener predictor of the POD coefficients from s (or several sensors).

The forcing w(n) is white (variance W per input), the flow is linear and time
invariant, and the sensor noise g(n) is white (variance G, Eq. 3.4a of [1]). With the
sampled impulse responses h_s(j) of the sensor and h_Y(j) of the POD coefficients
(Eq. 4.2a applied to the snapshot responses) to each noise input, j >= 1, the
spectra are

    Phi_s(omega)  = W sum_i |H_s,i(omega)|^2 + G,
    Phi_Ys(omega) = W sum_i H_Y,i(omega) conj(H_s,i(omega)),

and the best linear causal estimate of Y(n) from s(n-1), s(n-2), ... (the quantity the
observer (4.3) delivers, Y_e(n+1) from s(0..n)) is the Wiener filter

    F(z) = [ Phi_Ys(z) / (sigma^2 conj M(1/conj z)) ]_{+, j >= 1} / M(z),

where Phi_s = sigma^2 |M|^2 with M monic, causal and minimum phase (the innovations
model of s) and [.]_{+, j >= 1} keeps the strictly causal part. For the sampled true
system this is the steady-state Kalman predictor (3.3)-(3.4) written as a filter.

Why by hand: s is scalar, so the spectral factor M comes from the cepstrum (Kolmogorov's
method: log Phi_s, keep the causal half of its inverse transform, exponentiate), a few
FFTs of one long grid; SciPy has no spectral factorisation, and a Riccati equation
needs a state-space model, which the Blasius solver has only as a 10^5-state operator.
With G = 0 the spectrum of s vanishes outside the Tollmien-Schlichting band; a floor
of ``floor`` times var(s) is added so that log Phi_s stays finite (the Kalman filter of
:mod:`dynobs.kalman` regularises G = 0 in the same spirit).

From several sensors z (m of them, each with its own white noise) the same least-mean-square
problem is solved in the time domain: :func:`wiener_predictor_sensors` solves the Wiener-Hopf
equations of the stationary predictor truncated at n_taps lags (block-Toeplitz, from the exact
correlations of the noise responses), and :func:`wiener_estimate_from_start` gives, at each n,
the conditional mean of Y(n) given z(0), ..., z(n-1), the samples an observer started from rest
at 0 has seen (the runs' own start from rest included): the oracle of each observer of the
comparison (:mod:`dynobs.tasks.compare`).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
Kolmogorov, Interpolation und Extrapolation von stationären zufälligen Folgen (1941).
Kailath, Sayed & Hassibi, Linear estimation (2000), ch. 7.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft
import scipy.linalg as sla
import scipy.signal as ssig

from .sources.base import NoiseResponse  # noqa: F401  (re-exported: the oracle takes it)


@dataclass(frozen=True)
class WienerPredictor:
    """The causal Wiener predictor Y_o(n) = sum_{j>=1} taps[:, j] s(n-j).

    Attributes
    ----------
    taps : (k, n_taps) ndarray
        taps[:, 0] = 0 (strictly causal).
    innovation_variance : float
        sigma^2, the one-step prediction-error variance of s.
    sensor_variance : float
        var(s) = mean of Phi_s over frequency (noise included).
    """

    taps: np.ndarray
    innovation_variance: float
    sensor_variance: float

    def estimate(self, s: np.ndarray) -> np.ndarray:
        """Apply the predictor to ``s`` (n_time,) started from rest (s = 0 before it); (k, n_time)."""
        s = np.asarray(s, float)
        return ssig.oaconvolve(self.taps, s[None, :], axes=1)[:, : s.size]


def default_n_fft(n_lags: int) -> int:
    """The frequency grid of :func:`wiener_predictor` for responses of ``n_lags`` = K+1 lags:
    2^ceil(log2(16 (K+1))), at least 2^14."""
    return max(2**14, 1 << int(np.ceil(np.log2(16 * n_lags))))


#: bytes of frequency grid :func:`wiener_predictor` works on at once (its outputs are taken in
#: blocks of rows; each row's transforms are the same whatever the block, so is the result)
BLOCK_BYTES = 2**28


def _rows_per_block(n_outputs: int, n_inputs: int, n_fft: int) -> int:
    """Outputs per block: the block's spectra (outputs x inputs) and its three (outputs, n_fft)
    complex temporaries within :data:`BLOCK_BYTES`."""
    return int(min(n_outputs, max(1, BLOCK_BYTES // (16 * (int(n_inputs) + 3) * int(n_fft)))))


def grid_bytes(n_lags: int, n_outputs: int, n_inputs: int = 1, n_fft: int | None = None) -> int:
    """Bytes :func:`wiener_predictor` holds at its peak: the causal half of the predictor, real
    (n_outputs, n_fft/2), one block of complex spectra (see :data:`BLOCK_BYTES`) and the
    sensor's spectra and factor (n_inputs + 6 complex rows of n_fft)."""
    n_fft = int(n_fft or default_n_fft(n_lags))
    rows = _rows_per_block(n_outputs, n_inputs, n_fft)
    return 8 * int(n_outputs) * (n_fft // 2) + 16 * (rows * (int(n_inputs) + 3) + int(n_inputs) + 6) * n_fft


def wiener_predictor(h_s: np.ndarray, h_Y: np.ndarray, *, W: float = 1.0, G: float = 0.0,
                     n_fft: int | None = None, floor: float = 1e-10, tail: float = 1e-10) -> WienerPredictor:
    """Causal Wiener predictor of Y(n) from s(n-1), s(n-2), ... by cepstral spectral factorisation.

    Parameters
    ----------
    h_s : (n_w, K+1) or (K+1,) ndarray
        Impulse responses of the sensor to each noise input, lag 0..K.
    h_Y : (k, n_w, K+1) or (k, K+1) ndarray
        Impulse responses of the outputs (POD coefficients).
    W : float
        Variance of each noise input.
    G : float
        Variance of the white sensor noise (Eq. 3.4a of [1]), absolute.
    n_fft : int, optional
        Length of the frequency grid; default 2^ceil(log2(16 (K+1))), at least 2^14. The
        predictor is truncated at n_fft/2 taps; the cepstrum of s and the predictor must
        have decayed by then (checked).
    floor : float
        Added to Phi_s as ``floor * var(s)`` when that exceeds G (G = 0 would make log Phi_s
        diverge outside the band of s).
    tail : float
        Taps below ``tail`` times the largest are trimmed from the end.

    Returns
    -------
    WienerPredictor

    Raises
    ------
    ValueError
        If the responses are inconsistent, G < 0, or the filter has not decayed within n_fft/2.
    """
    h_s = np.atleast_2d(np.asarray(h_s, float))
    h_Y = np.asarray(h_Y, float)
    if h_Y.ndim == 2:
        h_Y = h_Y[:, None, :]
    n_w, K1 = h_s.shape
    if h_Y.shape[1:] != (n_w, K1):
        raise ValueError(f"h_Y has shape {h_Y.shape}, expected (k, {n_w}, {K1}) to match h_s")
    if G < 0 or W <= 0:
        raise ValueError(f"sensor-noise variance G={G} must be >= 0 and W={W} > 0")
    n_fft = n_fft or default_n_fft(K1)
    Hs = sfft.fft(h_s, n_fft, axis=-1)  # (n_w, n_fft)
    Phi = W * np.sum(np.abs(Hs) ** 2, axis=0)
    var_s = float(Phi.mean())  # Parseval: W sum h_s^2
    Phi = Phi + max(G, floor * var_s)
    # Kolmogorov: log Phi = c0 + sum_{j != 0} c_j e^{-i omega j}; log M = sum_{j >= 1} c_j e^{-i omega j}
    c = sfft.ifft(np.log(Phi)).real
    half = n_fft // 2
    c_plus = np.zeros(n_fft)
    c_plus[1:half] = c[1:half]
    M = np.exp(sfft.fft(c_plus))  # monic minimum-phase factor, Phi = sigma^2 |M|^2
    sigma2 = float(np.exp(c[0]))
    k = h_Y.shape[0]
    f = np.empty((k, half))  # the predictor's causal half
    anticausal = 0.0
    rows = _rows_per_block(k, n_w, n_fft)
    for i in range(0, k, rows):  # blocks of outputs: the grid stays within BLOCK_BYTES
        # coefficients of Y on the past innovations eps(n-j) = (M^-1 s)(n-j), j >= 1
        Phi_Ys = W * np.einsum("kwf,wf->kf", sfft.fft(h_Y[i : i + rows], n_fft, axis=-1), np.conj(Hs))
        g = sfft.ifft(Phi_Ys / np.conj(M)[None, :], axis=-1).real / sigma2
        del Phi_Ys
        g[:, 0] = 0.0
        g[:, half:] = 0.0  # strictly causal part
        fb = sfft.ifft(sfft.fft(g, axis=-1) / M[None, :], axis=-1).real  # then back to s: F = G_+ / M
        f[i : i + rows] = fb[:, :half]
        anticausal = max(anticausal, float(np.abs(fb[:, half:]).max()))
    peak = np.abs(f).max()
    if peak > 0 and np.abs(f[:, half - half // 8 : half]).max() > 1e-6 * peak:
        raise ValueError(f"the Wiener predictor has not decayed within {half} taps; raise n_fft")
    if peak > 0 and anticausal > 1e-6 * peak:
        raise ValueError("the Wiener predictor has an anticausal part: the spectrum of s is not "
                         f"resolved on {n_fft} frequencies; raise n_fft")
    big = np.flatnonzero(np.abs(f).max(axis=0) > tail * peak) if peak > 0 else np.array([0])
    taps = f[:, : int(big[-1]) + 1].copy()
    taps[:, 0] = 0.0
    return WienerPredictor(taps, sigma2, float(Phi.mean()))


@dataclass(frozen=True)
class SensorsWienerPredictor:
    """The causal Wiener predictor from several sensors, Y_o(n) = sum_{j>=1} taps[:, :, j] z(n-j).

    Attributes
    ----------
    taps : (k, m, n_taps + 1) ndarray
        taps[:, :, 0] = 0 (strictly causal).
    error_variance : (k,) ndarray
        E[(Y_i - Y_o,i)^2], the stationary mean-square error per output.
    """

    taps: np.ndarray
    error_variance: np.ndarray

    def estimate(self, z: np.ndarray) -> np.ndarray:
        """Apply the predictor to the sensors ``z`` (m, n_time) started from rest; (k, n_time)."""
        z = np.atleast_2d(np.asarray(z, float))
        n = z.shape[1]
        out = np.zeros((self.taps.shape[0], n))
        for i in range(z.shape[0]):
            out += ssig.oaconvolve(self.taps[:, i, :], z[i][None, :], axes=1)[:, :n]
        return out


def _wiener_hopf(h_z: np.ndarray, h_Y: np.ndarray, W: float, G, n_taps: int,
                 floor: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Wiener-Hopf system of the predictor from the last ``n_taps`` samples of m sensors.

    Returns the Gram T (n_taps m, n_taps m), block (j, l) = E[z(n-j-1) z(n-l-1)^T] = R_z(l - j);
    the right-hand side (k, n_taps m), block j = R_Yz(j + 1) = E[Y(n) z(n-j-1)^T]; and var(Y) (k,);
    all from the noise responses (FFT of Phi_z = W sum_w H_z,w H_z,w^* + diag(G), and of Phi_Yz).
    """
    h_z = np.asarray(h_z, float)
    h_Y = np.asarray(h_Y, float)
    m, n_w, K1 = h_z.shape
    if h_Y.ndim != 3 or h_Y.shape[1:] != (n_w, K1):
        raise ValueError(f"h_Y has shape {h_Y.shape}, expected (k, {n_w}, {K1}) to match h_z")
    G = np.broadcast_to(np.asarray(G, float), (m,))
    if np.any(G < 0) or W <= 0 or n_taps < 1:
        raise ValueError(f"sensor-noise variances G={G} must be >= 0, W={W} > 0 and n_taps={n_taps} >= 1")
    n_fft = _sensors_n_fft(K1, n_taps)
    Hz = sfft.fft(h_z, n_fft, axis=-1)  # (m, n_w, f)
    HY = sfft.fft(h_Y, n_fft, axis=-1)
    Rz = W * sfft.ifft(np.einsum("awf,bwf->abf", Hz, np.conj(Hz)), axis=-1).real  # R_z(tau)[a, b] at index tau
    var = np.diag(Rz[:, :, 0]).copy()
    Rz[np.arange(m), np.arange(m), 0] += np.maximum(G, floor * var)
    RYz = W * sfft.ifft(np.einsum("kwf,bwf->kbf", HY, np.conj(Hz)), axis=-1).real  # E[Y(n+tau) z(n)^T]
    del Hz, HY
    lag = np.arange(n_taps)
    # the circular correlation holds the negative lags at the end of the grid (n_fft >= 2 (K+1 + n_taps):
    # no wrap-around)
    d = (lag[None, :] - lag[:, None]) % n_fft
    T = np.empty((n_taps, m, n_taps, m))  # filled one sensor pair at a time: one Gram in memory, not three
    for a in range(m):
        for b in range(m):
            T[:, a, :, b] = Rz[a, b][d]
    del d
    rhs = RYz[:, :, lag + 1].transpose(0, 2, 1).reshape(RYz.shape[0], n_taps * m)  # R_Yz(k), k = 1..n_taps
    return T.reshape(n_taps * m, n_taps * m), rhs, W * np.sum(h_Y**2, axis=(1, 2))


def wiener_predictor_sensors(h_z: np.ndarray, h_Y: np.ndarray, *, W: float = 1.0, G=0.0, n_taps: int,
                             floor: float = 1e-10) -> SensorsWienerPredictor:
    """Causal Wiener predictor of Y(n) from the past of m sensors z(n-1), z(n-2), ... (n_taps lags).

    The multivariate counterpart of :func:`wiener_predictor`: instead of a matrix spectral
    factorisation of the sensors' joint spectrum Phi_z (m x m), the Wiener-Hopf equations of the
    causal predictor truncated at n_taps lags,

        sum_{j=1}^{n_taps} F_j R_z(k - j) = R_Yz(k),   k = 1..n_taps,

    with R_z(tau) = E[z(n+tau) z(n)^T] and R_Yz(k) = E[Y(n) z(n-k)^T] computed exactly from the
    noise responses (FFT of Phi_z = W sum_w H_z,w H_z,w^* + diag(G), and of Phi_Yz), are solved as
    one block-Toeplitz system. As n_taps grows this is the infinite-past Wiener predictor (the
    Kalman predictor (3.3) of the sampled system from these sensors); the truncation is exact
    once the predictor has decayed, which the one-sensor :func:`wiener_predictor` tells.

    Parameters
    ----------
    h_z : (m, n_w, K+1) ndarray
        Responses of the sensors to each noise input, lag 0..K.
    h_Y : (k, n_w, K+1) ndarray
        Responses of the outputs.
    W : float
        Variance of each noise input.
    G : float or (m,) array
        Variance of the white noise of each sensor, absolute.
    n_taps : int
        Lags of the predictor.
    floor : float
        Added to each sensor's noise as ``floor * var(z_i)`` when that exceeds G_i.

    Returns
    -------
    SensorsWienerPredictor
    """
    T, rhs, var_Y = _wiener_hopf(h_z, h_Y, W, G, n_taps, floor)
    m = np.shape(h_z)[0]
    F = sla.solve(T, rhs.T, assume_a="pos", overwrite_a=True, check_finite=False).T  # (k, n_taps m)
    taps = np.zeros((rhs.shape[0], m, n_taps + 1))
    taps[:, :, 1:] = F.reshape(-1, n_taps, m).transpose(0, 2, 1)
    err = var_Y - np.einsum("kj,kj->k", F, rhs)
    return SensorsWienerPredictor(taps, err)


def _sensors_n_fft(n_lags: int, n_taps: int) -> int:
    """The correlation grid of :func:`_wiener_hopf`: 2 (K+1 + n_taps) rounded up to a power of 2."""
    return 1 << int(np.ceil(np.log2(2 * (n_lags + n_taps))))


def from_start_bytes(n_sensors: int, n_samples: int, n_times: int, n_lags: int, n_outputs: int,
                     n_inputs: int = 1) -> int:
    """Bytes :func:`wiener_estimate_from_start` holds at its peak: the Gram and its Cholesky factor in
    place ((m P)^2, P = the largest number of samples), its index (P^2), the innovations at each
    time and their transform (m P x n_times), the spectra on the correlation grid, and the
    correlations of the outputs with the sensors and their start-up part (k x m x P, twice)."""
    m, P, k, n_w = int(n_sensors), int(n_samples), int(n_outputs), int(n_inputs)
    n_fft = _sensors_n_fft(n_lags, P)
    return (8 * (m * P) ** 2 + 16 * P**2 + 16 * m * P * int(n_times)
            + 16 * n_fft * (m * n_w + k * n_w + 2 * k * m + 2 * m * m) + 16 * k * m * (P + 1))


def _correlations(h_z: np.ndarray, h_Y: np.ndarray, W: float, n_lags: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Stationary R_z(tau) (m, m, n_fft) and R_Yz(tau) (k, m, n_fft) = E[Y(n+tau) z(n)^T] from the noise
    responses, on a grid long enough for |tau| < n_lags (negative lags at its end)."""
    n_fft = _sensors_n_fft(h_z.shape[2], n_lags)
    Hz = sfft.fft(h_z, n_fft, axis=-1)
    HY = sfft.fft(h_Y, n_fft, axis=-1)
    Rz = W * sfft.ifft(np.einsum("awf,bwf->abf", Hz, np.conj(Hz)), axis=-1).real
    RYz = W * sfft.ifft(np.einsum("kwf,bwf->kbf", HY, np.conj(Hz)), axis=-1).real
    return Rz, RYz, n_fft


def wiener_estimate_from_start(h_z: np.ndarray, h_Y: np.ndarray, z: np.ndarray, times, *, W: float = 1.0,
                               G=0.0, running: int | None = None, floor: float = 1e-10) -> np.ndarray:
    """The least-mean-square linear estimate of Y(n) from z(0), ..., z(n-1), the record since its start.

    What an observer started from rest at the first sample of ``z`` (Y_e(0) = 0, Eq. 4.3) can
    know at n: the conditional mean of Y(n) given every sample of these sensors it has seen, for
    the flow of the noise responses driven by white noise from rest ``running`` samples before
    the first sample of ``z`` (None: forever, a stationary flow). On the mean-square error no
    estimate from these sensors started there does better (the stationary predictor applied from
    rest does worse: it is optimal only once its taps are covered by data).

    With z(t) = sum_{r=1}^{min(K, t + running)} h_z(r) w(t - r) + g(t), the covariances are the
    stationary ones R(tau) less the start-up part, tail(rho, tau) = W sum_{r > rho} h(r) h(r - tau)
    at rho = t + running (zero once rho >= K). In time order the Gram Sigma of z(0..P-1) is
    factored once, Sigma = L L^T, the Gram of z(0..n-1) being its leading block with the leading
    block of L as factor; with the innovations e = L^-1 z(0..P-1) and x_n = L^-T [e[:m n]; 0]
    (the zeros keep x_n = Sigma_n^-1 z(0..n-1) above them), the estimate is Cov(Y(n), z(0..n-1)) x_n.

    Parameters
    ----------
    h_z, h_Y, W, G, floor
        As for :func:`wiener_predictor_sensors`.
    z : (m, n_time) ndarray
        The sensors from the start.
    times : (n_t,) int array
        Samples n (1 <= n <= n_time) at which the estimate is wanted.
    running : int or None
        Samples of forcing before the first sample of ``z`` since the flow was at rest.

    Returns
    -------
    (k, n_t) ndarray

    Raises
    ------
    ValueError
        If the shapes are inconsistent or a time is outside the record; ``numpy.linalg.LinAlgError``
        (a ``ValueError``) if the Gram is not positive definite.
    """
    h_z = np.asarray(h_z, float)
    h_Y = np.asarray(h_Y, float)
    z = np.atleast_2d(np.asarray(z, float))
    times = np.asarray(times, dtype=int)
    m, n_w, K1 = h_z.shape
    k = h_Y.shape[0]
    if h_Y.ndim != 3 or h_Y.shape[1:] != (n_w, K1):
        raise ValueError(f"h_Y has shape {h_Y.shape}, expected (k, {n_w}, {K1}) to match h_z")
    if z.shape[0] != m:
        raise ValueError(f"z has {z.shape[0]} sensors, the responses {m}")
    if times.size == 0 or times.min() < 1 or times.max() > z.shape[1]:
        raise ValueError(f"times must lie in [1, {z.shape[1]}] (samples of z before them), got "
                         f"[{times.min() if times.size else None}, {times.max() if times.size else None}]")
    G = np.broadcast_to(np.asarray(G, float), (m,))
    if np.any(G < 0) or W <= 0:
        raise ValueError(f"sensor-noise variances G={G} must be >= 0 and W={W} > 0")
    P = int(times.max())
    Rz, RYz, n_fft = _correlations(h_z, h_Y, W, P)
    lag = np.arange(P)
    d = (lag[:, None] - lag[None, :]) % n_fft  # block (i, j) = E[z(i) z(j)^T] = R_z(i - j)
    S = np.empty((P, m, P, m))
    for a in range(m):
        for b in range(m):
            S[:, a, :, b] = Rz[a, b][d]
    del d
    start = None if running is None else int(running)
    if start is not None and start < K1 - 1:  # the start-up part: rows i with i + running < K
        h = np.zeros((K1 + 2 * P, m, n_w))  # h[P + lag], zero outside the lags 0..K
        h[P : P + K1] = h_z.transpose(2, 0, 1)
        tail = np.zeros((m, 2 * P - 1, m))  # [a, P - 1 + tau, b] = W sum_{r > rho} h_a(r) h_b(r - tau), |tau| < P
        for rho in range(K1 - 2, start - 1, -1):
            r = rho + 1
            seg = h[r + 1 : r + 2 * P][::-1]  # h(r - tau) for tau = -(P-1)..P-1
            tail += W * np.tensordot(h[P + r], seg, axes=([1], [2]))
            i = rho - start  # the row of z whose time since the start is rho
            if i < P:
                S[i] -= tail[:, i : i + P][:, ::-1]  # tau = i - j for j = 0..P-1
    var = np.diag(Rz[:, :, 0]).copy()
    noise = np.maximum(G, floor * var)
    S[lag, :, lag, :] += np.diag(noise)[None]
    L = sla.cholesky(S.reshape(P * m, P * m), lower=True, overwrite_a=True, check_finite=False)
    del S
    e = sla.solve_triangular(L, z[:, :P].T.reshape(P * m), lower=True, check_finite=False)  # innovations
    E = np.where(np.arange(P * m)[:, None] < m * times[None, :], e[:, None], 0.0)
    X = sla.solve_triangular(L, E, lower=True, trans="T", overwrite_b=True, check_finite=False)
    del L, E
    # Cov(Y(n), z(j)) = R_Yz(n - j) less its start-up part (n + running < K)
    C = RYz[:, :, : P + 1].transpose(0, 2, 1).copy()  # [k, tau, b], tau = n - j = 0..P
    out = np.empty((k, times.size))
    hY = h_Y.transpose(2, 0, 1)  # (K+1, k, n_w)
    hz = np.zeros((K1 + P, m, n_w))  # hz[P + lag]
    hz[P:] = h_z.transpose(2, 0, 1)
    rho_done = K1 - 1  # C holds the covariances less sum_{r > rho_done}
    for t in np.argsort(-times):  # the start-up part grows as rho falls: latest times first
        n = int(times[t])
        while start is not None and rho_done > n + start:
            r = rho_done
            C -= W * np.tensordot(hY[r], hz[r : r + P + 1][::-1], axes=([1], [2]))  # h_z(r - tau), tau = 0..P
            rho_done -= 1
        out[:, t] = C[:, n:0:-1].reshape(k, n * m) @ X[: m * n, t]  # tau = n - j for j = 0..n-1
    return out
