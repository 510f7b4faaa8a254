"""One POD stage as a run configures it (``pod.backend``, ``pod.method``): the chunked POD of
:mod:`dynobs.pod_chunked` on the runner it names, the projection of every snapshot, the peak
memory and, for a randomised POD, its error against the exact one.
"""

from __future__ import annotations

import dataclasses
import logging
import resource
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .pod import PODConfig
from .pod_chunked import (SerialRunner, compare_pod, compute_pod_chunked, project_chunked, randomized_pod,
                          snapshot_shape)
from .progress import progress

log = logging.getLogger(__name__)


class PeakMemory:
    """Peak resident memory of this process over a ``with`` block, in MB (10^6 bytes).

    The kernel's high-water mark ``VmHWM`` is reset on entry through
    ``/proc/self/clear_refs`` (Linux); where that is unavailable, ``peak_rss_mb`` is
    the process' lifetime peak (``getrusage`` ``ru_maxrss``).
    """

    def __enter__(self) -> PeakMemory:
        try:
            Path("/proc/self/clear_refs").write_text("5")
            self.reset = True
        except OSError:
            self.reset = False
        self.start_rss_mb = _status_mb("VmRSS")
        return self

    def __exit__(self, *exc: Any) -> None:
        hwm = _status_mb("VmHWM")
        maxrss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3  # kB on Linux
        self.peak_rss_mb = max(hwm, self.start_rss_mb) if self.reset and hwm is not None else maxrss

    def metrics(self, stage: str = "pod") -> dict[str, float]:
        return {f"{stage}_peak_rss_mb": float(self.peak_rss_mb), f"{stage}_start_rss_mb": float(self.start_rss_mb)}


def _status_mb(key: str) -> float | None:
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith(key + ":"):
                return int(line.split()[1]) * 1024 / 1e6
    except OSError:
        pass
    return None



def run_pod(p: PODConfig, learn: Any, rows: slice, tests: Sequence[Any], weights: np.ndarray, *,
            n_keep: int | None = None, show_progress: bool = True, runner: Any = None):
    """POD of ``learn[rows]`` and the coefficients of every snapshot of ``learn`` and ``tests``.

    ``pod.backend`` picks the runner (memory: this process; dask: :mod:`dynobs.pod_dask`,
    an optional dependency), ``pod.method`` the algorithm; with ``pod.method=randomized``
    and ``pod.compare_exact`` the exact POD is computed too and its error reported.

    Parameters
    ----------
    p : PODConfig
    learn, tests : arrays, shape (n_time, n_space)
        Time-major snapshots (a dataset's ``snapshot_data``: memmap, zarr or dask array).
    rows : slice
        The learning snapshots that build the basis.
    weights : ndarray, shape (n_space,)
    runner : optional
        A runner to use instead of the one ``pod.backend`` names.

    Returns
    -------
    pod : POD
    Y : list of ndarray, shapes (n_keep', n_time) of ``learn`` then of each of ``tests``
    metrics : dict
        ``pod_peak_rss_mb``, ``pod_start_rss_mb``, ``pod_seconds_basis``, ``pod_method``,
        ``pod_backend``; for a randomised POD ``pod_rand_ritz_gap``, the ratio of the last of
        the l Ritz values to the k-th (an estimate of lambda_{l+1} / lambda_k: with no power
        iteration the eigenvalues' relative error is of its order), and, compared with the
        exact POD, ``pod_rand_eig_rel_err_max``, ``pod_rand_mode_err_max``, ``pod_rand_subspace_sin``.
    """
    if runner is None and p.backend == "dask":
        from . import pod_dask  # dask is the optional `dask` dependency: imported only when asked for

        with pod_dask.open_runner(p) as r:
            return run_pod(p, learn, rows, tests, weights, n_keep=n_keep, show_progress=show_progress, runner=r)
    runner = runner or SerialRunner()
    n_space = snapshot_shape(learn, "time")[1]
    m = len(range(*rows.indices(learn.shape[0])))
    passes = 2 if p.method == "exact" else 2 + p.power_iterations
    metrics: dict[str, Any] = {"pod_method": p.method, "pod_backend": p.backend}
    with PeakMemory() as mem:
        t0 = time.perf_counter()
        with progress(passes * n_space, f"POD ({p.method}, {p.backend})", unit="pt", enabled=show_progress,
                      leave=False) as bar:
            if p.method == "exact":
                basis = compute_pod_chunked(learn, weights, p.k, rows=rows, block=p.block, chunk=p.chunk,
                                            n_keep=n_keep, runner=runner, progress=bar.update)
            else:
                basis = randomized_pod(learn, weights, p.k, rng=np.random.default_rng(p.seed),
                                       oversampling=p.oversampling, power_iterations=p.power_iterations,
                                       precision=p.precision,
                                       rows=rows, block=p.block, chunk=p.chunk, runner=runner,
                                       progress=bar.update)
        metrics["pod_seconds_basis"] = time.perf_counter() - t0
        if p.method == "randomized":  # the gap the Ritz values see: lambda~_l / lambda~_k
            metrics["pod_rand_ritz_gap"] = float(basis.eigenvalues[-1] / basis.eigenvalues[p.k - 1])
        if p.method == "randomized" and p.compare_exact:
            exact = compute_pod_chunked(learn, weights, p.k, rows=rows, block=p.block, chunk=p.chunk,
                                        runner=runner)
            metrics.update({f"pod_rand_{k}": v for k, v in compare_pod(basis, exact, p.k).items()})
            del exact
        t_block = max(1, p.block * m // n_space)
        Y = []
        for data in (learn, *tests):
            with progress(data.shape[0], "POD projection", unit="snap", enabled=show_progress, leave=False) as bar:
                Y.append(project_chunked(basis, data, block=t_block, runner=runner, progress=bar.update))
    metrics.update(mem.metrics("pod"))
    log.info("POD (%s, %s): %.1f s, peak RSS %.0f MB", p.method, p.backend, metrics["pod_seconds_basis"],
             metrics["pod_peak_rss_mb"])
    return dataclasses.replace(basis, info=metrics), Y, metrics


def cache_key(p: PODConfig) -> dict[str, Any]:
    """What a POD cache entry must add to its key for ``pod``: nothing for the exact POD
    (every backend gives the same basis to rounding), the method, its settings and k
    for the randomised one."""
    if p.method == "exact":
        return {}
    return {"method": p.method, "k": p.k, "oversampling": p.oversampling,
            "power_iterations": p.power_iterations, "seed": p.seed,
            **({} if p.precision == "float64" else {"precision": p.precision})}
