"""parallel_map: order, errors, and an interrupted map that ends at once even when its jobs are large."""

import subprocess
import sys
import textwrap

import pytest
from conftest import default_sigint

from mrta.parallel import parallel_map


def _square(x: int) -> int:
    return x * x


def _fail_on_three(x: int) -> int:
    if x == 3:
        raise ValueError("three")
    return x


@pytest.mark.parametrize("workers, chunksize", [(1, 1), (2, 1), (2, 3)])
def test_results_come_back_in_order(workers, chunksize):
    assert parallel_map(_square, list(range(10)), workers, chunksize=chunksize) == [x * x for x in range(10)]


def _tensors(count: int) -> list:
    import torch

    return [torch.full((2,), float(i)) for i in range(count)]


def test_results_with_more_tensors_than_a_process_may_open_files_come_back():
    """Training experience is many small tensors: sent as shared-memory descriptors (multiprocessing's pickler, as
    torch registers it), one chunk of them once ran a worker out of descriptors and killed it."""
    import resource

    limit = resource.getrlimit(resource.RLIMIT_NOFILE)[0]
    count = min(limit, 10**6) + 100
    first, second = parallel_map(_tensors, [count, 3], 2)
    assert len(first) == count and float(first[-1][0]) == count - 1 and len(second) == 3


def test_a_failing_job_raises_in_the_parent():
    with pytest.raises(ValueError, match="three"):
        parallel_map(_fail_on_three, list(range(8)), 2)


# Jobs of 1 MB each: when jobs travelled through the executor's call pipe, killing its readers left the feeder
# thread blocked on a full pipe and the interpreter's exit waiting for it forever.
INTERRUPTED = textwrap.dedent(
    """
    import os, signal, threading, time
    from mrta.parallel import parallel_map

    def slow(job):
        time.sleep(0.5)
        return len(job)

    threading.Timer(1.5, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
    try:
        parallel_map(slow, [bytes(1_000_000)] * 40, 2)
    except KeyboardInterrupt:
        print("interrupted")
    """
)


@pytest.mark.slow
def test_an_interrupted_map_with_large_jobs_exits_at_once():
    done = subprocess.run(
        [sys.executable, "-c", INTERRUPTED], capture_output=True, text=True, timeout=30, preexec_fn=default_sigint
    )
    assert done.stdout.strip() == "interrupted" and done.returncode == 0, done.stderr
    assert done.stderr == "", done.stderr
