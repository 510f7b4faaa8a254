"""The identification methods by ``ident.method``, with one signature for the pipeline.

``markov`` (default) -- :func:`identify_markov`:

1. the Markov parameters h_1..h_P of the causal Wiener filter from s to Y by least squares
   on the past of s, P chosen by the final prediction error (:mod:`dynobs.ident.markov`);
2. an order-n realization with rho(A) < 1 by construction, from the input-weighted,
   zero-padded block-Hankel matrix of the h_j (:mod:`dynobs.ident.realize`), with C kept
   invertible in floating point (:func:`~dynobs.ident.realize.condition_output`);
3. if C~ (Eq. 4.6) is given, C corrected along C~ so that the flow model A~_w (4.8) has its
   poles inside radius exp(-1/N_snap) (:mod:`dynobs.ident.flow`).

``subspace`` -- :func:`dynobs.ident.subspace.identify_subspace`, the paper's N4SID/MOESP route.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .config import IdentConfig
from .flow import stabilize_flow
from .markov import add_input_noise, cv_horizon, fpe_horizon, lagged, lagged_gram, markov_parameters
from .model import StateSpace, spectral_radius
from .noise import SensorNoise, sensor_noise
from .realize import condition_output, stable_realization
from .regularization import choose_prior
from .horizons import plan_horizons, short_record_warning
from .subspace import estimate_delay, identify_subspace


def identify_markov(
    u: np.ndarray,
    y: np.ndarray,
    order: int,
    *,
    past_horizon: int | None = None,
    max_past_horizon: int | None = None,
    ridge: float = 1e-6,
    C_w: np.ndarray | None = None,
    max_rho_w: float | None = None,
    regularization: str = "ridge",
    horizon_criterion: str = "fpe",
    noise: SensorNoise | None = None,
) -> StateSpace:
    """A stable model x(n+1) = A x + B u, Y = C x of the causal Wiener filter from the inputs to Y.

    Parameters
    ----------
    u : (n_u, N) ndarray
        The inputs on the learning section: the sensor s, several sensors, or (s, u) for the
        control model (6.1).
    y : (n_y, N) ndarray
        The POD coefficients Y.
    order : int
        Model order n (= n_y for the observer in POD coordinates).
    past_horizon : int, optional
        P, the number of Markov parameters; None chooses it by ``horizon_criterion`` over the
        range of :func:`~dynobs.ident.horizons.plan_horizons` ([min(ceil(2 n / n_u), P_max),
        P_max]: an order-n system is fixed by its first 2n Markov parameters, Ho & Kalman 1966).
    max_past_horizon : int, optional
        Default n_snap // (n_u + 2) (N // 3 for one input).
    ridge : float
        Relative Tikhonov regularisation of the least-squares fit (``regularization="ridge"``).
    C_w : (n_u, n_y) ndarray, optional
        C~ of Eq. (4.6); if given, C is corrected so that rho(A + B C~ C) <= max_rho_w. A row of
        NaN marks an input that is not fed back in A~_w (the actuator u of (6.1)).
    max_rho_w : float, optional
        Default exp(-1/N).
    regularization : str
        The prior on the Markov parameters (:mod:`dynobs.ident.regularization`); one input only
        for the kernels.
    horizon_criterion : {"fpe", "hq", "bic"}
        How P is chosen (:func:`~dynobs.ident.markov.fpe_horizon`).
    noise : SensorNoise, optional
        The white noise of the sensors among the inputs (:func:`~dynobs.ident.noise.sensor_noise`):
        the Markov parameters of the noisy inputs are then fitted from the clean ones with the
        noise at its expected value (:mod:`dynobs.ident.noise`).

    Returns
    -------
    StateSpace
        D = 0, x0 = 0; ``rho_raw`` = rho(A) (no pole is moved); ``horizon_criterion`` as chosen
        or ``"given"``; ``info`` holds the A~_w correction (``rho_A_w_uncorrected``,
        ``n_flow_poles_mirrored``, ``max_rho_w``), ``n_output_sv_floored``, the criterion at P and,
        with ``noise``, ``noise_colour`` (the fraction of the first input's residual its past
        predicts; white below :data:`dynobs.ident.noise.MAX_COLOUR`),
        ``noise_explained`` (its reconstruction's F ratio, > 1: resolved by the snapshots),
        ``noise_modelled`` (inputs whose noise is taken out) and ``sensor_noise_estimated`` (G of
        the first input, if modelled).
    """
    u = np.atleast_2d(np.asarray(u, dtype=float))
    y = np.atleast_2d(np.asarray(y, dtype=float))
    n_u, N = u.shape
    if y.shape[1] != N:
        raise ValueError(f"u has {N} samples but y has {y.shape[1]}")
    hz = plan_horizons(N, order, n_u, _Horizon("markov", past_horizon, max_past_horizon), y.shape[0])
    info: dict = {}
    Kinv = None
    noise_var = None
    if noise is not None:
        if noise.clean.shape != u.shape:
            raise ValueError(f"the sensor noise model has inputs {noise.clean.shape}, the data {u.shape}")
        info.update(noise_colour=float(noise.colour[0]), noise_explained=float(noise.explained[0]),
                    noise_modelled=int(np.sum(noise.modelled)))
        if np.any(noise.modelled):  # fit the noisy inputs' filter from the clean ones (dynobs.ident.noise)
            u_measured, u, noise_var = u, noise.clean, noise.variance
            info["sensor_noise_estimated"] = float(noise_var[0])
    if regularization != "ridge":
        if n_u != 1:
            raise ValueError(f"ident.regularization={regularization!r} takes one input, received {n_u}; "
                             "use ident.regularization=ridge with several inputs")
        P_max = hz.past_max
        s = u[0]
        Yr = y[:, P_max:]
        G = add_input_noise(lagged_gram(s, P_max, P_max), noise_var, Yr.shape[1])
        B = lagged(s, P_max, P_max) @ Yr.T
        prior = choose_prior(G, B, np.sum(Yr**2, axis=1), Yr.shape[1], regularization,
                             P_min=hz.past_min, ridge=ridge)
        P, ridge, Kinv = prior.P, prior.gamma, prior.Kinv
        criterion = "given" if past_horizon else regularization
        info.update(ridge_chosen=float(ridge), **{f"prior_{k}": float(v) for k, v in prior.hyper.items()})
    elif hz.past is None:
        if noise_var is None:
            P, fpe = fpe_horizon(u, y, hz.past_min, hz.past_max, ridge, horizon_criterion)
            if P == hz.past_max and max_past_horizon is None and hz.past_longest > hz.past_max:
                # the criterion still improves at the default bound: search up to what the record holds
                P, fpe = fpe_horizon(u, y, hz.past_min, hz.past_longest, ridge, horizon_criterion)
                msg = short_record_warning(N, P, hz)
                if msg:
                    warnings.warn(msg, RuntimeWarning, stacklevel=2)
            info[f"{horizon_criterion}_relative"] = float(fpe[P - 1])
            criterion = horizon_criterion
        else:  # the noise-modelled fit: held-out error on the measured inputs (markov.cv_horizon)
            longest = hz.past_max
            if max_past_horizon is None and hz.past_longest > hz.past_max:
                # the clean inputs' criterion at the default bound: the flow's delay may lie past it
                P_clean, _ = fpe_horizon(u, y, hz.past_min, hz.past_max, ridge, horizon_criterion)
                longest = hz.past_longest if P_clean == hz.past_max else hz.past_max
            P, err = cv_horizon(u_measured, u, y, noise_var, hz.past_min, longest, ridge)
            if P > hz.past_max:
                msg = short_record_warning(N, P, hz)
                if msg:
                    warnings.warn(msg, RuntimeWarning, stacklevel=2)
            info["cv_relative"] = float(err[P - 1])
            criterion = "cv"
    else:
        P, criterion = hz.past, "given"
    fit = markov_parameters(u, y, P, ridge, Kinv, noise_var)  # step 1
    real = stable_realization(fit.H, order, fit.chol, n_u)  # step 2
    A, B = real.A, real.B
    scale = np.maximum(y.std(axis=1), np.finfo(float).tiny)
    C, n_floored = condition_output(real.C, scale) if real.C.shape[0] == order else (real.C, 0)
    info["n_output_sv_floored"] = n_floored
    if C_w is not None:  # step 3
        radius = math.exp(-1.0 / N) if max_rho_w is None else float(max_rho_w)
        C_w = np.atleast_2d(C_w)
        fed = np.all(np.isfinite(C_w), axis=1)  # the sensors A~_w feeds back (a NaN row: the actuator)
        fc = stabilize_flow(A, B, C, C_w, radius) if fed.all() else stabilize_flow(A, B[:, fed], C, C_w[fed], radius)
        C = fc.C
        info.update(rho_A_w_uncorrected=fc.rho_before, n_flow_poles_mirrored=fc.n_mirrored, max_rho_w=radius)
    n_y = y.shape[0]
    rho = spectral_radius(A)
    return StateSpace(A, B, C, np.zeros((n_y, n_u)), np.zeros(order), real.hankel_singular_values,
                      P, P, rho, 0, criterion, info)


@dataclass(frozen=True)
class _Horizon:
    """The ``ident.*`` keys :func:`plan_horizons` reads, for direct calls of :func:`identify_markov`."""

    method: str
    past_horizon: int | None
    max_past_horizon: int | None
    future_horizon: int = 0
    instruments: str = "past_inputs"


def _markov(u: np.ndarray, y: np.ndarray, order: int, cfg: IdentConfig, C_w: np.ndarray | None,
            C_sensors: np.ndarray | None = None) -> StateSpace:
    return identify_markov(u, y, order, past_horizon=cfg.past_horizon, max_past_horizon=cfg.max_past_horizon,
                           ridge=cfg.ridge, C_w=C_w, max_rho_w=cfg.max_rho_w,
                           regularization=cfg.regularization, horizon_criterion=cfg.horizon_criterion,
                           noise=sensor_noise(u, y, C_sensors, cfg.noise_model))


def _subspace(u: np.ndarray, y: np.ndarray, order: int, cfg: IdentConfig, C_w: np.ndarray | None,
              C_sensors: np.ndarray | None = None) -> StateSpace:
    u = np.atleast_2d(u)
    hz = plan_horizons(u.shape[1], order, u.shape[0], cfg, y.shape[0])
    p, criterion = hz.past, "given"
    if p is None:  # the estimated delay (from the first input), within what the learning section can support
        p = max(hz.past_min, estimate_delay(u, y, max_lag=max(order, hz.past_max)))
        criterion = "delay"
    m = identify_subspace(u, y, order, past_horizon=p, future_horizon=cfg.future_horizon,
                          instruments=cfg.instruments, stabilize=cfg.stabilize, estimate_x0=cfg.estimate_x0,
                          instrument_energy=cfg.instrument_energy)
    return StateSpace(m.A, m.B, m.C, m.D, m.x0, m.singular_values, m.past_horizon, m.future_horizon,
                      m.rho_raw, m.n_stabilized, criterion, {})


#: ``ident.method`` -> f(u, y, order, cfg, C_w, C_sensors) -> StateSpace
METHODS: dict[str, Callable[..., StateSpace]] = {"markov": _markov, "subspace": _subspace}


def identify(u: np.ndarray, y: np.ndarray, order: int, cfg: IdentConfig,
             C_w: np.ndarray | None = None, C_sensors: np.ndarray | None = None) -> StateSpace:
    """Identify the model from the inputs ``u`` (n_u, N) to Y (``y``, (n_y, N)) with ``cfg.method``.

    The inputs are the sensor s (n_u = 1), several sensors, or (s, u) for the control model
    (6.1); every method takes any n_u, and the horizons follow
    :func:`~dynobs.ident.horizons.plan_horizons` (a ValueError names the ``ident.*`` key if the
    section cannot hold them). ``C_w`` is C~ of Eq. (4.6) (n_u, n_y), used by ``markov`` to
    keep the flow model A~_w stable. ``C_sensors`` (n_u, n_y) reconstructs each input that is a
    sensor of the flow from Y (Eq. 4.5 where the sensor's functional is known, else 4.6; a NaN
    row for the actuator): ``markov`` takes white sensor noise out of the fit with it
    (``ident.noise_model``, :mod:`dynobs.ident.noise`).
    """
    try:
        fn = METHODS[cfg.method]
    except KeyError:
        raise ValueError(f"ident.method={cfg.method!r} is not one of {sorted(METHODS)}") from None
    return fn(u, y, order, cfg, C_w, C_sensors)
