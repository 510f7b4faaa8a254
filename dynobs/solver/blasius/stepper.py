"""How to step: Crank--Nicolson for M psi' = L psi + f(t), factored once.

Scheme
------
With A = M - (dt/2) L, factored once, the Crank--Nicolson step is

    A psi^{k+1} = (M + dt/2 L) psi^k + dt f^{k+1/2}
    <=>  psi^{k+1} = A^{-1} (2 M psi^k + dt f^{k+1/2}) - psi^k,

so each step costs one back-substitution and one cheap Kronecker-structured
product M psi (no product with L). Inputs (noise w, control u) are held constant on
each sampling interval (zero-order hold), so f^{k+1/2} is exact for them. The scheme
is second order and A-stable; its only effect on a harmonic of frequency omega is
the frequency warping omega -> (2/dt) tan(omega dt/2) (relative 5e-5 at omega = 0.05,
dt = 0.5).

Factorisation
-------------
Grouping four x-columns (4 n_y unknowns) makes the operator block-tridiagonal; the
two-sided block Thomas algorithm (:class:`BlockTridiagLU`: eliminated from both ends
towards the middle group, dense D_p^{-1} stored) reads 3 dense blocks per group and
solve, the same bytes as LAPACK's banded LU but with one matrix product per block
instead of 4 n_y rank-one updates: about 2x faster than ``dgbtrs`` for one
right-hand side and far faster for several. Its two halves are independent until they
meet, so two threads solve them at once (``solver.threads``; the same bits with one
or two). Partial pivoting happens inside the diagonal blocks only.

Frequency responses (L - i omega M) psi_hat = -F and shift-invert eigenvalue scans
(:mod:`dynobs.stability.verify`) use :func:`factor_combination`: the same block-banded
storage in complex arithmetic (``zgbtrf``).
"""

from __future__ import annotations

import logging
import mmap
import multiprocessing as mp
import os
import signal
import sys
import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lapack

from .operators import BlasiusSystem, blocks_to_band

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class BandLU:
    """LU factors of a banded matrix in LAPACK storage.

    Attributes
    ----------
    lu : (2 kl + ku + 1, n) ndarray
    piv : (n,) int ndarray
    kl, ku : int
    """

    lu: NDArray
    piv: NDArray
    kl: int
    ku: int

    @property
    def nbytes(self) -> int:
        """Bytes of the factor touched by one solve (rows kl.. of the storage, L and U)."""
        return int(self.lu.nbytes)

    def solve(self, b: NDArray) -> NDArray:
        """Solve A x = b for b of shape (n,) or (n, k)."""
        f = lapack.zgbtrs if np.iscomplexobj(self.lu) else lapack.dgbtrs
        bb = b if b.ndim == 2 else b[:, None]
        if np.iscomplexobj(self.lu) and not np.iscomplexobj(bb):
            bb = bb.astype(complex)
        x, info = f(self.lu, self.kl, self.ku, bb, self.piv)
        if info != 0:  # pragma: no cover
            raise RuntimeError(f"gbtrs failed with info={info}")
        return x if b.ndim == 2 else x[:, 0]


def factor_combination(system: BlasiusSystem, a_m: complex, a_l: complex) -> BandLU:
    """LU of a_m M + a_l L (real if both coefficients are real)."""
    cplx = np.iscomplexobj(a_m) or np.iscomplexobj(a_l) or isinstance(a_m, complex) \
        or isinstance(a_l, complex)
    dtype = complex if cplx else float
    kl = ku = system.bandwidth
    blocks = a_m * system.blocks_M.astype(dtype) + a_l * system.blocks_L.astype(dtype)
    ab = blocks_to_band(blocks, kl, ku)
    del blocks
    t0 = time.perf_counter()
    f = lapack.zgbtrf if cplx else lapack.dgbtrf
    lu, piv, info = f(ab, kl, ku, overwrite_ab=1)
    if info != 0:
        raise RuntimeError(f"gbtrf: matrix is singular (info={info}); check the grid config")
    log.info("banded LU n=%d kl=%d: %.1f s, %.0f MB", lu.shape[1], kl,
             time.perf_counter() - t0, lu.nbytes / 1e6)
    return BandLU(lu=lu, piv=piv, kl=kl, ku=ku)


class BlockTridiagLU:
    """Two-sided block Thomas factorisation of a block-banded operator (x-offsets -4..4).

    Four x-columns form a group (block size B = 4 n_y), so the operator is block-tridiagonal
    in the P groups. Groups 0..m-1 are eliminated downwards from the first and groups
    m+1..P-1 upwards from the last; the two meet at m = P // 2 (a "twisted" factorisation):

        top     L_p = A_{p,p-1} D_{p-1}^{-1},  D_p = A_pp - L_p A_{p-1,p}       (p = 1..m-1)
        bottom  U_p = A_{p,p+1} D_{p+1}^{-1},  D_p = A_pp - U_p A_{p+1,p}       (p = P-2..m+1)
        middle  D_m = A_mm - L_m A_{m-1,m} - U_m A_{m+1,m}

    with the dense D_p^{-1} stored. A solve is two independent halves (each a forward and a
    back substitution over its own groups, reading its half of the factor) joined by one block
    product at the middle, so with ``threads=2`` the halves run at once and each core reads
    half of the factor per solve: the solve is bound by memory bandwidth, which two cores
    double here (``benchmarks/bench_solver.py``). The second half runs in a fork that shares
    the factor (:class:`_Partner`, Linux) or else in a thread. The arithmetic is the same
    whatever runs it, so the result is bitwise the same. Partial pivoting happens inside the
    diagonal blocks only.

    Parameters
    ----------
    blocks : (n_x, 9, b, b) ndarray
        Block rows of the matrix (x-column blocks of size b = n_y).
    threads : int
        1 or 2: how many cores a solve uses.
    """

    group = 4
    #: below this many bytes of factor a solve stays on one core (a hand-over costs more than it saves)
    min_parallel_bytes = 32e6

    def __init__(self, blocks: NDArray, threads: int = 1) -> None:
        if threads not in (1, 2):
            raise ValueError(f"threads={threads!r} must be 1 or 2")
        nx, nb, b, _ = blocks.shape
        g = self.group
        P = -(-nx // g)
        B = g * b
        self.n, self.n_pad, self.P, self.B = nx * b, P * B, P, B
        #: whether the two halves run at once (two threads asked for and a factor worth it)
        self.parallel = threads == 2 and 3 * P * B * B * blocks.itemsize >= self.min_parallel_bytes
        self._pool: ThreadPoolExecutor | None = None
        self._pool_pid = 0
        self._partner: _Partner | None = None
        #: with two threads, solve the bottom halves in a fork (Linux) rather than a thread
        self.use_process = sys.platform.startswith("linux")
        dtype = blocks.dtype
        A = np.zeros((P, 3, B, B), dtype=dtype)  # group blocks (p, p-1), (p, p), (p, p+1)
        for i in range(nx):
            p, r = divmod(i, g)
            for o in range(nb):
                c = i + o - 4
                if not 0 <= c < nx or not np.any(blocks[i, o]):
                    continue
                q, rc = divmod(c, g)
                A[p, q - p + 1, r * b:(r + 1) * b, rc * b:(rc + 1) * b] = blocks[i, o]
        pad = P * g - nx
        if pad:  # identity rows for the padding columns
            k = np.arange((g - pad) * b, B)
            A[P - 1, 1, k, k] = 1.0
        t0 = time.perf_counter()
        m = self.m = P // 2
        nb_ = P - 1 - m  # groups below the middle
        # top half, groups 0..m-1 (index p)
        self.Lt = np.zeros((m, B, B), dtype=dtype)
        self.Dt = np.empty((m, B, B), dtype=dtype)
        self.Ut = np.ascontiguousarray(A[:m, 2])
        # bottom half, groups m+1..P-1 (index q = p - m - 1)
        self.Lb = np.zeros((nb_, B, B), dtype=dtype)
        self.Db = np.empty((nb_, B, B), dtype=dtype)
        self.Ub = np.ascontiguousarray(A[m + 1:, 0])

        def top() -> None:
            for p in range(m):
                Ap = A[p, 1]
                if p > 0:
                    self.Lt[p] = A[p, 0] @ self.Dt[p - 1]
                    Ap = Ap - self.Lt[p] @ A[p - 1, 2]
                self.Dt[p] = np.linalg.inv(Ap)

        def bottom() -> None:
            for p in range(P - 1, m, -1):
                q = p - m - 1
                Ap = A[p, 1]
                if p < P - 1:
                    self.Lb[q] = A[p, 2] @ self.Db[q + 1]
                    Ap = Ap - self.Lb[q] @ A[p + 1, 0]
                self.Db[q] = np.linalg.inv(Ap)

        self._both(top, bottom)
        Dm = A[m, 1]
        self.Lm = A[m, 0] @ self.Dt[m - 1] if m > 0 else np.zeros((B, B), dtype=dtype)
        self.Um = A[m, 2] @ self.Db[0] if nb_ > 0 else np.zeros((B, B), dtype=dtype)
        if m > 0:
            Dm = Dm - self.Lm @ A[m - 1, 2]
        if nb_ > 0:
            Dm = Dm - self.Um @ A[m + 1, 0]
        self.Dm = np.linalg.inv(Dm)
        log.info("block-tridiagonal LU: %d groups of %d, two-sided, %.1f s, %.0f MB, solved on %s", P, B,
                 time.perf_counter() - t0, self.nbytes / 1e6, "two cores" if self.parallel else "one core")

    @property
    def nbytes(self) -> int:
        """Bytes of the factor read by one solve."""
        parts = (self.Lt[1:], self.Dt, self.Ut, self.Lb[:-1], self.Db, self.Ub, self.Lm, self.Um, self.Dm)
        return int(sum(a.nbytes for a in parts))

    def _both(self, top, bottom) -> None:
        """Run ``top()`` here and ``bottom()`` on the second thread (or after it, on one core)."""
        if not self.parallel:
            top()
            bottom()
            return
        if self._pool is None or self._pool_pid != os.getpid():  # a fork has no worker thread
            self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="dynobs-solve")
            self._pool_pid = os.getpid()
        fut = self._pool.submit(bottom)
        try:
            top()
        finally:
            fut.result()

    # the halves of a solve, on the columns ys (right-hand sides, then y) and xs (solutions)

    def _top_forward(self, ys) -> None:
        Lt, dot = self.Lt, np.dot
        for p in range(1, self.m):
            for y in ys:
                y[p] -= dot(Lt[p], y[p - 1])

    def _bottom_forward(self, ys) -> None:
        Lb, m, dot = self.Lb, self.m, np.dot
        for p in range(self.P - 2, m, -1):
            for y in ys:
                y[p] -= dot(Lb[p - m - 1], y[p + 1])

    def _middle(self, xs, ys) -> None:
        m, dot = self.m, np.dot
        for x, y in zip(xs, ys):
            r = y[m]
            if m > 0:
                r = r - dot(self.Lm, y[m - 1])
            if m < self.P - 1:
                r = r - dot(self.Um, y[m + 1])
            dot(self.Dm, r, out=x[m])

    def _top_back(self, xs, ys) -> None:
        Dt, Ut, dot = self.Dt, self.Ut, np.dot
        for p in range(self.m - 1, -1, -1):
            for x, y in zip(xs, ys):
                dot(Dt[p], y[p] - dot(Ut[p], x[p + 1]), out=x[p])

    def _bottom_back(self, xs, ys) -> None:
        Db, Ub, m, dot = self.Db, self.Ub, self.m, np.dot
        for p in range(m + 1, self.P):
            q = p - m - 1
            for x, y in zip(xs, ys):
                dot(Db[q], y[p] - dot(Ub[q], x[p - 1]), out=x[p])

    def solve(self, b: NDArray) -> NDArray:
        """Solve A x = b for b of shape (n,) or (n, k)."""
        if b.ndim == 1:
            return self.solve_columns(b[:, None])[:, 0]
        return self.solve_columns(b)

    def solve_columns(self, b: NDArray) -> NDArray:
        """Solve A x = b for a few right-hand sides b (n, k), each as it would be solved alone.

        The columns go through each block in turn, so the block read for the first is still
        in cache for the others (the factor is read from memory about once, not k times),
        and every column's arithmetic is that of a one-column solve: the result is bitwise
        the same as solving them one by one, on one thread or two.
        """
        k = b.shape[1]
        dtype = np.result_type(self.Dm.dtype, b.dtype)
        partner = self._partner_for(k, dtype)
        if partner is not None:
            ys, xs = list(partner.y[:k]), list(partner.x[:k])
            for j, y in enumerate(ys):
                y.fill(0.0)
                y.reshape(self.n_pad)[: self.n] = b[:, j]
            partner.start(b"F", k)
            self._top_forward(ys)
            partner.wait()
            self._middle(xs, ys)
            partner.start(b"B", k)
            self._top_back(xs, ys)
            partner.wait()
        else:
            ys, xs = [], []
            for j in range(k):
                y = np.zeros((self.P, self.B), dtype=dtype)
                y.reshape(self.n_pad)[: self.n] = b[:, j]
                ys.append(y)
                xs.append(np.empty_like(y))
            self._both(lambda: self._top_forward(ys), lambda: self._bottom_forward(ys))
            self._middle(xs, ys)
            self._both(lambda: self._top_back(xs, ys), lambda: self._bottom_back(xs, ys))
        return np.stack([x.reshape(self.n_pad)[: self.n] for x in xs], axis=1)

    def _partner_for(self, k: int, dtype) -> _Partner | None:
        """The process that solves the bottom halves, started on first use (two threads on Linux)."""
        if not self.parallel or not self.use_process or dtype != np.float64 or k > _Partner.columns:
            return None
        if self._partner is None or self._partner.pid_parent != os.getpid():
            self._partner = _Partner(self)
        return self._partner

    def close(self) -> None:
        """Stop the second process, if one was started (also done when the factor is collected)."""
        if self._partner is not None and self._partner.pid_parent == os.getpid():
            self._partner.close()
        self._partner = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # pragma: no cover - at interpreter exit
            pass


class _Partner:
    """A fork that runs the bottom half of every solve of a :class:`BlockTridiagLU`.

    Two threads of one process solve the halves at once only as far as the GIL lets them
    (each block product releases it, and taking it back costs a wake-up), so on Linux the
    second half runs in a fork of the process instead: it shares the factor (copy on write,
    never written) and exchanges the columns through an anonymous shared mapping; a pipe
    carries the two hand-overs of a solve. The fork ends when the pipe closes (this process
    ended or was killed) or on :meth:`close`.
    """

    columns = 4  #: right-hand sides one solve can hand over

    def __init__(self, lu: BlockTridiagLU) -> None:
        size = self.columns * lu.P * lu.B
        self._mem = mmap.mmap(-1, 2 * size * 8)  # MAP_SHARED | MAP_ANONYMOUS: seen by the fork
        buf = np.frombuffer(self._mem, dtype=np.float64)
        self.y = buf[:size].reshape(self.columns, lu.P, lu.B)
        self.x = buf[size:].reshape(self.columns, lu.P, lu.B)
        ctx = mp.get_context("fork")
        mine, theirs = ctx.Pipe(duplex=True)
        self.pid_parent = os.getpid()
        with warnings.catch_warnings():  # forking a process with threads: the fork runs only numpy's dot
            warnings.simplefilter("ignore", DeprecationWarning)
            self.proc = ctx.Process(target=_partner_main, args=(lu, theirs, mine, self.y, self.x),
                                    name="dynobs-solve", daemon=True)
            self.proc.start()
        theirs.close()
        self.conn = mine

    def start(self, op: bytes, k: int) -> None:
        try:
            self.conn.send_bytes(op + bytes([k]))
        except (BrokenPipeError, OSError):
            self._died()

    def wait(self) -> None:
        try:
            self.conn.recv_bytes()
        except (EOFError, OSError):
            self._died()

    def _died(self) -> None:
        self.proc.join(timeout=5)
        raise RuntimeError(f"the second process of the Crank--Nicolson solve (pid {self.proc.pid}) ended "
                           f"(exit code {self.proc.exitcode}); solver.threads=1 solves on one core")

    def close(self) -> None:
        try:
            self.conn.send_bytes(b"Q\x00")
        except (BrokenPipeError, OSError):
            pass
        self.conn.close()
        self.proc.join(timeout=10)
        if self.proc.is_alive():  # pragma: no cover
            self.proc.terminate()


def _partner_main(lu: BlockTridiagLU, conn, other, ys, xs) -> None:  # pragma: no cover - runs in the fork
    """The fork's loop: the bottom forward (``F``) or back (``B``) substitution of k columns."""
    other.close()  # so that the pipe closes when the parent's end does
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's; the fork ends with its pipe
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not the parent's handler (it records the run as killed)
    try:
        while True:
            msg = conn.recv_bytes()
            op, k = msg[:1], msg[1]
            if op == b"F":
                lu._bottom_forward(list(ys[:k]))
            elif op == b"B":
                lu._bottom_back(list(xs[:k]), list(ys[:k]))
            else:
                return
            conn.send_bytes(b"d")
    except (EOFError, OSError):
        return


def resolve_threads(threads: int) -> int:
    """The threads a solve uses for ``solver.threads`` (0: two if this process may run on two
    cores and ``DYNOBS_THREADS`` does not say otherwise; a sweep's jobs run with
    ``DYNOBS_THREADS=1``, one core each)."""
    if threads:
        return int(threads)
    env = os.environ.get("DYNOBS_THREADS", "")
    if env.strip():
        try:
            n = int(env)
        except ValueError:
            raise ValueError(f"DYNOBS_THREADS={env!r} must be 1 or 2") from None
        if n not in (1, 2):
            raise ValueError(f"DYNOBS_THREADS={env!r} must be 1 or 2")
        return n
    return 2 if available_cores() >= 2 else 1


def available_cores() -> int:
    """The cores this process may run on (its affinity where the platform tells it)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


class CrankNicolson:
    """Crank--Nicolson stepper of (*) with one factorization (see module docstring).

    Parameters
    ----------
    system : BlasiusSystem
    dt : float
        Internal time step.
    threads : int, optional
        Threads of each solve (:func:`resolve_threads`); default ``system.cfg.threads``.
    """

    def __init__(self, system: BlasiusSystem, dt: float, threads: int | None = None) -> None:
        self.system = system
        self.dt = float(dt)
        threads = resolve_threads(system.cfg.threads if threads is None else threads)
        self.lu = BlockTridiagLU(system.blocks_M - 0.5 * self.dt * system.blocks_L, threads=threads)

    def step(self, psi: NDArray, f: NDArray | None = None) -> NDArray:
        """One step from ``psi`` ((n,) or (n, k)) with midpoint forcing ``f`` (same shape).

        The k columns of a 2-D ``psi`` (a few inputs stepped together) are stepped as
        separate vectors would be, bitwise, sharing each read of the factor
        (:meth:`BlockTridiagLU.solve_columns`).
        """
        if psi.ndim == 1:
            rhs = 2.0 * self.system.apply_M(psi)
            if f is not None:
                rhs += self.dt * f
            return self.lu.solve(rhs) - psi
        rhs = np.empty_like(psi)
        for j in range(psi.shape[1]):
            r = 2.0 * self.system.apply_M(np.ascontiguousarray(psi[:, j]))
            if f is not None:
                r += self.dt * f[:, j]
            rhs[:, j] = r
        return self.lu.solve_columns(rhs) - psi

    def advance(self, psi: NDArray, n_steps: int, f: NDArray | None = None) -> NDArray:
        """``n_steps`` steps with constant forcing ``f``."""
        for _ in range(n_steps):
            psi = self.step(psi, f)
        return psi
