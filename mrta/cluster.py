"""The Ray backend: the same map on a Ray cluster (or a local Ray instance), and task graphs of training runs.

Ray connects to ``RAY_ADDRESS`` when it is set (a cluster started with ``ray start --head``) and otherwise
starts a local instance with this machine's cores, which :func:`shutdown` (called by the CLI on every exit,
Ctrl-C and SIGTERM included) stops with all its processes. A job carries its own seeds, so a map gives the same
results, in the same order, whatever the backend, the number of workers or nodes. At most ``workers`` jobs are
in flight at once. A job whose worker dies (killed, out of memory, its node removed) is retried by Ray up to
:data:`RETRIES` times; the job is deterministic, so the retry returns what the first try would have. Results
and checkpoints are written by the driver and by the tasks on the filesystem they share: a cluster needs a
shared filesystem (or one node), which is what ``ray start`` on one machine gives.
"""

from __future__ import annotations

import os
import signal
import socket
import threading
from collections.abc import Callable, Sequence
from typing import Any

RETRIES = 3
"""How often a job whose worker died is tried again."""

_started_here = False
"""Whether this process started the local Ray instance (and so must stop it)."""


class ClusterError(ConnectionError):
    """Ray cannot be reached or started; the message names ``RAY_ADDRESS``."""


class WorkerLost(ClusterError):
    """A job's Ray worker died more often than it is retried."""


def _check_address(address: str) -> None:
    """A quick TCP check of ``host:port`` before Ray tries for a minute (``auto`` and ``ray://`` are Ray's)."""
    if address == "auto" or "://" in address:
        return
    host, _, port = address.rpartition(":")
    try:
        with socket.create_connection((host or "127.0.0.1", int(port)), timeout=5):
            return
    except ValueError:
        raise ClusterError(f"RAY_ADDRESS={address}: not host:port (or auto, or ray://host:port)") from None
    except OSError as exc:
        raise ClusterError(f"RAY_ADDRESS={address}: no Ray cluster answers there ({exc.strerror or exc})") from None


def connect(workers: int | None = None):
    """The ``ray`` module, connected: to ``RAY_ADDRESS`` if set, else to a local instance started here."""
    global _started_here
    try:
        import ray
    except ImportError:
        raise ClusterError("the Ray backend needs ray: pip install 'mrta[ray]' (make install does)") from None
    if ray.is_initialized():
        return ray
    address = os.environ.get("RAY_ADDRESS", "").strip()
    options: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
    # ray.init replaces the driver's SIGTERM handler with one that exits at once (SystemExit(15)): the command's own
    # handlers (which end it in one line and stop Ray) are put back after it, and a SIGTERM during it counts as the
    # interrupt it is.
    main = threading.current_thread() is threading.main_thread()
    handlers = {s: signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        _init(ray, address, workers, options)
    except SystemExit as exc:
        if exc.code == signal.SIGTERM:
            raise KeyboardInterrupt from None
        raise
    finally:
        if main:
            for signum, handler in handlers.items():
                if handler is not None:
                    signal.signal(signum, handler)
    return ray


def _init(ray, address: str, workers: int | None, options: dict) -> None:
    global _started_here
    if address:
        _check_address(address)
        try:
            ray.init(address=address, **options)
        except Exception as exc:  # ray raises ConnectionError, RuntimeError, ValueError, ... by version
            raise ClusterError(f"RAY_ADDRESS={address}: cannot connect ({' '.join(str(exc).split())[:200]})") from None
    else:
        _started_here = True  # first: an interrupted start is stopped too
        # Ray runs its workers at niceness 15 by default, behind any other work on the machine; the local pool's
        # workers run at the user's priority, and so do these (a cluster's nodes: RAY_worker_niceness at ray start).
        os.environ.setdefault("RAY_worker_niceness", "0")
        # address="local": a new instance even where a cluster runs on this machine (without it, ray.init joins
        # the cluster that `ray start` or another process left in /tmp/ray, and refuses num_cpus there).
        ray.init(address="local", num_cpus=max(workers or 0, os.cpu_count() or 1), **options)


def shutdown() -> None:
    """Stop the local Ray instance this process started (a cluster's own processes are the cluster's)."""
    global _started_here
    if _started_here:
        import ray

        ray.shutdown()
        _started_here = False


def mark_task() -> None:
    """Called first by every task of ours, in its worker process (see :func:`inside_task`)."""
    global _in_task
    _in_task = True


def _call(function: Callable[[Any], Any], job: Any) -> Any:
    mark_task()
    return function(job)


_in_task = False
"""Set in a Ray worker process while it runs one of this module's tasks."""


def inside_task() -> bool:
    """Whether this process is running a Ray task of ours (a map there runs in the task's own process)."""
    return _in_task


def cluster_cpus() -> int:
    """The CPUs of the cluster (or of the local instance)."""
    return max(1, int(connect().cluster_resources().get("CPU", 1)))


def ray_map(function: Callable[[Any], Any], jobs: Sequence[Any], workers: int, done: Callable[[int], None]) -> list:
    """``[function(job) for job in jobs]`` as Ray tasks, at most ``workers`` in flight; ``done(n)`` after each.
    (Inside a Ray task of ours, :func:`mrta.parallel.parallel_map` runs the jobs in that task's process instead.)"""
    ray = connect(workers)
    remote = ray.remote(num_cpus=1, max_retries=RETRIES)(_call)
    shared = ray.put(function)
    results: dict[int, Any] = {}
    pending: dict[Any, int] = {}
    queue = list(enumerate(jobs))[::-1]
    try:
        while queue or pending:
            while queue and len(pending) < max(1, workers):
                index, job = queue.pop()
                pending[remote.remote(shared, job)] = index
            finished, _ = ray.wait(list(pending), num_returns=1)
            for ref in finished:
                results[pending.pop(ref)] = result(ray, ref)
                done(1)
    except BaseException:
        for ref in pending:
            ray.cancel(ref, force=True)
        raise
    return [results[i] for i in range(len(jobs))]


def result(ray, ref):
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as exc:  # the job's own error: raise it as the local backend would
        raise exc.as_instanceof_cause() from None
    except (ray.exceptions.WorkerCrashedError, ray.exceptions.NodeDiedError) as exc:
        raise WorkerLost(
            f"a Ray worker died {RETRIES + 1} times on one job ({type(exc).__name__}); nothing was written"
        ) from None
