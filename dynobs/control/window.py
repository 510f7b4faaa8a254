"""The control model's part of the snapshot window (Omega_snap = (200, 700) x (0, 40) in §6 of [1]).

The data keep their own window (the observer's (150, 950) x (0, 40)); the control
stage restricts snapshot vectors to the columns x_min <= x <= x_max and recomputes the
trapezoidal quadrature in x over the restricted columns (the ends get half weights), so
that <a, b> = sum(weights * a * b) is the energy inner product on the smaller window.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dynobs.data import SnapshotGrid
from dynobs.solver.spectral import trapezoid_weights


@dataclass(frozen=True)
class Window:
    """A restriction of the snapshot vector.

    Attributes
    ----------
    mask : (n_space,) bool ndarray
        Entries of the data's snapshot vector kept.
    grid : SnapshotGrid
        Layout of the restricted vector.
    weights : (n_keep,) ndarray
        Quadrature weights of the energy inner product on the restricted window.
    """

    mask: np.ndarray
    grid: SnapshotGrid
    weights: np.ndarray

    @property
    def n_space(self) -> int:
        return int(self.mask.sum())

    def restrict(self, V: np.ndarray) -> np.ndarray:
        """Restrict snapshot vectors, time-major ``(..., n_space)`` -> ``(..., n_keep)``."""
        return np.asarray(V)[..., self.mask]


def restrict_window(grid: SnapshotGrid, weights: np.ndarray, x_range: list[float] | None,
                    *, key: str = "control.window") -> Window:
    """The columns of ``grid`` (x its last axis) with x in ``x_range``; None keeps everything.

    Raises ``ValueError`` naming ``key`` if the range holds fewer than two columns of the grid.
    """
    x = np.asarray(grid.coords["x"], dtype=float)
    weights = np.asarray(weights, dtype=float)
    if x_range is None:
        return Window(np.ones(grid.n_space, dtype=bool), grid, weights)
    lo, hi = (float(v) for v in x_range)
    tol = 1e-9 * max(1.0, float(np.abs(x).max()))
    keep = (x >= lo - tol) & (x <= hi + tol)
    if keep.sum() < 2:
        raise ValueError(f"{key}={[lo, hi]} holds {int(keep.sum())} columns of the snapshot window "
                         f"x in [{x[0]:g}, {x[-1]:g}]; choose x_min < x_max inside it")
    shape = (len(grid.components), *grid.shape)
    mask = np.broadcast_to(keep, shape).ravel()
    # trapezoid over the kept columns: rescale the data's x-weights column by column
    scale = np.zeros_like(x)
    scale[keep] = trapezoid_weights(x[keep]) / trapezoid_weights(x)[keep]
    w = (weights.reshape(shape) * scale).ravel()[mask]
    coords = dict(grid.coords)
    coords["x"] = x[keep]
    sub = SnapshotGrid(grid.components, (*grid.shape[:-1], int(keep.sum())), coords)
    return Window(mask, sub, w)
