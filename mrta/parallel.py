"""One map, two backends: worker processes that never outlive their parent, or Ray (:mod:`mrta.cluster`).

``parallel_map(function, jobs, workers, backend=...)``: ``local`` (the default) is the process pool below;
``ray`` runs the same jobs as Ray tasks on a cluster or a local Ray instance. ``MRTA_BACKEND`` chooses for a
whole process (notebooks, ``make reproduce BACKEND=ray``). Results are the same, in the same order, on both.

``parallel_map`` is ``map`` over a process pool whose workers ignore Ctrl-C (the
parent handles it) and are killed at once when the map fails or is interrupted,
rather than left to finish their jobs. A worker also ends itself when the parent
dies without that chance (SIGKILL): it watches its parent's pid from a daemon thread.

The function and the jobs reach each worker once, when it starts; the pool's call
pipe carries only chunk bounds. This is what lets an interrupted map end at once:
items of a few bytes never fill that pipe, so after its readers are killed the
executor's feeder thread is never left blocked on it, and the executor winds down
at once (the map waits for it, so nothing of it is left for the interpreter's exit).
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any, TypeVar

Job = TypeVar("Job")
Result = TypeVar("Result")

PARENT_CHECK_SECONDS = 0.5
"""How often a worker checks that its parent is alive."""

_work: tuple[Callable[[Any], Any], Sequence[Any]] | None = None
"""In a worker: the map's function and jobs, set once by ``_init_worker``."""


class WorkerDied(RuntimeError):
    """A worker process ended without its results (killed, or out of memory); the message names the jobs."""


def _orphan_watch(parent: int) -> None:
    while True:
        time.sleep(PARENT_CHECK_SECONDS)
        if os.getppid() != parent:
            os._exit(1)  # the parent is gone: nobody will read our results


def _init_worker(parent: int, function: Callable[[Any], Any], jobs: Sequence[Any]) -> None:
    global _work
    _work = (function, jobs)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a forked worker must not inherit the CLI's handler
    threading.Thread(target=_orphan_watch, args=(parent,), daemon=True).start()


def _run_chunk(start: int, stop: int) -> bytes:
    """The chunk's results, pickled here with the plain pickler: the pool's own (multiprocessing's) would send each
    tensor as a shared-memory file descriptor, and a chunk of many small tensors (training experience) would run
    the worker out of descriptors and kill it."""
    assert _work is not None, "a chunk runs only in a worker started by parallel_map"
    function, jobs = _work
    return pickle.dumps([function(jobs[index]) for index in range(start, stop)], protocol=pickle.HIGHEST_PROTOCOL)


BACKENDS = ("local", "ray")


def backend_name(backend: str | None = None) -> str:
    """``backend``, else ``MRTA_BACKEND``, else ``local``; an unknown name is a ``ValueError`` naming its source."""
    source, name = ("backend", backend) if backend else ("MRTA_BACKEND", os.environ.get("MRTA_BACKEND", "") or "local")
    if name not in BACKENDS:
        raise ValueError(f"{source} {name!r}: unknown; the backends are {', '.join(BACKENDS)}")
    return name


def default_workers(backend: str | None = None) -> int:
    """Workers when none are asked for: this machine's cores, or the Ray cluster's CPUs."""
    if backend_name(backend) == "ray":
        from mrta.cluster import cluster_cpus

        return cluster_cpus()
    return os.cpu_count() or 1


def parallel_map(
    function: Callable[[Job], Result],
    jobs: Sequence[Job],
    workers: int,
    chunksize: int = 1,
    progress: str | None = None,
    backend: str | None = None,
) -> list[Result]:
    """``[function(job) for job in jobs]``, in order, on up to ``workers`` processes (in-process for one), or as
    Ray tasks with ``backend="ray"`` (:func:`backend_name`). ``progress``: the label of a progress bar on stderr
    (none by default)."""
    name = backend_name(backend)
    bar = None
    if progress is not None:
        from tqdm import tqdm

        # Shown at once; its ETA from the mean rate since the start (jobs differ in cost), not the latest jobs'.
        bar = tqdm(total=len(jobs), desc=progress, mininterval=1.0, smoothing=0.0)
    try:
        if _in_this_process(name, workers, len(jobs)):
            return [_counted(bar, [function(job)])[0] for job in jobs]
        if name == "ray":
            from mrta.cluster import ray_map

            return ray_map(function, jobs, workers, lambda n: _counted(bar, [None] * n))
        return _on_workers(function, jobs, min(workers, len(jobs)), chunksize, bar)
    finally:
        if bar is not None:
            bar.close()


def _in_this_process(backend: str, workers: int, jobs: int) -> bool:
    """Whether a map runs its jobs here, one after another: on Ray, inside a Ray task of ours (a training run's
    validation, say); locally, for one worker or one job, or where Ray runs in this process (a forked child of it,
    with its threads and sockets, crashes, and a spawned one re-imports the caller's main module)."""
    if backend == "ray":
        from mrta.cluster import inside_task

        return inside_task()
    ray = sys.modules.get("ray")
    return workers <= 1 or jobs <= 1 or (ray is not None and ray.is_initialized())


def _counted(bar, results: list) -> list:
    if bar is not None:
        bar.update(len(results))
    return results


def _on_workers(function: Callable, jobs: Sequence, workers: int, chunksize: int, bar) -> list:
    executor = ProcessPoolExecutor(workers, initializer=_init_worker, initargs=(os.getpid(), function, jobs))
    try:
        bounds = [(start, min(start + chunksize, len(jobs))) for start in range(0, len(jobs), chunksize)]
        futures = [executor.submit(_run_chunk, start, stop) for start, stop in bounds]
        results = []
        for (start, _stop), future in zip(bounds, futures, strict=True):
            try:
                results += _counted(bar, pickle.loads(future.result()))
            except BrokenProcessPool:
                raise WorkerDied(
                    f"a worker process died (killed, or out of memory) with job {start} of {len(jobs)} and later "
                    "ones unfinished; the work was abandoned and nothing was written"
                ) from None
    except BaseException:
        # An error or an interrupt: kill the workers now. (multiprocessing.Pool's terminate() can hang while an
        # idle worker holds its task queue's lock, which is why this is an executor.) Nothing is cancelled here:
        # the executor's thread sees its workers die and fails the pending futures itself, and cancelling them
        # first would race with it. Then wait for that thread to finish: left running, it could close its wakeup
        # pipe while the interpreter's exit writes to it (EBADF printed at exit, Python 3.11).
        for child in multiprocessing.active_children():
            child.kill()
        executor.shutdown(wait=True)
        raise
    executor.shutdown()
    return results
