"""Proper orthogonal decomposition in the energy inner product (§4.2 of [1]).

The method of snapshots (Sirovich 1987) with explicit quadrature weights:
<a, b> = sum_j weights_j a_j b_j  ~  int_{Omega_snap} (u_a u_b + v_a v_b) dx dy.

Algorithm (``compute_pod``):

1. K = X^T W X / m, the m x m correlation matrix of the m snapshots
   (float64, so X may be a float32 memmap larger than memory): over each block of
   ``block`` grid points a partial sum by BLAS syrk over chunks of ``chunk``
   points, the partial sums then added in block order. The chunked and dask
   paths (:mod:`dynobs.pod_chunked`) add in the same order, so that with the same
   ``block`` and ``chunk`` all paths give the same K to the last bit;
2. K v_i = lambda_i v_i, eigenvalues sorted in decreasing order;
3. Phi_i = X v_i / sqrt(m lambda_i), so that <Phi_i, Phi_j> = delta_ij;
4. signs fixed so that the entry of largest magnitude of each mode is
   positive (the convention of scikit-learn's ``svd_flip``), so results repeat.

Projection and reconstruction are Eqs. (4.2a) and (4.2b).

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np
import scipy.linalg as sla

from .checks import require_finite
from .solver.spectral import trapezoid_weights

log = logging.getLogger(__name__)

BACKENDS = ("memory", "dask")  #: ``pod.backend``
METHODS = ("exact", "randomized")  #: ``pod.method``
SCHEDULERS = ("threads", "distributed")  #: ``pod.scheduler``
PRECISIONS = ("float64", "mixed", "float32")  #: ``pod.precision`` of the randomised POD's products


@dataclass
class PODConfig:
    """``pod.*``: which snapshots build the basis and how many modes are kept."""

    n_snap_pod: int = 1500  #: snapshots used to build the basis
    dt: float = 5.0  #: interval between them (a multiple of the data's dt)
    t_start: float = 2500.0  #: time of the first one in the learning run
    k: int = 90  #: modes kept (the observer's order)
    chunk: int = 8192  #: grid points per chunk when accumulating X^T W X
    backend: str = "memory"  #: memory (numpy, one process) | dask (chunked tasks, out of core)
    method: str = "exact"  #: exact (method of snapshots) | randomized (range finder, leading k modes)
    scheduler: str = "threads"  #: dask scheduler: threads (local, pod.workers threads) | distributed
    cluster: Optional[str] = None  #: address of a running dask.distributed scheduler; null: a LocalCluster
    workers: int = 2  #: threads of the local scheduler or of the LocalCluster
    block: int = 131072  #: grid points (time instants when projecting) per partial sum (a dask task)
    oversampling: int = 10  #: randomized: extra columns of the range finder beyond k
    power_iterations: int = 1  #: randomized: subspace iterations with X^T W X
    precision: str = "float64"  #: randomized: float64 | mixed (range finder in float32) | float32 (all)
    seed: int = 0  #: randomized: seed of the Gaussian test matrix
    compare_exact: bool = True  #: randomized: also compute the exact POD and report the error in the metrics

    def validate(self) -> None:
        """Raise ``ValueError`` naming the ``pod.*`` key of an invalid value."""
        require_finite(self, "pod")
        choices = {"backend": BACKENDS, "method": METHODS, "scheduler": SCHEDULERS, "precision": PRECISIONS}
        for key, allowed in choices.items():
            if getattr(self, key) not in allowed:
                raise ValueError(f"pod.{key}={getattr(self, key)!r} is not one of {', '.join(allowed)}")
        for key in ("workers", "block"):
            if getattr(self, key) < 1:
                raise ValueError(f"pod.{key}={getattr(self, key)} must be >= 1")
        if self.oversampling < 0 or self.power_iterations < 0:
            raise ValueError(f"pod.oversampling={self.oversampling} and pod.power_iterations="
                             f"{self.power_iterations} must be >= 0")
        if self.backend != "dask" and (self.scheduler != "threads" or self.cluster is not None):
            raise ValueError(f"pod.scheduler={self.scheduler!r} / pod.cluster={self.cluster!r} need "
                             f"pod.backend=dask (received pod.backend={self.backend!r})")
        if self.cluster is not None and self.scheduler != "distributed":
            raise ValueError(f"pod.cluster={self.cluster!r} needs pod.scheduler=distributed "
                             f"(received {self.scheduler!r})")
        if self.n_snap_pod < 2:
            raise ValueError(f"pod.n_snap_pod={self.n_snap_pod} must be >= 2")
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"pod.dt={self.dt} must be a positive finite interval")
        if not (math.isfinite(self.t_start) and self.t_start >= 0):
            raise ValueError(f"pod.t_start={self.t_start} must be a finite time >= 0")
        if self.k < 1:
            raise ValueError(f"pod.k={self.k} must be >= 1 (the number of POD modes kept)")
        if self.k > self.n_snap_pod:
            raise ValueError(f"pod.k={self.k} exceeds pod.n_snap_pod={self.n_snap_pod}: no more modes than "
                             "snapshots; lower pod.k or raise pod.n_snap_pod")
        if self.chunk < 1:
            raise ValueError(f"pod.chunk={self.chunk} must be >= 1")


@dataclass(frozen=True)
class POD:
    """A POD basis.

    Attributes
    ----------
    modes : ndarray, shape (n_space, k)
        Phi, W-orthonormal: Phi.T @ (weights[:, None] * Phi) = I.
    eigenvalues : ndarray, shape (m,)
        All eigenvalues of the correlation matrix K, decreasing (energy per mode).
    weights : ndarray, shape (n_space,)
    total_energy : float, optional
        Trace of K, when ``eigenvalues`` holds only the leading ones (randomised POD);
        None: the sum of ``eigenvalues``.
    info : mapping
        How it was computed (metrics of :func:`dynobs.pod_run.run_pod`: peak memory,
        the error of a randomised POD); not stored by caches.
    """

    modes: np.ndarray
    eigenvalues: np.ndarray
    weights: np.ndarray
    total_energy: float | None = None
    info: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)

    @property
    def k(self) -> int:
        return self.modes.shape[1]

    def energy_fraction(self, n: int) -> float:
        """Fraction of the snapshot energy in the first ``n`` modes."""
        lam = np.clip(self.eigenvalues, 0.0, None)
        total = lam.sum() if self.total_energy is None else self.total_energy
        return float(lam[:n].sum() / total)

    def truncate(self, k: int) -> POD:
        if k > self.k:
            raise ValueError(f"pod.k={k} exceeds the {self.k} modes computed")
        return POD(self.modes[:, :k], self.eigenvalues, self.weights, self.total_energy, self.info)


def check_inputs(weights: np.ndarray, n_space: int, m: int, k: int) -> np.ndarray:
    """The quadrature weights as floats, checked against ``n_space`` points, and ``k`` against ``m`` snapshots.

    Raises ``ValueError`` for weights of the wrong shape, negative, non-finite or all zero, or k
    outside [1, m]. A zero weight leaves a point out of the inner product (a masked PIV vector).
    """
    weights = np.asarray(weights, dtype=float)
    if weights.shape != (n_space,):
        raise ValueError(f"weights have shape {weights.shape}, expected ({n_space},)")
    if not np.all(np.isfinite(weights)) or np.any(weights < 0) or not np.any(weights > 0):
        raise ValueError("POD quadrature weights must be finite and >= 0 (0: a point left out, e.g. a masked "
                         "vector), some of them positive")
    if not 1 <= k <= m:
        raise ValueError(f"pod.k={k} must lie in [1, {m}] (the number of snapshots pod.n_snap_pod)")
    return weights


def compute_pod(
    X: np.ndarray,
    weights: np.ndarray,
    k: int,
    *,
    chunk: int = 8192,
    block: int = 131072,
    n_keep: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> POD:
    """POD of the snapshot matrix by the method of snapshots.

    Parameters
    ----------
    X : ndarray, shape (n_space, m)
        Snapshots as columns (a transposed memmap is fine; read in row chunks).
    weights : ndarray, shape (n_space,)
        Quadrature weights of the energy inner product (>= 0; 0 leaves a point out).
    k : int
        Number of modes returned; 1 <= k <= m.
    chunk : int
        Rows of ``X`` per syrk (and per product of the modes).
    block : int
        Rows of ``X`` per partial sum of K (``pod.block``: a dask task's rows).
    n_keep : int, optional
        Return up to ``n_keep`` >= k modes, as many as are numerically
        non-zero (so that a cache can serve later requests for larger k).
    progress : callable(n_rows_done), optional

    Returns
    -------
    POD

    Raises
    ------
    ValueError
        If shapes disagree, weights are negative or all zero, or k is out of range.
    """
    n_space, m = X.shape
    weights = check_inputs(weights, n_space, m, k)
    if block < 1 or chunk < 1:
        raise ValueError(f"pod.block={block} and pod.chunk={chunk} must be >= 1")
    sw = np.sqrt(weights)
    K = np.zeros((m, m))
    for b0, b1 in _bounds(n_space, block):
        Kb = np.zeros((m, m))  # the block's partial sum, as one dask task forms it
        for i, j in _bounds(b1 - b0, chunk, b0):
            Xc = np.asarray(X[i:j], dtype=np.float64) * sw[i:j, None]
            # Kb += Xc^T Xc, upper triangle only (BLAS syrk)
            Kb = sla.blas.dsyrk(1.0, Xc, beta=1.0, c=Kb, trans=1, lower=0, overwrite_c=1)
            if progress is not None:
                progress(j - i)
        K += Kb
    K = np.triu(K) + np.triu(K, 1).T
    K /= m
    lam, T = modes_from_gram(K, k, n_keep)
    k = T.shape[1]
    Phi = np.empty((n_space, k))
    for b0, b1 in _bounds(n_space, block):
        for i, j in _bounds(b1 - b0, chunk, b0):
            Phi[i:j] = np.asarray(X[i:j], dtype=np.float64) @ T
    return POD(fix_signs(Phi), lam, weights)


def _bounds(n: int, step: int, start: int = 0) -> list[tuple[int, int]]:
    """(i, j) bounds of ``step``-long pieces of [start, start + n)."""
    return [(start + i, start + min(i + step, n)) for i in range(0, n, step)]


def projection_step(n_space: int) -> int:
    """Snapshots per product in the projection (~128 MB of float64 of them): the in-memory and
    the chunked projection use the same, so that their coefficients agree to the last bit."""
    return max(1, 2**24 // n_space)


def modes_from_gram(K: np.ndarray, k: int, n_keep: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Steps 2-3 of :func:`compute_pod`: eigenvalues of K and the map T with Phi = X T.

    Parameters
    ----------
    K : ndarray, shape (m, m)
        The symmetric correlation matrix X^T W X / m.
    k, n_keep : int
        As in :func:`compute_pod`.

    Returns
    -------
    lam : ndarray, shape (m,)
        All eigenvalues, decreasing.
    T : ndarray, shape (m, k')
        V_i / sqrt(m lambda_i) for the k' >= k modes kept.
    """
    m = K.shape[0]
    lam, V = np.linalg.eigh(K)
    order = np.argsort(lam)[::-1]
    lam, V = lam[order], V[:, order]
    if lam[k - 1] <= lam[0] * 1e-13:
        raise ValueError(
            f"pod.k={k} exceeds the numerical rank of the snapshots "
            f"(eigenvalue {k} is {lam[k - 1]:.3g} against {lam[0]:.3g} for the first); lower pod.k"
        )
    if n_keep is not None and n_keep > k:
        rank = int(np.sum(lam > lam[0] * 1e-13))
        k = max(k, min(n_keep, rank, m))
    return lam, V[:, :k] / np.sqrt(m * lam[:k])  # step 3: Phi = X T


def fix_signs(Phi: np.ndarray, chunk: int = 8192) -> np.ndarray:
    """Step 4 of :func:`compute_pod`: each mode's entry of largest magnitude made positive (in place).

    The entry is searched ``chunk`` rows at a time (no copy of ``Phi``); of equal magnitudes the
    first wins, as in one ``argmax`` over the whole column.
    """
    cols = np.arange(Phi.shape[1])
    best, sign = np.full(Phi.shape[1], -1.0), np.ones(Phi.shape[1])
    for i in range(0, Phi.shape[0], chunk):
        a = np.abs(Phi[i : i + chunk])
        j = np.argmax(a, axis=0)
        new = a[j, cols] > best
        best[new] = a[j, cols][new]
        sign[new] = np.sign(Phi[i + j[new], cols[new]])
    Phi *= sign
    return Phi


def project(pod: POD, V: np.ndarray) -> np.ndarray:
    """POD coefficients y_i = <Phi_i, V> (Eq. 4.2a).

    Parameters
    ----------
    V : ndarray, shape (n_space,) or (n_space, n_time)

    Returns
    -------
    Y : ndarray, shape (k,) or (k, n_time)
    """
    WPhi = pod.modes * pod.weights[:, None]
    if V.ndim == 1:
        return WPhi.T @ np.asarray(V, dtype=float)
    Y = np.empty((pod.k, V.shape[1]))
    step = projection_step(V.shape[0])
    for j in range(0, V.shape[1], step):  # column chunks: contiguous for time-major storage
        Y[:, j : j + step] = WPhi.T @ np.asarray(V[:, j : j + step], dtype=np.float64)
    return Y


def reconstruct(pod: POD, Y: np.ndarray) -> np.ndarray:
    """Field from coefficients, V' = sum_i Phi_i y_i (Eq. 4.2b); Y (k,) or (k, n_time)."""
    return pod.modes[:, : Y.shape[0]] @ Y


def local_energy(grid, weights: np.ndarray, mode: np.ndarray) -> np.ndarray:
    """Local kinetic energy E_y(x) = int (u^2 + v^2) dy of a field (Fig. 12 of [1]).

    Computed from the quadrature weights, per unit length in x: the weighted
    squares are summed over components and every axis but the last (x) and
    divided by the x-extent (trapezoidal weight) of each column. ``grid`` is a
    :class:`dynobs.data.SnapshotGrid` with an ``"x"`` coordinate (last axis).
    """
    dx = trapezoid_weights(grid.coords["x"])
    e = grid.to_fields(weights * mode**2)  # (n_comp, ..., nx)
    return e.sum(axis=tuple(range(e.ndim - 1))) / dx


def first_mode_at(grid, pod: POD, x0: float, threshold: float = 0.05) -> int | None:
    """First mode (1-based) whose local energy at x0 exceeds ``threshold`` of its maximum.

    Quantifies Fig. 12 of [1]: the most energetic modes live downstream and
    only higher modes reach an upstream sensor.
    """
    x = grid.coords["x"]
    if not x[0] <= x0 <= x[-1]:
        return None
    j = int(np.argmin(np.abs(x - x0)))
    for i in range(pod.k):
        e = local_energy(grid, pod.weights, pod.modes[:, i])
        if e[j] > threshold * e.max():
            return i + 1
    return None
