"""Compile the exact search (:mod:`mrta.exact.search`), depth first and best first, the column-generation bound
(:mod:`mrta.bounds.colgen`) and the brute force the tests check them against (:mod:`mrta.exact.brute`) once
(``python -m mrta.exact.warmup``), into the disk cache beside the core's."""

from __future__ import annotations

import time


def compile_search() -> float:
    """Run the searches, the bound and the brute force once on a tiny instance; return the seconds it took."""
    from mrta.bounds.colgen import column_generation_bound
    from mrta.exact.brute import brute_force
    from mrta.exact.search import branch_and_bound
    from mrta.execution import ExecutionModel
    from mrta.warmup import tiny_instance

    started = time.perf_counter()
    for depth_first in (1.0, 0.0):
        branch_and_bound(tiny_instance(), ExecutionModel().nominal(), depth_first=depth_first)
    column_generation_bound(tiny_instance(), ExecutionModel().nominal(), exact_states=1_000)
    brute_force(tiny_instance(), ExecutionModel().nominal())
    return time.perf_counter() - started


if __name__ == "__main__":
    print(f"compiled the exact search in {compile_search():.1f} s")
