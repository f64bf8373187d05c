"""Running the items audit's jobs on dask.distributed (readkit.audit.item_jobs: one job per class or
item × class × team; a Job carries its geometry, materials and rig, so workers need not share the
client's files, only have readkit installed).

Default: a LocalCluster of one single-threaded worker process per core (the renderer is then single
threaded inside each job). `scheduler`: the address of an existing cluster (`dask scheduler`, then
`dask worker ADDRESS --preload readkit.audit.item_cluster` on each machine). A job that raises is
reported as that job's failure; a worker that dies is replaced (the nanny restarts it) and the
scheduler re-runs its jobs, so the results are complete and equal to an in-process run's.

What keeps the cluster's own cost down (benchmarks/items.py measures it):
- Connection starts the cluster (or dials the scheduler) in a thread while the client loads the
  roster and the items, so start-up overlaps the client's own work (dask.distributed is imported
  first, in the caller's thread: the worker process is spawned as early as it can be);
- workers run dask_setup at start (dask's preload): the renderer and the checks imported, freed
  memory kept (the nanny's MALLOC_TRIM_THRESHOLD_=65536 made every shading pass page-fault: 3×
  slower), no huge pages for numpy (as the command: a fresh worker's 2048² texture stalled on
  them) and one malloc arena (a task runs in a thread, whose own arena was 12-33 % slower), so
  the first task pays for no import and every task runs as fast as in-process;
- the item checks run on the workers, inside each item × class task (readkit.audit.item_tasks):
  the client only collects findings, so it is not the bottleneck of a many-worker run;
- each class × team's bare Job (its mesh, materials and textures) is one task's result (item_tasks.
  same), named by its bare task and by every item task on that class: it travels to each worker
  once, not with every item (an item task carries only what the item adds, item_jobs.Worn, and
  the worker merges the two), and dask can make it again from the graph if its worker dies; the
  analysis context is sent once the same way;
- the bare classes are submitted first (every item needs them), then the subjects, a window of
  them at a time (one more each time one is collected: window()), so the workers start at once and
  the client holds the pickled inputs of a window of tasks, not of every item; each worker fetches
  a bare result once;
- the longest subjects go first (dask priorities, largest estimated work first: the "longest
  processing time first" rule), so the run does not end with one worker on a 2048² texture while
  the others idle (measured before: one of two workers idle for the last 0.8-1.1 s of a 6-10 s run);
- the workers' statistical profiler (a thread sampling the task's stack every 10 ms, for the
  dashboard, which is off) is switched off;
- a LocalCluster's client fetches results from the workers directly, and a subject's result is
  released on its worker as soon as the client has it.
"""
from __future__ import annotations

import itertools
import logging
import os
import time
import warnings
from concurrent.futures import ThreadPoolExecutor

from readkit.audit.item_jobs import eta_label
from readkit.messages import one_line

PRELOAD = "readkit.audit.item_cluster"     # this module: dask imports it in each worker and calls dask_setup
# subject tasks submitted and not yet collected: each holds its item's inputs, pickled, in the client
# (and in a LocalCluster's scheduler, which runs in the client's process) until it has run, so the
# client's memory is bounded by the window, not the number of items; enough to keep each worker fed
WINDOW_PER_WORKER = 8
MIN_WINDOW = 32
# a subject's work in texels: its textures' texels plus TRIANGLE_TEXELS per item triangle, per team
# (measured on the example: a 25,344-triangle weapon took ~0.25 s longer than a 92-triangle cap, two
# 2048² textures ~0.8 s longer: a triangle costs about what 100 texels do)
TRIANGLE_TEXELS = 100
# MALLOC_ARENA_MAX=1: a worker runs its tasks in a thread, and glibc gives a thread its own malloc
# arena: the same jobs took 12-33 % longer in a thread than in the main thread (4.65 and 5.28 s vs
# 4.17 and 3.96 s, the example), and as long with one arena (why the arena costs was not traced).
WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "MALLOC_ARENA_MAX": "1"}
# the workers' profiler samples the running task every 10 ms for the dashboard (off here)
WORKER_CONFIG = {"distributed.worker.profile.enabled": False}
_M_ARENA_MAX = -8                          # glibc malloc.h


def one_malloc_arena() -> bool:
    """mallopt(M_ARENA_MAX, 1): threads started from now on share the main arena (WORKER_ENV's
    MALLOC_ARENA_MAX for a worker started without it). True when glibc accepted it."""
    import ctypes
    import ctypes.util

    try:
        return bool(ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").mallopt(_M_ARENA_MAX, 1))
    except (OSError, AttributeError):
        return False


def dask_setup(worker=None) -> None:
    """Run by dask in each worker process at start (`--preload readkit.audit.item_cluster`): one
    malloc arena, the command's allocator settings (command_allocator), and the renderer and the
    item checks imported now, before the first task. Without the command's huge-page setting a
    fresh worker's first 2048² texture subject took 1.58 s instead of 0.98 s (page-fault stalls)."""
    from reference_shading.memory import command_allocator

    one_malloc_arena()
    command_allocator()
    import reference_shading.camera  # noqa: F401
    import reference_shading.render  # noqa: F401
    import reference_shading.visibility  # noqa: F401
    from readkit.analyzers import item_analyzers
    from readkit.audit import item_tasks  # noqa: F401

    item_analyzers()                     # the item checks and what they import


def on_worker(task, *args):
    """task(*args) in a worker process, with the command's allocator settings (once per process: a
    worker started without the preload still gets them before its first task)."""
    from reference_shading.memory import command_allocator

    command_allocator()
    return task(*args)


def local_cluster(workers: int | None = None):
    """A LocalCluster: `workers` processes (default os.cpu_count()), one thread each, no dashboard,
    each worker preloaded (dask_setup)."""
    import dask
    from dask.distributed import LocalCluster

    # set before the worker process is spawned (glibc and OpenBLAS read them at start; the nanny's
    # `env` is applied inside the started worker, too late for them)
    environ = {**dask.config.get("distributed.nanny.pre-spawn-environ", {}), **WORKER_ENV}
    with dask.config.set({"distributed.nanny.pre-spawn-environ": environ, **WORKER_CONFIG}):
        return LocalCluster(n_workers=int(workers or os.cpu_count() or 1), threads_per_worker=1, processes=True,
                            dashboard_address=None, silence_logs=logging.ERROR, preload=[PRELOAD])


class Connection:
    """A dask Client being made in a background thread (a new LocalCluster, or `scheduler` dialled)
    while the caller goes on; client() waits for it. `seconds`: how long making it took."""

    def __init__(self, scheduler: str | None = None, workers: int | None = None):
        # dask.distributed imported here, before the thread: imported in the thread it shared the
        # GIL with the client's loading and took 0.55-0.6 s instead of 0.2 s, so the worker
        # process was spawned ~0.35 s later (the worker's start is the run's critical path)
        import dask.distributed  # noqa: F401

        self._pool = ThreadPoolExecutor(1, thread_name_prefix="readkit-dask-start")
        self._future = self._pool.submit(self._connect, scheduler, workers)
        self.seconds = None

    def _connect(self, scheduler, workers):
        from dask.distributed import Client

        t = time.perf_counter()
        cluster = None if scheduler else local_cluster(workers)
        # a LocalCluster's workers are on this machine: results come straight from them, not
        # through the scheduler (which runs in this process and would copy each one again)
        client = Client(scheduler) if scheduler else Client(cluster, direct_to_workers=True)
        self.seconds = time.perf_counter() - t
        return cluster, client

    def client(self):
        return self._future.result()[1]

    def close(self) -> None:
        try:
            cluster, client = self._future.result()
        except Exception:               # a cluster that did not start has nothing to close
            cluster = client = None
        finally:
            self._pool.shutdown(wait=True)
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()


def work_estimate(worn: list) -> int:
    """A subject's work in texels (TRIANGLE_TEXELS): what orders the tasks, longest first."""
    total = 0
    for w in worn:
        shape = w.texture_shape or (0, 0)
        total += int(shape[0]) * int(shape[1]) + TRIANGLE_TEXELS * int(w.facts.triangles)
    return total


def task_key(kind: str, i: int, name: str) -> str:
    """A task's key: kind and zero-padded index first, so dask's order is the submission order."""
    return f"readkit-items-{kind}-{i:06d}-{name}"


def iter_tasks_on_dask(bare_jobs, subjects: dict, context, client, progress=None):
    """Yield ("bare", index, result, failure) and ("subject", subject, result, failure) as each task
    finishes on `client` (left open): the bare jobs first, then each subject's task (its jobs and
    the bare results it needs, item_tasks.bare_needed, which dask moves to its worker once), longest
    first, at most window(client) of them submitted and not yet collected (module docstring). A
    failure is the task's one-line reason (result None)."""
    from dask.distributed import as_completed

    from readkit.audit.item_tasks import bare_needed, bare_task, bases_of, same, subject_task

    total, t0 = len(bare_jobs) + len(subjects), time.perf_counter()
    futures = as_completed()
    name = {}
    with warnings.catch_warnings():   # jobs travel inside the graph on purpose: a dead worker's jobs re-run
        warnings.filterwarnings("ignore", message=".*large graph.*")
        classes = client.map(same, bare_jobs, key=[task_key("class", i, j.subject + "-" + j.team)
                                                    for i, j in enumerate(bare_jobs)], pure=False)
        ctx = client.submit(same, context, key=task_key("context", 0, "items"), pure=False)
        bare = client.map(on_worker, [bare_task] * len(bare_jobs), classes, key=[task_key("bare", i, j.subject + "-" + j.team)
                                                      for i, j in enumerate(bare_jobs)], pure=False)
    for i, f in enumerate(bare):
        name[f.key] = ("bare", i)
        futures.add(f)
    waiting = iter(sorted(enumerate(subjects.items()), key=lambda e: -work_estimate(e[1][1])))    # stable

    def submit(n: int) -> None:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*large graph.*")
            for k, (subj, worn) in itertools.islice(waiting, n):
                f = client.submit(on_worker, subject_task, worn, [classes[b] for b in bases_of(bare_jobs, worn)],
                                  [bare[b] for b in bare_needed(bare_jobs, worn[0].cls)], ctx,
                                  key=task_key("subject", k, subj), pure=False, priority=work_estimate(worn))
                name[f.key] = ("subject", subj)
                futures.add(f)

    submit(window(client))
    for done, fut in enumerate(futures, 1):
        kind, key = name.pop(fut.key)
        if fut.status == "finished":
            out = (kind, key, fut.result(), None)
        else:
            exc = fut.exception()
            out = (kind, key, None, f"{type(exc).__name__}: {one_line(exc)}")
        if kind == "subject":
            fut.release()             # the worker may free it now (the bare results stay: others need them)
            submit(1)                 # one collected, one more in
        if progress:
            label = bare_jobs[key].subject if kind == "bare" else key
            progress("render", done, total, eta_label(done, total, t0, label, time.perf_counter()))
        yield out


def window(client) -> int:
    """Subject tasks in flight at once: WINDOW_PER_WORKER for each worker there is now, at least
    MIN_WINDOW (a cluster's workers may join later)."""
    try:
        workers = len(client.scheduler_info().get("workers", {}))
    except Exception:                 # an old or unusual scheduler: the floor
        workers = 0
    return max(MIN_WINDOW, WINDOW_PER_WORKER * workers)
