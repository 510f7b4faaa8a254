"""POD over a chunked snapshot store, never holding the snapshots in memory (§4.2 of [1]).

The snapshots come from any 2-D array that can be sliced: a zarr array, a dask array, a
numpy memmap or an in-memory array, time-major ``(n_time, n_space)`` (the layout of a
dataset store) or space-major ``(n_space, n_time)`` (``layout="space"``). The work is
cut into tasks over blocks of ``block`` grid points (``block`` time instants for the
projection); a *runner* executes a batch of tasks at a time: :class:`SerialRunner` here,
or a dask scheduler (:class:`dynobs.pod_dask.DaskRunner`: local threads or a
``dask.distributed`` cluster). A batch is what a progress bar counts and what bounds
the memory: ``2 * n_workers`` blocks in flight.

Exact POD (:func:`compute_pod_chunked`), the algorithm of :func:`dynobs.pod.compute_pod`:

1. K = X^T W X / m accumulated block by block in space (each task: dsyrk over chunks of
   ``chunk`` grid points, float64), the partial sums added in block order: the
   operations of the in-memory path in its order, so K is the same to the last bit;
2. eigenpairs of K and signs exactly as :func:`dynobs.pod.modes_from_gram` and
   :func:`dynobs.pod.fix_signs`;
3. Phi = X T, block by block in space.

Randomised POD (:func:`randomized_pod`), Halko, Martinsson & Tropp (2011) Alg. 4.4 on
A = W^{1/2} X (n_space x m) with l = k + oversampling columns, in O(n_space m l):

1. Y = A^T Omega (m x l), Omega Gaussian, drawn block by block from seeds of ``rng``;
   Q = qr(Y);
2. ``power_iterations`` times: Y = A^T (A Q), Q = qr(Y) (one pass over the data each);
3. Rayleigh-Ritz in one more pass, which also gives the modes' data: P = A Q
   (n_space x l, kept), G = P^T P / m = Q^T K Q (summed block by block), G = U diag(lambda) U^T;
4. time eigenvectors V = Q U, modes Phi = W^{-1/2} P U diag(m lambda)^{-1/2}, signs as step 2.

Steps 1-2 only find a subspace: they may run in single precision (``precision``), whose
rounding perturbs the subspace and so the Ritz values only to second order.

Projection (:func:`project_chunked`): Y = Phi^T W V (Eq. 4.2a) block by block in time.

References
----------
[1] Guzmán Iñigo, Sipp & Schmid, J. Fluid Mech. (2014).
Halko, Martinsson & Tropp, SIAM Review 53 (2011), "Finding structure with randomness".
"""

from __future__ import annotations

import logging
import mmap
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla

from .pod import POD, check_inputs, fix_signs, modes_from_gram, projection_step

log = logging.getLogger(__name__)

Progress = Callable[[int], None] | None


# ---- sources and blocks --------------------------------------------------------------------------


class MemmapSource:
    """A contiguous memmap (or view of one), read by ``os.preadv`` into fresh arrays.

    Blocks are read from the file into memory that is freed with the block, so the
    process' resident memory stays that of the blocks in flight (pages of a mapping
    would stay resident); it pickles as the file name and offset, for tasks sent to
    other processes.
    """

    def __init__(self, mm: np.memmap) -> None:
        root = mm
        while isinstance(root.base, np.ndarray):
            root = root.base
        if getattr(root, "filename", None) is None or not (mm.flags.c_contiguous or mm.flags.f_contiguous):
            raise ValueError(f"not a contiguous view of a file-backed memmap: shape {mm.shape}, strides {mm.strides}")
        self.filename, self.dtype = str(root.filename), mm.dtype
        self.offset = int(root.offset) + (mm.ctypes.data - root.ctypes.data)
        self.shape, self.ndim = tuple(mm.shape), mm.ndim
        self.order = "C" if mm.flags.c_contiguous or mm.ndim < 2 else "F"

    def __getitem__(self, key: Any) -> np.ndarray:
        if self.ndim != 2 or not (isinstance(key, tuple) and len(key) == 2 and all(isinstance(k, slice) for k in key)):
            mm = np.memmap(self.filename, self.dtype, "r", self.offset, self.shape, self.order)
            return np.array(mm[key])
        if self.order == "F":  # the transpose of a C-ordered (n1, n0) file
            return self._read_c(self.shape[::-1], key[1], key[0]).T
        return self._read_c(self.shape, key[0], key[1])

    def _read_c(self, shape: tuple[int, int], rows: slice, cols: slice) -> np.ndarray:
        r = range(*rows.indices(shape[0]))
        c0, c1, step = cols.indices(shape[1])
        if step != 1:
            return self._read_c(shape, rows, slice(c0, c1))[:, ::step]
        out = np.empty((len(r), max(c1 - c0, 0)), self.dtype)
        size = self.dtype.itemsize
        fd = os.open(self.filename, os.O_RDONLY)
        try:
            for i, row in enumerate(r):
                want = out[i].nbytes
                if os.preadv(fd, [memoryview(out[i]).cast("B")], self.offset + (row * shape[1] + c0) * size) != want:
                    raise OSError(f"short read from {self.filename} (row {row})")
        finally:
            os.close(fd)
        return out


def as_source(snapshots: Any) -> Any:
    """The array tasks read from: a memmap wrapped in :class:`MemmapSource`, others as they are."""
    if isinstance(snapshots, np.memmap) and (snapshots.flags.c_contiguous or snapshots.flags.f_contiguous):
        return MemmapSource(snapshots)
    return snapshots


@dataclass(frozen=True)
class Block:
    """A lazy block ``source[rows, cols]`` of the time-major matrix (read inside a task)."""

    source: Any
    rows: slice
    cols: slice
    space_major: bool  #: source is (n_space, n_time): read source[cols, rows].T

    def read(self) -> np.ndarray:
        if self.space_major:
            return np.asarray(self.source[self.cols, self.rows]).T
        return np.asarray(self.source[self.rows, self.cols])


def _is_dask(x: Any) -> bool:
    return hasattr(x, "dask") and hasattr(x, "chunks")


def _block(source: Any, rows: slice, cols: slice, space_major: bool) -> Any:
    """A block argument of a task: a dask array slice (the runner computes it as a dependency),
    an in-memory slice (pickled alone), or a :class:`Block` read inside the task."""
    if _is_dask(source) or (isinstance(source, np.ndarray) and not isinstance(source, np.memmap)):
        return source[cols, rows].T if space_major else source[rows, cols]
    return Block(source, rows, cols, space_major)


def _read(b: Any) -> np.ndarray:
    return b.read() if isinstance(b, Block) else np.asarray(b)


def snapshot_shape(snapshots: Any, layout: str) -> tuple[int, int]:
    """(n_time, n_space) of ``snapshots`` in ``layout`` ("time": (n_time, n_space); "space": transposed)."""
    if layout not in ("time", "space"):
        raise ValueError(f"layout={layout!r} is not one of time, space")
    if len(snapshots.shape) != 2:
        raise ValueError(f"snapshots must be 2-D (n_time, n_space) or (n_space, n_time), "
                         f"received shape {tuple(snapshots.shape)}")
    n0, n1 = (int(n) for n in snapshots.shape)
    return (n0, n1) if layout == "time" else (n1, n0)


def _slices(n: int, step: int) -> list[slice]:
    return [slice(i, min(i + step, n)) for i in range(0, n, step)]


# ---- runners ------------------------------------------------------------------------------------


class SerialRunner:
    """Runs the tasks of a batch one after the other in this process."""

    n_workers = 1

    def map(self, fn: Callable[..., Any], args: Sequence[tuple]) -> list[Any]:
        return [fn(*(_read(a) if isinstance(a, Block) else a for a in arg)) for arg in args]


def _batches(items: list, runner: Any) -> list[list]:
    n = 2 * max(1, int(runner.n_workers))
    return [items[i : i + n] for i in range(0, len(items), n)]


# ---- the tasks (pure functions of one block) -------------------------------------------------------


def _weighted(B: np.ndarray, sw: np.ndarray) -> np.ndarray:
    """float64 W^{1/2}-weighted copy of a time-major block (m, c) (as the in-memory path rounds)."""
    return np.asarray(B, dtype=np.float64) * sw


def gram_task(B: Any, sw: np.ndarray, chunk: int) -> np.ndarray:
    """Upper triangle of sum over the block's columns of (W^{1/2} B)(W^{1/2} B)^T, shape (m, m)."""
    B = _read(B)
    K = np.zeros((B.shape[0], B.shape[0]))
    for c in _slices(B.shape[1], chunk):
        Bs = _weighted(B[:, c], sw[c])
        if Bs.flags.f_contiguous:  # K += Bs Bs^T without a transposing copy
            K = sla.blas.dsyrk(1.0, Bs, beta=1.0, c=K, trans=0, lower=0, overwrite_c=1)
        else:
            K = sla.blas.dsyrk(1.0, Bs.T, beta=1.0, c=K, trans=1, lower=0, overwrite_c=1)
    return K


def modes_task(B: Any, T: np.ndarray, chunk: int) -> np.ndarray:
    """Rows of Phi = X T for the block's grid points, shape (c, k)."""
    B = _read(B)
    out = np.empty((B.shape[1], T.shape[1]))
    for c in _slices(B.shape[1], chunk):
        out[c] = np.asarray(B[:, c], dtype=np.float64).T @ T
    return out


def _cast(B: np.ndarray, dtype: Any) -> np.ndarray:
    return np.asarray(B, dtype=dtype)


def sketch_task(B: Any, sw: np.ndarray, seed: int, l: int, chunk: int, dtype: Any = np.float64
                ) -> tuple[np.ndarray, float]:
    """(W^{1/2} B) Omega_b with a Gaussian Omega_b (c x l) of its own seed, and ||W^{1/2} B||_F^2.

    The products in ``dtype`` (float32: single-precision BLAS), their sums over chunks in float64.
    """
    B = _read(B)
    Omega = np.random.default_rng(seed).standard_normal((B.shape[1], l), dtype=dtype) * sw[:, None].astype(dtype)
    Y, energy = np.zeros((B.shape[0], l)), 0.0
    for c in _slices(B.shape[1], chunk):
        Bc = _cast(B[:, c], dtype)
        Y += Bc @ Omega[c]
        energy += float(np.einsum("ij,ij->j", Bc, Bc).astype(np.float64) @ sw[c] ** 2)
    return Y, energy


def power_task(B: Any, sw: np.ndarray, Q: np.ndarray, chunk: int, dtype: Any = np.float64) -> np.ndarray:
    """(W^{1/2} B)(W^{1/2} B)^T Q, shape (m, l): the block's part of m K Q (products in ``dtype``)."""
    B = _read(B)
    QT, w = np.ascontiguousarray(Q.T, dtype=dtype), (sw**2).astype(dtype)
    Y = np.zeros(Q.shape)
    for c in _slices(B.shape[1], chunk):
        Bc = _cast(B[:, c], dtype)
        Y += Bc @ ((QT @ Bc).T * w[c, None])  # Q^T B_c: the faster layout of the product
    return Y


def ritz_task(B: Any, sw: np.ndarray, Q: np.ndarray, chunk: int, dtype: Any = np.float64,
              keep: Any = np.float64) -> tuple[np.ndarray, np.ndarray]:
    """P_b = (W^{1/2} B)^T Q, shape (c, l), the block's rows of A Q (products in ``dtype``, returned
    as ``keep``), and P_b^T P_b in float64 (its part of m Q^T K Q)."""
    B = _read(B)
    Q = Q.astype(dtype, copy=False)
    QT = np.ascontiguousarray(Q.T) if dtype == np.float32 else None  # sgemm is faster as Q^T B_c
    P, G = np.empty((B.shape[1], Q.shape[1]), keep), np.zeros((Q.shape[1], Q.shape[1]))
    for c in _slices(B.shape[1], chunk):
        Bc = _cast(B[:, c], dtype)
        Pc = (Bc.T @ Q if QT is None else (QT @ Bc).T) * sw[c, None].astype(dtype)
        P[c] = Pc
        Pc = Pc.astype(np.float64, copy=False)
        G += Pc.T @ Pc
    return P, G


def project_task(B: Any, WPhi: np.ndarray, rows: int) -> np.ndarray:
    """Coefficients of the block's snapshots, (W Phi)^T B^T, shape (k, t), ``rows`` snapshots at a time."""
    B = _read(B)
    Y = np.empty((WPhi.shape[1], B.shape[0]))
    for r in _slices(B.shape[0], rows):
        Y[:, r] = WPhi.T @ np.asarray(B[r], dtype=np.float64).T
    return Y


# ---- the drivers ----------------------------------------------------------------------------------


def _check(snapshots: Any, weights: np.ndarray, k: int, layout: str, rows: slice | None):
    n_time, n_space = snapshot_shape(snapshots, layout)
    rows = slice(0, n_time) if rows is None else rows
    m = len(range(*rows.indices(n_time)))
    weights = check_inputs(weights, n_space, m, k)
    return rows, m, n_space, weights


def _space_pass(runner, fn, source, rows, n_space, block, space_major, extra, progress,
                into: np.ndarray | None = None, collect: Callable[[slice, Any], None] | None = None) -> list:
    """Run ``fn(block, *extra(cols))`` over the space blocks, a batch at a time: the results in
    order, written into the rows ``cols`` of ``into`` as each batch returns (no second copy),
    or handed to ``collect(cols, result)``."""
    out = []
    for batch in _batches(_slices(n_space, block), runner):
        res = runner.map(fn, [(_block(source, rows, c, space_major), *extra(c)) for c in batch])
        if into is None and collect is None:
            out += res
        else:
            for c, r in zip(batch, res):
                if collect is not None:
                    collect(c, r)
                else:
                    into[c] = r
        if progress is not None:
            progress(sum(c.stop - c.start for c in batch))
    return out


def compute_gram(snapshots: Any, weights: np.ndarray, *, layout: str = "time", rows: slice | None = None,
                 block: int = 131072, chunk: int = 8192, runner: Any = None, progress: Progress = None) -> np.ndarray:
    """K = X^T W X / m (step 1), accumulated block by block in space; shape (m, m)."""
    rows, m, n_space, weights = _check(snapshots, weights, 1, layout, rows)
    runner, source, sw = runner or SerialRunner(), as_source(snapshots), np.sqrt(weights)
    K = np.zeros((m, m))
    for batch in _batches(_slices(n_space, block), runner):
        for part in runner.map(gram_task, [(_block(source, rows, c, layout == "space"), sw[c], chunk)
                                           for c in batch]):
            K += part
        if progress is not None:
            progress(sum(c.stop - c.start for c in batch))
    K = np.triu(K) + np.triu(K, 1).T
    return K / m


def compute_pod_chunked(snapshots: Any, weights: np.ndarray, k: int, *, layout: str = "time",
                        rows: slice | None = None, block: int = 131072, chunk: int = 8192,
                        n_keep: int | None = None, runner: Any = None, progress: Progress = None) -> POD:
    """Exact POD by the method of snapshots over a chunked store (steps 1-3 of the module).

    Parameters
    ----------
    snapshots : array-like, shape (n_time, n_space) or (n_space, n_time)
        zarr / dask / memmap / numpy array of snapshots, float32 or float64.
    weights : ndarray, shape (n_space,)
        Quadrature weights of the energy inner product (all > 0).
    k, n_keep : int
        As in :func:`dynobs.pod.compute_pod`.
    layout : {"time", "space"}
        "time": ``snapshots`` is (n_time, n_space); "space": (n_space, n_time).
    rows : slice, optional
        The snapshots (time instants) that build the basis; all by default.
    block, chunk : int
        Grid points per task, and per dsyrk call inside a task.
    runner : SerialRunner or DaskRunner, optional
    progress : callable(n_grid_points_done), optional
        Called after each batch of blocks, in each of the two passes.

    Returns
    -------
    POD
        The same basis as :func:`dynobs.pod.compute_pod` on the same snapshots, to rounding.
    """
    rows, m, n_space, weights = _check(snapshots, weights, k, layout, rows)
    runner = runner or SerialRunner()
    K = compute_gram(snapshots, weights, layout=layout, rows=rows, block=block, chunk=chunk, runner=runner,
                     progress=progress)
    lam, T = modes_from_gram(K, k, n_keep)
    del K
    Phi = np.empty((n_space, T.shape[1]))
    _space_pass(runner, modes_task, as_source(snapshots), rows, n_space, block, layout == "space",
                lambda c: (T, chunk), progress, into=Phi)
    return POD(fix_signs(Phi), lam, weights)


_DTYPES = {"float64": (np.float64, np.float64, np.float64), "mixed": (np.float32, np.float64, np.float32),
           "float32": (np.float32, np.float32, np.float32)}  #: ``pod.precision``: range finder, Ritz, A Q kept


def randomized_pod(snapshots: Any, weights: np.ndarray, k: int, *, rng: np.random.Generator,
                   oversampling: int = 10, power_iterations: int = 1, precision: str = "float64",
                   layout: str = "time", rows: slice | None = None, block: int = 131072, chunk: int = 8192,
                   runner: Any = None, progress: Progress = None) -> POD:
    """Leading ``k`` POD modes by a randomised range finder in the energy inner product.

    Halko-Martinsson-Tropp with ``power_iterations`` subspace iterations on
    A = W^{1/2} X (steps 1-4 of the module): 2 + ``power_iterations`` passes over the
    data and O(n_space m l) flops, l = k + ``oversampling``, against O(n_space m^2) for
    the exact POD. The relative error of lambda_i falls like
    (lambda_{l+1} / lambda_i)^(2 power_iterations + 1): the oversampling and the power
    iterations are chosen from the gap of the spectrum after mode k.

    Parameters
    ----------
    rng : numpy.random.Generator
        Draws one seed per space block (the test matrix is the same whatever the runner).
    precision : {"float64", "mixed", "float32"}
        Of the products (their sums over chunks and blocks are always float64).
        "mixed": the range finder (steps 1-2) in single precision, which perturbs only the
        subspace (the Ritz values' error is of second order in it, ~ u^2 (lambda_1 /
        lambda_k)^2, u = 6e-8), the Rayleigh-Ritz products (step 3) in double, A Q kept in
        single precision (half the memory; the modes to ~u, well inside their error against
        the exact modes); "float32": all in single precision (the Ritz values then carry a
        rounding error of order u relative).
    Others as :func:`compute_pod_chunked`.

    Returns
    -------
    POD
        ``k`` modes; ``eigenvalues`` holds the l Ritz values (the leading ones are the
        estimates of lambda_1..lambda_k) and ``total_energy`` the trace of K.
    """
    if precision not in _DTYPES:
        raise ValueError(f"pod.precision={precision!r} is not one of {', '.join(_DTYPES)}")
    finder, ritz, kept = _DTYPES[precision]
    rows, m, n_space, weights = _check(snapshots, weights, k, layout, rows)
    runner, source, sw = runner or SerialRunner(), as_source(snapshots), np.sqrt(weights)
    space_major = layout == "space"
    l = min(k + oversampling, m)
    cols = _slices(n_space, block)
    seeds = dict(zip((c.start for c in cols), rng.integers(0, 2**63 - 1, size=len(cols)).tolist()))
    Y, energy = np.zeros((m, l)), [0.0]

    def add_sketch(c: slice, part: tuple[np.ndarray, float]) -> None:  # summed as each batch returns
        Y[...] += part[0]
        energy[0] += part[1]

    def add(c: slice, part: np.ndarray) -> None:
        Y[...] += part

    _space_pass(runner, sketch_task, source, rows, n_space, block, space_major,
                lambda c: (sw[c], seeds[c.start], l, chunk, finder), progress, collect=add_sketch)
    trace = energy[0] / m
    for _ in range(power_iterations):
        Q = np.linalg.qr(Y)[0]
        Y[...] = 0.0
        _space_pass(runner, power_task, source, rows, n_space, block, space_major,
                    lambda c: (sw[c], Q, chunk, finder), progress, collect=add)
    Q = np.linalg.qr(Y)[0]
    # A Q in an anonymous mapping, so that its pages can be given back as the modes are formed
    row = l * np.dtype(kept).itemsize
    area = mmap.mmap(-1, max(n_space * row, 1))
    P = np.frombuffer(area, dtype=kept, count=n_space * l).reshape(n_space, l)
    G = np.zeros((l, l))

    def keep(c: slice, part: tuple[np.ndarray, np.ndarray]) -> None:
        P[c] = part[0]
        G[...] += part[1]

    _space_pass(runner, ritz_task, source, rows, n_space, block, space_major,
                lambda c: (sw[c], Q, chunk, ritz, kept), progress, collect=keep)
    G /= m  # Q^T K Q
    lam, U = np.linalg.eigh((G + G.T) / 2)
    order = np.argsort(lam)[::-1]
    lam, U = lam[order], U[:, order]
    if lam[k - 1] <= lam[0] * 1e-13:
        raise ValueError(f"pod.k={k} exceeds the numerical rank of the snapshots (Ritz value {k} is "
                         f"{lam[k - 1]:.3g} against {lam[0]:.3g} for the first); lower pod.k")
    R = U[:, :k] / np.sqrt(m * lam[:k])
    Phi = np.empty((n_space, k))  # its pages are taken as P's are given back
    given = 0
    for c in _slices(n_space, 8192):  # Phi = W^{-1/2} P R
        PR = P[c].astype(np.float64, copy=False) @ R
        Phi[c] = np.divide(PR, sw[c, None], out=np.zeros_like(PR), where=sw[c, None] > 0)  # 0: a point left out
        done = c.stop * row // mmap.PAGESIZE * mmap.PAGESIZE
        if hasattr(area, "madvise") and done > given:  # Linux: those rows of A Q are not read again
            area.madvise(mmap.MADV_DONTNEED, given, done - given)
            given = done
    del P
    area.close()
    return POD(fix_signs(Phi), lam, weights, total_energy=float(trace))


def project_chunked(pod: POD, snapshots: Any, *, layout: str = "time", block: int = 256, runner: Any = None,
                    progress: Progress = None) -> np.ndarray:
    """POD coefficients Y = Phi^T W V of every snapshot (Eq. 4.2a), block by block in time.

    Parameters
    ----------
    snapshots : array-like, shape (n_time, n_space) or (n_space, n_time)
    block : int
        Snapshots per task (rounded to a multiple of :func:`dynobs.pod.projection_step`, the
        snapshots per product, so that the coefficients are those of :func:`dynobs.pod.project`
        to the last bit).

    Returns
    -------
    Y : ndarray, shape (k, n_time)
    """
    n_time, n_space = snapshot_shape(snapshots, layout)
    if n_space != pod.modes.shape[0]:
        raise ValueError(f"snapshots hold {n_space} values each, the modes {pod.modes.shape[0]}")
    runner, source = runner or SerialRunner(), as_source(snapshots)
    WPhi = pod.modes * pod.weights[:, None]
    everything = slice(0, n_space)
    step = projection_step(n_space)
    block = max(1, block // step) * step
    out = []
    for batch in _batches(_slices(n_time, block), runner):
        out += runner.map(project_task, [(_block(source, r, everything, layout == "space"), WPhi, step)
                                         for r in batch])
        if progress is not None:
            progress(sum(r.stop - r.start for r in batch))
    return np.concatenate(out, axis=1)


# ---- accuracy and memory --------------------------------------------------------------------------


def compare_pod(approx: POD, exact: POD, k: int) -> dict[str, float]:
    """Error of a POD against the exact one over the leading ``k`` modes.

    Returns ``eig_rel_err_max`` (max_i |lambda~_i - lambda_i| / lambda_i), ``mode_err_max``
    (max_i ||Phi~_i - Phi_i||_W after the sign convention; large inside near-degenerate
    pairs, which may rotate) and ``subspace_sin`` (sine of the largest principal angle
    between the two k-dimensional W-orthonormal mode spaces).
    """
    lam_a, lam_e = approx.eigenvalues[:k], exact.eigenvalues[:k]
    sw = np.sqrt(exact.weights)[:, None]
    A, E = approx.modes[:, :k] * sw, exact.modes[:, :k] * sw
    s = np.linalg.svd(E.T @ A, compute_uv=False)
    return {
        "eig_rel_err_max": float(np.max(np.abs(lam_a - lam_e) / lam_e)),
        "mode_err_max": float(np.max(np.linalg.norm(A - E, axis=0))),
        "subspace_sin": float(np.sqrt(max(0.0, 1.0 - np.min(s) ** 2))),
    }
