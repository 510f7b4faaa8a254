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
from collections.abc import Callable

import numpy as np

from .config import IdentConfig
from .flow import stabilize_flow
from .markov import fpe_horizon, markov_parameters
from .model import StateSpace, spectral_radius
from .realize import condition_output, stable_realization
from .subspace import estimate_delay, identify_subspace, max_past_horizon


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
) -> StateSpace:
    """A stable model x(n+1) = A x + B s, Y = C x of the causal Wiener filter from s to Y.

    Parameters
    ----------
    u : (1, N) ndarray
        The sensor s on the learning section.
    y : (n_y, N) ndarray
        The POD coefficients Y.
    order : int
        Model order n (= n_y for the observer in POD coordinates).
    past_horizon : int, optional
        P, the number of Markov parameters; None chooses it by the final prediction error
        over [min(2 order, max_past_horizon), max_past_horizon] (an order-n system is fixed by
        its first 2n Markov parameters, Ho & Kalman 1966).
    max_past_horizon : int, optional
        Default N // 3.
    ridge : float
        Relative Tikhonov regularisation of the least-squares fit.
    C_w : (1, n_y) ndarray, optional
        C~ of Eq. (4.6); if given, C is corrected so that rho(A + B C~ C) <= max_rho_w.
    max_rho_w : float, optional
        Default exp(-1/N).

    Returns
    -------
    StateSpace
        D = 0, x0 = 0; ``rho_raw`` = rho(A) (no pole is moved); ``horizon_criterion`` ``"fpe"``
        or ``"given"``; ``info`` holds the A~_w correction (``rho_A_w_uncorrected``,
        ``n_flow_poles_mirrored``, ``max_rho_w``), ``n_output_sv_floored`` and the FPE at the chosen P.
    """
    u = np.atleast_2d(np.asarray(u, dtype=float))
    y = np.atleast_2d(np.asarray(y, dtype=float))
    N = u.shape[1]
    if y.shape[1] != N:
        raise ValueError(f"u has {N} samples but y has {y.shape[1]}")
    info: dict = {}
    if past_horizon is None:
        P_max = max_past_horizon or N // 3
        if P_max < order:
            raise ValueError(
                f"ident.n_snap={N} is too short for order {order}: the past horizon is searched up to "
                f"n_snap/3 = {P_max} < order; raise ident.n_snap or lower pod.k"
            )
        P, fpe = fpe_horizon(u, y, min(2 * order, P_max), P_max, ridge)
        info["fpe_relative"] = float(fpe[P - 1])
        criterion = "fpe"
    else:
        P, criterion = int(past_horizon), "given"
    if P < order:
        raise ValueError(f"ident.past_horizon={P} must be >= the model order {order}")
    fit = markov_parameters(u, y, P, ridge)  # step 1
    real = stable_realization(fit.H, order, fit.chol)  # step 2
    A, B = real.A, real.B
    scale = np.maximum(y.std(axis=1), np.finfo(float).tiny)
    C, n_floored = condition_output(real.C, scale) if real.C.shape[0] == order else (real.C, 0)
    info["n_output_sv_floored"] = n_floored
    if C_w is not None:  # step 3
        radius = math.exp(-1.0 / N) if max_rho_w is None else float(max_rho_w)
        fc = stabilize_flow(A, B, C, C_w, radius)
        C = fc.C
        info.update(rho_A_w_uncorrected=fc.rho_before, n_flow_poles_mirrored=fc.n_mirrored, max_rho_w=radius)
    n_y = y.shape[0]
    rho = spectral_radius(A)
    return StateSpace(A, B, C, np.zeros((n_y, 1)), np.zeros(order), real.hankel_singular_values,
                      P, P, rho, 0, criterion, info)


def _markov(u: np.ndarray, y: np.ndarray, order: int, cfg: IdentConfig, C_w: np.ndarray | None) -> StateSpace:
    return identify_markov(u, y, order, past_horizon=cfg.past_horizon, max_past_horizon=cfg.max_past_horizon,
                           ridge=cfg.ridge, C_w=C_w, max_rho_w=cfg.max_rho_w)


def _subspace(u: np.ndarray, y: np.ndarray, order: int, cfg: IdentConfig, C_w: np.ndarray | None) -> StateSpace:
    p, criterion = cfg.past_horizon, "given"
    if p is None:  # the estimated delay, within what the learning section can support
        p_max = max_past_horizon(u.shape[1], cfg.future_horizon, u.shape[0], y.shape[0])
        p, criterion = max(order, estimate_delay(u, y, max_lag=max(order, p_max))), "delay"
    m = identify_subspace(u, y, order, past_horizon=p, future_horizon=cfg.future_horizon,
                          instruments=cfg.instruments, stabilize=cfg.stabilize, estimate_x0=cfg.estimate_x0,
                          instrument_energy=cfg.instrument_energy)
    return StateSpace(m.A, m.B, m.C, m.D, m.x0, m.singular_values, m.past_horizon, m.future_horizon,
                      m.rho_raw, m.n_stabilized, criterion, {})


#: ``ident.method`` -> f(u, y, order, cfg, C_w) -> StateSpace
METHODS: dict[str, Callable[..., StateSpace]] = {"markov": _markov, "subspace": _subspace}


def identify(u: np.ndarray, y: np.ndarray, order: int, cfg: IdentConfig,
             C_w: np.ndarray | None = None) -> StateSpace:
    """Identify the observer's model from s (``u``) to Y (``y``) with ``cfg.method``.

    ``C_w`` is C~ of Eq. (4.6), used by ``markov`` to keep the flow model A~_w stable.
    """
    try:
        fn = METHODS[cfg.method]
    except KeyError:
        raise ValueError(f"ident.method={cfg.method!r} is not one of {sorted(METHODS)}") from None
    return fn(u, y, order, cfg, C_w)
