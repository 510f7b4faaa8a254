"""White sensor noise taken out of the regression: the noisy sensor's Wiener filter from the flow.

A sensor measured with white noise, s = s_0 + g (Eq. 3.4a), g of variance G independent of
the flow, enters the least-squares fit of :mod:`dynobs.ident.markov` twice: in the Gram
matrix of the lagged inputs, Phi Phi^T = Phi_0 Phi_0^T + M G I + (cross terms of zero mean),
and in the cross term Phi Y^T = Phi_0 Y^T + Phi_g Y^T. The last term has zero mean and a
variance ~ M G var(Y): it is what makes the Markov parameters of a noisy sensor so much
worse than the filter the data allow (on the paper's flow at G / var(s) = 0.01, FIT_E 85.7
against the Wiener oracle's 90.9 at N_snap = 2000).

During learning the flow is known on the snapshot window, and a wall sensor inside the
window is a linear functional of it: s_0 ~ C~ Y (Eq. 4.5, or the least-squares C~ of
Eq. 4.6), to 3e-8 of var(s) on the paper's flow with k = 90. So with s_hat = C~ Y and the
noise variance G = var(s - s_hat) measured on the same record, the normal equations of the
noisy sensor can be formed with their noise terms at their expected values:

    (Phi_hat Phi_hat^T + M G I) h = Phi_hat Y^T,

the least-squares fit averaged over every draw of the white noise (the identity behind
ridge regression as noise injection; Bishop 1995). Its solution is the finite-horizon
Wiener filter of the *noisy* sensor -- the one the observer needs, since it is run on noisy
s -- estimated without the variance the noise brings to the cross term. Its horizon is
chosen by cross-validation on the measured s (:func:`~dynobs.ident.markov.cv_horizon`): a
criterion whose penalty assumes an estimate as noisy as its residual stops short of the
convective delay. On the paper's flow, 10 sections at N_snap = 2000, FIT_E is 96.88,
90.76, 74.83, 60.25 at G / var(s) = 0.001, 0.01, 0.05, 0.1 (oracle 96.93, 90.94, 79.45,
70.41; the sensor as measured 95.46, 85.68, 67.36, 53.02), and the mean-square FIT of Y
is within 0.14 of the oracle's at G / var(s) = 0.1 (``benchmarks/ident_sections.py``).

When it applies. The model is white noise independent of the flow on a sensor the
snapshots resolve. Two tests tell. The reconstruction must explain the input (an F test of
C~ Y against chance at level :data:`TEST_LEVEL`): an input the snapshots do not see at the
same instant (a white excitation, whose effect on the flow comes later) is not a sensor.
And the residual r = s - C~ Y must be white: the fraction of its variance that its own
past predicts (an autoregression of order :data:`COLOUR_LAGS`) must stay below
:data:`MAX_COLOUR`. Treating a small coloured part as noise costs at most what it would tell;
a residual that is mostly coloured is flow the modes do not resolve (a noise-free sensor,
whose residual is the truncation of the POD: 0.96 on the paper's flow, 0.11 on
Ginzburg-Landau; a sensor outside the window) or coloured noise, and the input is then used
as measured. A white residual scores ~COLOUR_LAGS / N (0.02 on the paper's sensors at
N_snap = 2000, 0.027 for the sensor at x = 950, whose reconstruction leaves a little flow in
it); a measure of size rather than a significance test, which would call any residual
coloured on a long enough record. ``ident.noise_model``:

``auto``   model every input that passes both tests (noise-free records are fitted as before, bit for bit);
``white``  model every sensor with a reconstruction, white or not;
``none``   every input as measured.

Inputs without a reconstruction (the actuator signal u of the control model (6.1), known
exactly) are used as measured.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
Bishop, Training with noise is equivalent to Tikhonov regularization, Neural Comput. 7 (1995).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy import stats

from .config import NOISE_MODELS

#: order of the autoregression that measures how coloured a residual is
COLOUR_LAGS = 20
#: largest fraction of a residual's variance its past may predict for it to count as white noise
MAX_COLOUR = 0.05
#: level of the F test of the reconstruction (the chance that chance regressors pass it)
TEST_LEVEL = 1e-3


@dataclass(frozen=True)
class SensorNoise:
    """The inputs with their white noise taken out, and its variance.

    Attributes
    ----------
    clean : (n_u, N) ndarray
        C~ Y for the modelled inputs, the input as measured for the others.
    variance : (n_u,) ndarray
        G of each modelled input, var(u_i - C~_i Y); 0 for the others.
    colour : (n_u,) ndarray
        The fraction of each residual's variance predicted by its own past (:func:`colour`;
        white below :data:`MAX_COLOUR`); NaN for inputs without a reconstruction.
    explained : (n_u,) ndarray
        The F statistic of each reconstruction divided by its threshold (> 1: the snapshots
        resolve the input); NaN for inputs without a reconstruction.
    """

    clean: np.ndarray
    variance: np.ndarray
    colour: np.ndarray
    explained: np.ndarray

    @property
    def modelled(self) -> np.ndarray:
        """(n_u,) bool: the inputs whose noise is taken out."""
        return self.variance > 0


def colour(r: np.ndarray, n_lags: int = COLOUR_LAGS) -> float:
    """The fraction of var(r) predicted by its own past: R^2 of the least-squares AR(n_lags) fit of r."""
    r = np.asarray(r, float) - np.mean(r)
    N = r.size
    if N <= 4 * n_lags:
        raise ValueError(f"the whiteness measure needs more than {4 * n_lags} samples, received {N}")
    X = sliding_window_view(r[:-1], n_lags)[:, ::-1]
    target = r[n_lags:]
    total = float(target @ target)
    if total <= 0.0:
        return 1.0
    coef = np.linalg.lstsq(X, target, rcond=None)[0]
    res = target - X @ coef
    return max(0.0, 1.0 - float(res @ res) / total)


def explained_ratio(u: np.ndarray, r: np.ndarray, n_parameters: int, level: float = TEST_LEVEL) -> float:
    """F / F_{q, N-q-1}(1 - level) of the reconstruction u - r of u by q = ``n_parameters`` regressors.

    F = (R^2 / q) / ((1 - R^2) / (N - q - 1)), R^2 = 1 - var(r) / var(u): above 1, the
    reconstruction explains more of u than q chance regressors would.
    """
    N = np.size(u)
    dof = N - n_parameters - 1
    if dof < 1:
        raise ValueError(f"the reconstruction test needs more than {n_parameters + 1} samples, received {N}")
    vu, vr = float(np.var(u)), float(np.var(r))
    if vu <= 0.0:
        return 0.0
    R2 = min(max(1.0 - vr / vu, 0.0), 1.0)
    F = (R2 / n_parameters) / max((1.0 - R2) / dof, np.finfo(float).tiny)
    return F / float(stats.f.ppf(1.0 - level, n_parameters, dof))


def sensor_noise(u: np.ndarray, y: np.ndarray, C_sensors: np.ndarray | None, how: str) -> SensorNoise | None:
    """The white noise of each input that is a sensor the snapshots resolve (module docstring).

    Parameters
    ----------
    u : (n_u, N) ndarray
        The inputs as measured.
    y : (n_y, N) ndarray
        The POD coefficients on the same samples.
    C_sensors : (n_u, n_y) ndarray, optional
        Row i: u_i ~ C_sensors[i] y (Eq. 4.5 or 4.6); a row of NaN for an input that is not a
        sensor of the flow (the actuator signal). None: no input has one.
    how : str
        ``ident.noise_model``.

    Returns
    -------
    SensorNoise or None
        None without reconstructions (``C_sensors`` None) or with ``how="none"``; otherwise the
        test's outcome, with no input modelled if no residual is white (``how="auto"``).
    """
    if how not in NOISE_MODELS:
        raise ValueError(f"ident.noise_model={how!r} is not one of {list(NOISE_MODELS)}")
    if how == "none" or C_sensors is None:
        return None
    u = np.atleast_2d(u)
    C_sensors = np.atleast_2d(np.asarray(C_sensors, float))
    if C_sensors.shape != (u.shape[0], y.shape[0]):
        raise ValueError(f"C_sensors has shape {C_sensors.shape}, expected (n_inputs, n_outputs) = "
                         f"{(u.shape[0], y.shape[0])}")
    clean = np.array(u, dtype=float, copy=True)
    variance = np.zeros(u.shape[0])
    col, explained = np.full(u.shape[0], np.nan), np.full(u.shape[0], np.nan)
    for i, row in enumerate(C_sensors):
        if not np.all(np.isfinite(row)):
            continue
        rec = row @ y
        r = u[i] - rec
        col[i] = colour(r)
        explained[i] = explained_ratio(u[i], r, y.shape[0])
        if how == "white" or (col[i] < MAX_COLOUR and explained[i] > 1.0):
            clean[i] = rec
            variance[i] = float(np.mean((r - r.mean()) ** 2))
    return SensorNoise(clean, variance, col, explained)
