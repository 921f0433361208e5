"""Compile every entry point of the compiled core (:mod:`mrta.core`) and the exact search once (``python -m
mrta.warmup``): what a fresh machine pays before its first episode, and then never again, since the compiled code is
cached on disk."""

from __future__ import annotations

import time

import numpy as np


def _tiny_instance():
    from mrta.instance import Instance, TaskGroup

    return Instance(2, (TaskGroup((1.0, 2.0, 3.0), ((0, 1), (0, 2))), TaskGroup((2.0,))))


def compile_all() -> float:
    """Run each compiled path once on a tiny instance (an episode of each rule, stepped and whole, the copies
    and the searches); return the seconds it took."""
    from mrta.execution import ExecutionModel
    from mrta.schedulers import SCHEDULERS, make_scheduler
    from mrta.sim import MRTAEnv

    started = time.perf_counter()
    instance = _tiny_instance()
    for model in (ExecutionModel(), ExecutionModel().nominal()):
        for name in SCHEDULERS:
            scheduler = make_scheduler(name)
            scheduler.reset(instance, 0)
            env = MRTAEnv(instance, model)
            obs, _ = env.reset(seed=0)
            while not env.done:  # one step at a time: the rules on observations, the searches
                obs, *_ = env.step(scheduler.act(obs))
            compiled = scheduler.compiled_rule()
            if compiled is not None:  # the whole episode in compiled code, as the harness plays a rule
                env.reset(seed=0)
                env.run(*compiled)
        env = MRTAEnv(instance, model)
        env.reset(seed=0)
        MRTAEnv.from_observation(env._observation(), rng=np.random.default_rng(0))
    return time.perf_counter() - started


def compile_search() -> float:
    """Compile the exact search (:mod:`mrta.exact.search`), depth first and best first, and the
    column-generation bound (:mod:`mrta.exact.colgen`); return the seconds."""
    from mrta.exact.colgen import column_generation_bound
    from mrta.exact.search import branch_and_bound
    from mrta.execution import ExecutionModel

    started = time.perf_counter()
    for depth_first in (1.0, 0.0):
        branch_and_bound(_tiny_instance(), ExecutionModel().nominal(), depth_first=depth_first)
    column_generation_bound(_tiny_instance(), ExecutionModel().nominal())
    return time.perf_counter() - started


_LOADED = False


def load() -> None:
    """Load every compiled path into this process once (from the disk cache; compiled first on a cold one), so
    that the workers a pool forks from it inherit the code instead of each loading it again."""
    global _LOADED
    if not _LOADED:
        compile_all()
        _LOADED = True


if __name__ == "__main__":
    print(f"compiled in {compile_all() + compile_search():.1f} s")
