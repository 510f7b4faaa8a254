"""Linear stochastic estimation of the POD coefficients from wall sensors (§5.2 of [1]).

The static estimator (5.1), Y_e(n) = R~ S(n), with R~ minimising ||Y - R~ S||^2 over a
learning record (R~ = Y S^+, least squares), and its extension with time delays: each
sensor contributes its samples n - l, l = first_lag .. first_lag + q - 1, so that

    Y_e(n) = sum_l R~_l S(n - l),

a multi-input finite-impulse-response estimator. With a single sensor s and
``first_lag = 1`` it uses the same information as the observer (3.3) (s up to n - 1)
and converges, as q grows, to the best linear causal estimator, the Kalman predictor
of the true system. Samples before the start of a record are zero (the estimator is
started like the observer, knowing nothing before).

The sensor layouts of Figure 15 of [1] are named in :data:`LAYOUTS`; their signals
are the arrays the Blasius solver writes (``solver.sensor_arrays``), named
``lse{n}_{x_start}_{x_end}_{k:02d}`` (:func:`array_signal_names`).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .sources.base import array_signal_names


#: the sensor layouts of §5.2 / Figure 15 of [1]: name -> (description, signals)
LAYOUTS: dict[str, tuple[str, tuple[str, ...]]] = {
    "s": ("the observer's input sensor s", ("s",)),
    "c": ("17 sensors equispaced in [150, 950] (Fig. 15c)", tuple(array_signal_names(17, 150, 950))),
    "d": ("10 sensors equispaced in [500, 950] (Figs 14, 15d)", tuple(array_signal_names(10, 500, 950))),
    "e": ("10 sensors equispaced in [150, 600] (Fig. 15e)", tuple(array_signal_names(10, 150, 600))),
    "f_caption": ("2 sensors at x = 150 and 950 (caption of Fig. 15f)", tuple(array_signal_names(2, 150, 950))),
    "f_text": ("2 sensors at x = 200 and 950 (text of §5.2)", ("s", array_signal_names(2, 150, 950)[1])),
    "three": ("3 sensors at x = 200, 550 and 950", ("s", *array_signal_names(17, 150, 950)[8::8])),
}


def layout_signals(layout: str, sensors: Sequence[str] = (), *, key: str = "layout") -> tuple[str, ...]:
    """The signal names of a named layout, or ``sensors`` for ``layout="custom"``.

    Raises ``ValueError`` naming ``key`` for an unknown layout or an empty custom one.
    """
    if layout == "custom":
        if not sensors:
            raise ValueError(f"{key}=custom needs a non-empty list of signal names in the sensors key")
        return tuple(sensors)
    if layout not in LAYOUTS:
        raise ValueError(f"{key}={layout!r} is not one of {sorted(LAYOUTS) + ['custom']}")
    return LAYOUTS[layout][1]


def sensor_matrix(s: np.ndarray, sensors: Mapping[str, np.ndarray], names: Sequence[str], *,
                  key: str = "layout") -> np.ndarray:
    """Stack the signals ``names`` of a dataset (``"s"`` is the input sensor) into S (m, n_time).

    Raises ``ValueError`` naming ``key`` and listing the available signals if one is missing.
    """
    rows = []
    for nm in names:
        if nm == "s":
            rows.append(np.asarray(s, dtype=float))
        elif nm in sensors:
            rows.append(np.asarray(sensors[nm], dtype=float))
        else:
            raise ValueError(f"{key}: the data have no sensor {nm!r} (available: {['s', *sorted(sensors)]}); "
                             "add the array to solver.sensor_arrays or choose another layout")
    return np.vstack(rows)


def delay_matrix(S: np.ndarray, q: int, first_lag: int = 0) -> np.ndarray:
    """Regressors of the time-delay LSE: rows S_i(n - l), l = first_lag..first_lag+q-1, zero before n = 0.

    S (m, N) -> (m q, N), lag-major (the first m rows are lag ``first_lag``).
    """
    S = np.atleast_2d(np.asarray(S, dtype=float))
    m, N = S.shape
    out = np.zeros((m * q, N))
    for j in range(q):
        lag = first_lag + j
        if lag < N:
            out[j * m : (j + 1) * m, lag:] = S[:, : N - lag]
    return out


@dataclass(frozen=True)
class LSE:
    """Y_e(n) = R~ [S(n - first_lag); ...; S(n - first_lag - q + 1)] (Eq. 5.1 with delays).

    Attributes
    ----------
    R : (k, m q) ndarray
        The estimation matrix R~.
    q : int
        Samples per sensor (1 = the static LSE of (5.1)).
    first_lag : int
        0 = S(n) estimates Y(n), as (5.1); 1 = strictly causal, like the observer (3.3).
    """

    R: np.ndarray
    q: int
    first_lag: int

    @property
    def n_parameters(self) -> int:
        return int(self.R.size)

    def estimate(self, S: np.ndarray) -> np.ndarray:
        """Y_e (k, N) from the sensors S (m, N) of one record started at n = 0."""
        return self.R @ delay_matrix(S, self.q, self.first_lag)


def fit_lse(S: np.ndarray, Y: np.ndarray, q: int = 1, first_lag: int = 0, ridge: float = 0.0) -> LSE:
    """R~ minimising ||Y - R~ S_q||^2 (+ ridge ||R~||^2 tr(S_q S_q^T)/(m q)) on one learning record.

    Parameters
    ----------
    S : (m, N) ndarray
        Sensors of the learning record (its first q + first_lag - 1 samples only feed the delays).
    Y : (k, N) ndarray
        POD coefficients of the same record.
    q, first_lag : int
    ridge : float
        Relative Tikhonov regularisation (0: plain least squares, Eq. 5.1).

    Raises
    ------
    ValueError
        If q < 1, first_lag < 0, ridge < 0, or the record is shorter than the regressors.
    """
    if q < 1 or first_lag < 0 or ridge < 0:
        raise ValueError(f"LSE needs q >= 1, first_lag >= 0 and ridge >= 0; received q={q}, "
                         f"first_lag={first_lag}, ridge={ridge}")
    S = np.atleast_2d(np.asarray(S, dtype=float))
    n0 = q + first_lag - 1  # samples whose delays reach before the record are not fitted
    Z = delay_matrix(S, q, first_lag)[:, n0:]
    Yf = np.asarray(Y, dtype=float)[:, n0:]
    if Z.shape[1] <= Z.shape[0]:
        raise ValueError(f"the LSE learning record has {Z.shape[1]} usable samples for {Z.shape[0]} regressors "
                         f"({S.shape[0]} sensors x q={q}); lower q or learn on a longer record")
    if ridge == 0:
        R = np.linalg.lstsq(Z.T, Yf.T, rcond=None)[0].T  # R~ = Y S^+  (5.1)
    else:
        G = Z @ Z.T
        G[np.diag_indices_from(G)] += ridge * np.trace(G) / G.shape[0]
        R = np.linalg.solve(G, Z @ Yf.T).T
    return LSE(R, int(q), int(first_lag))
