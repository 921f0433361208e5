"""Worker processes that never outlive their parent.

``parallel_map`` is ``map`` over a process pool whose workers ignore Ctrl-C (the
parent handles it) and are killed at once when the map fails or is interrupted,
rather than left to finish their jobs. A worker also ends itself when the parent
dies without that chance (SIGKILL): it watches its parent's pid from a daemon thread.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import TypeVar

Job = TypeVar("Job")
Result = TypeVar("Result")

PARENT_CHECK_SECONDS = 0.5
"""How often a worker checks that its parent is alive."""


def _orphan_watch(parent: int) -> None:
    while True:
        time.sleep(PARENT_CHECK_SECONDS)
        if os.getppid() != parent:
            os._exit(1)  # the parent is gone: nobody will read our results


def _init_worker(parent: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a forked worker must not inherit the CLI's handler
    threading.Thread(target=_orphan_watch, args=(parent,), daemon=True).start()


def parallel_map(
    function: Callable[[Job], Result],
    jobs: Sequence[Job],
    workers: int,
    chunksize: int = 1,
    progress: str | None = None,
) -> list[Result]:
    """``[function(job) for job in jobs]``, in order, on up to ``workers`` processes (in-process for one).
    ``progress``: the label of a progress bar on stderr (none by default)."""

    def shown(results):
        if progress is None:
            return results
        from tqdm import tqdm

        return tqdm(results, total=len(jobs), desc=progress, mininterval=5.0)

    if workers <= 1 or len(jobs) <= 1:
        return [function(job) for job in shown(jobs)]
    executor = ProcessPoolExecutor(min(workers, len(jobs)), initializer=_init_worker, initargs=(os.getpid(),))
    try:
        results = list(shown(executor.map(function, jobs, chunksize=chunksize)))
    except BaseException:
        # An error or an interrupt: kill the workers now. (multiprocessing.Pool's terminate() can hang while an
        # idle worker holds its task queue's lock, which is why this is an executor.)
        for child in multiprocessing.active_children():
            child.kill()
        # Not cancel_futures: the executor's thread then fails the pending futures as a broken pool itself;
        # cancelling them first races with it (InvalidStateError printed from that thread).
        executor.shutdown(wait=False)
        raise
    executor.shutdown()
    return results
