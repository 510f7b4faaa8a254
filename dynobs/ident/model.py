"""The identified model: a discrete-time state-space system and what identification learnt about it."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class StateSpace:
    """x(n+1) = A x(n) + B u(n), y(n) = C x(n) + D u(n).

    Attributes
    ----------
    A : (n, n), B : (n, n_u), C : (n_y, n), D : (n_y, n_u)
    x0 : (n,) initial state of the learning data (zeros if not estimated)
    singular_values : ndarray
        Singular values of the weighted Hankel (``markov``) or of the weighted projection
        (``subspace``), for order selection.
    past_horizon, future_horizon : int
        Block columns and block rows of the Hankel matrix the state was taken from.
    rho_raw : float
        Spectral radius of A as identified, before any pole was moved.
    n_stabilized : int
        Number of poles of A moved inside the unit circle (``subspace`` with ``stabilize``).
    horizon_criterion : str
        How the past horizon was chosen (``"given"``, ``"fpe"``, ``"delay"``).
    info : dict
        Further scalars of the method (e.g. the A~_w correction), reported as metrics.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    x0: np.ndarray
    singular_values: np.ndarray
    past_horizon: int
    future_horizon: int
    rho_raw: float = float("nan")
    n_stabilized: int = 0
    horizon_criterion: str = "given"
    info: dict = field(default_factory=dict)

    @property
    def order(self) -> int:
        return self.A.shape[0]

    def markov(self, n: int) -> np.ndarray:
        """Markov parameters D, CB, CAB, ..., (n, n_y, n_u)."""
        out = [self.D]
        v = self.B
        for _ in range(n - 1):
            out.append(self.C @ v)
            v = self.A @ v
        return np.stack(out)


def spectral_radius(A: np.ndarray) -> float:
    """max |lambda_i(A)|."""
    return float(np.max(np.abs(np.linalg.eigvals(A))))
