"""Running the items audit's jobs on dask.distributed (readkit.audit.item_jobs: one job per class or
item × class × team; a Job carries its geometry, materials and rig, so workers need not share the
client's files, only have readkit installed).

Default: a LocalCluster of one single-threaded worker process per core (the renderer is then single
threaded inside each job). `scheduler`: the address of an existing cluster (`dask scheduler`, then
`dask worker ADDRESS` on each machine). A job that raises is reported as that job's failure; a
worker that dies is replaced (the nanny restarts it) and the scheduler re-runs its jobs, so the
results are complete and equal to an in-process run's.
"""
from __future__ import annotations

import logging
import os
import time
import warnings

from readkit.audit.item_jobs import eta_label, run_job
from readkit.messages import one_line

def run_job_on_worker(job):
    """run_job in a worker process, with freed memory kept for reuse (reference_shading.memory: the
    nanny starts workers with MALLOC_TRIM_THRESHOLD_=65536, which makes every shading pass take fresh
    pages from the kernel; the readkit command sets the same for itself)."""
    from reference_shading.memory import keep_freed_memory

    keep_freed_memory()
    return run_job(job)


WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def local_cluster(workers: int | None = None):
    """A LocalCluster: `workers` processes (default os.cpu_count()), one thread each, no dashboard."""
    from dask.distributed import LocalCluster

    return LocalCluster(n_workers=int(workers or os.cpu_count() or 1), threads_per_worker=1, processes=True,
                        dashboard_address=None, silence_logs=logging.ERROR, env=dict(WORKER_ENV))


def run_jobs_on_dask(jobs, *, scheduler: str | None = None, workers: int | None = None, progress=None,
                     client=None) -> tuple[list, dict]:
    """(results in job order, failures index -> one-line reason). `client`: an existing
    dask.distributed Client to use (left open); else one on `scheduler` or on a new LocalCluster,
    closed at the end."""
    from dask.distributed import Client, as_completed

    own_cluster = own_client = None
    if client is None:
        if scheduler:
            client = own_client = Client(scheduler)
        else:
            own_cluster = local_cluster(workers)
            client = own_client = Client(own_cluster)
    try:
        with warnings.catch_warnings():   # jobs travel inside the graph on purpose: a dead worker's jobs re-run
            warnings.filterwarnings("ignore", message=".*large graph.*")
            futures = client.map(run_job_on_worker, jobs, key=[f"readkit-items-{i}-{j.subject}-{j.team}" for i, j in enumerate(jobs)],
                                 pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results, failures = [None] * len(jobs), {}
        t0 = time.perf_counter()
        for done, fut in enumerate(as_completed(futures), 1):
            i = index[fut.key]
            if fut.status == "finished":
                results[i] = fut.result()
            else:
                exc = fut.exception()
                failures[i] = f"{type(exc).__name__}: {one_line(exc)}"
            if progress:
                progress("render", done, len(jobs), eta_label(done, len(jobs), t0, jobs[i].subject, time.perf_counter()))
        return results, failures
    finally:
        if own_client is not None:
            own_client.close()
        if own_cluster is not None:
            own_cluster.close()
