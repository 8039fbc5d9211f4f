"""Where runs execute: in this process, in a spawn-based process pool, or on a Dask cluster.

Runs are sent in batches so that per-run overhead (process hand-off, pickling, progress
updates) stays small next to the kernels. Every executor yields each finished batch's rows
as it completes; the runner stores them (one atomic file per run), so killing the process at
any moment loses at most the batches in flight. Results do not depend on the executor: the
kernels are deterministic and every run is computed on its own.
"""

import math
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context


def execute_batch(runs, base_dir, histories_dir):
    """Rows of a batch of runs (top level, so that process pools and Dask can send it)."""
    from . import execute

    return execute.execute_runs(runs, base_dir, histories_dir)


def batches(todo, workers, max_batch=64):
    """Split the runs into about four batches per worker (for load balance), at most ``max_batch`` each."""
    if not todo:
        return []
    size = max(1, min(max_batch, math.ceil(len(todo) / (4 * max(1, workers)))))
    return [todo[i : i + size] for i in range(0, len(todo), size)]


SERIAL_BATCH = 64
"""Runs per batch in this process: an ensemble's chunk (and what a kill can lose)."""


def run_serial(todo, base_dir, histories_dir):
    for i in range(0, len(todo), SERIAL_BATCH):
        yield execute_batch(todo[i:i + SERIAL_BATCH], base_dir, histories_dir)


# one BLAS/OpenMP thread per worker: the workers are the parallelism, and idle OpenBLAS threads
# spin, taking the cores from the other workers (measured: 2 workers ran slower than 1)
THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def process_pool(jobs):
    """A pool of ``jobs`` worker processes; spawn, not fork: numba's threading layer is not fork-safe."""
    for var in THREAD_ENV:  # inherited by the spawned workers; a user's own setting is kept
        os.environ.setdefault(var, "1")
    return ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn"))


def run_processes(todo, base_dir, histories_dir, jobs, pool=None):
    """In a process pool: a new one for this call, or ``pool`` (kept open, e.g. across studies)."""
    own = pool is None
    pool = process_pool(jobs) if own else pool
    try:
        futures = [pool.submit(execute_batch, b, base_dir, histories_dir) for b in batches(todo, jobs)]
        for fut in as_completed(futures):
            yield fut.result()
    finally:
        if own:
            pool.shutdown()


def run_dask(todo, base_dir, histories_dir, scheduler=None, local_workers=None):
    """On a Dask cluster: ``scheduler`` (an address), or a LocalCluster of ``local_workers``
    single-threaded worker processes on 127.0.0.1. Tasks of a worker that dies are retried on
    the others (Dask reschedules them). Record files must be at the same paths on the workers.
    """
    try:
        from dask.distributed import Client, LocalCluster
        from dask.distributed import as_completed as dask_completed
    except ImportError as exc:  # an optional dependency
        raise RuntimeError("the dask executor needs dask[distributed]: pip install 'rths[dask]'") from exc
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=local_workers or 2, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        n = max(1, len(client.scheduler_info().get("workers", {})))
        futures = [client.submit(execute_batch, b, base_dir, histories_dir, pure=False, retries=2)
                   for b in batches(todo, n)]
        for fut in dask_completed(futures):
            yield fut.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
