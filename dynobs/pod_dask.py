"""dask runners for the chunked POD (:mod:`dynobs.pod_chunked`): local threads or a cluster.

``pod.scheduler=threads`` (the default of ``pod.backend=dask``) runs the tasks of a batch
on dask's local threaded scheduler with ``pod.workers`` threads (BLAS releases the GIL,
so two threads use both cores). ``pod.scheduler=distributed`` sends them to a
``dask.distributed`` scheduler: the one at ``pod.cluster`` (an address such as
``tcp://10.0.0.5:8786``), or a :class:`distributed.LocalCluster` of ``pod.workers``
threads started for the run.

On a SLURM machine, start a cluster with dask-jobqueue and name its scheduler::

    from dynobs.pod_dask import slurm_cluster
    cluster = slurm_cluster(cores=8, memory="32GB", walltime="02:00:00", account="myproj", jobs=4)
    print(cluster.scheduler_address)   # -> pod.scheduler=distributed pod.cluster=tcp://...

then ``python -m dynobs.run pod.backend=dask pod.scheduler=distributed
pod.cluster=tcp://...``. The workers read the snapshot store themselves (a zarr store
or the dataset's ``.npy`` files on a shared file system): only file names, block
bounds and the small factors (T, Q, W Phi) travel with the tasks.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import dask
import distributed
import numpy as np

from .pod import PODConfig

log = logging.getLogger(__name__)


class DaskRunner:
    """Runs a batch of tasks as one ``dask.compute`` on a scheduler.

    Parameters
    ----------
    scheduler : str or distributed.Client
        ``"threads"`` (the local threaded scheduler) or a client of a cluster.
    n_workers : int
        Threads of the local scheduler; for a client, the cluster's thread count
        (what sizes a batch: ``2 * n_workers`` blocks).
    """

    def __init__(self, scheduler: Any = "threads", n_workers: int = 2) -> None:
        self.scheduler, self.n_workers = scheduler, int(n_workers)

    def map(self, fn: Callable[..., Any], args: Sequence[tuple]) -> list[Any]:
        if isinstance(self.scheduler, distributed.Client):
            client, shared = self.scheduler, {}

            def scatter(a: Any) -> Any:  # a factor shared by the batch goes to the workers once
                if hasattr(a, "dask"):  # a block of a dask array: computed on the cluster
                    return client.compute(a)
                if isinstance(a, np.ndarray) and a.nbytes > 2**20:
                    if id(a) not in shared:
                        shared[id(a)] = client.scatter(a, broadcast=True)
                    return shared[id(a)]
                return a

            futures = [client.submit(fn, *map(scatter, a), pure=False) for a in args]
            return client.gather(futures)
        tasks = [dask.delayed(fn, pure=False, traverse=False)(*a) for a in args]
        return list(dask.compute(*tasks, scheduler=self.scheduler, num_workers=self.n_workers))


@contextmanager
def open_runner(p: PODConfig) -> Iterator[DaskRunner]:
    """The runner ``pod.scheduler`` / ``pod.cluster`` / ``pod.workers`` name, open for a ``with`` block."""
    if p.scheduler == "threads":
        yield DaskRunner("threads", p.workers)
        return
    if p.cluster is not None:
        with distributed.Client(p.cluster) as client:
            n = sum(client.nthreads().values())
            log.info("dask cluster %s: %d threads", p.cluster, n)
            yield DaskRunner(client, max(n, 1))
        return
    with distributed.LocalCluster(n_workers=1, threads_per_worker=p.workers, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        yield DaskRunner(client, p.workers)


def slurm_cluster(*, cores: int, memory: str, walltime: str = "01:00:00", jobs: int = 0,
                  **kwargs: Any):
    """A dask-jobqueue ``SLURMCluster`` of ``jobs`` jobs, each one worker of ``cores`` threads.

    ``jobs=0`` builds it without submitting anything (its ``job_script()`` can be
    read); ``cluster.scale(jobs=n)`` submits later. Other keywords (``account``,
    ``queue``, ``job_extra_directives``, ``local_directory``, ...) go to ``SLURMCluster``.
    """
    from dask_jobqueue import SLURMCluster  # the optional `slurm` dependency, only when a cluster is asked for

    cluster = SLURMCluster(cores=cores, processes=1, memory=memory, walltime=walltime, **kwargs)
    if jobs:
        cluster.scale(jobs=jobs)
    return cluster
