"""Compile every entry point of the compiled core (:mod:`mrta.core`) once (``python -m mrta.warmup``): what a fresh
machine pays before its first episode, and then never again, since the compiled code is cached on disk. The exact
search, above the core, has its own (:mod:`mrta.exact.warmup`): this module imports nothing above the simulator and
the schedulers, since the harness (:mod:`mrta.evaluate`) loads it."""

from __future__ import annotations

import contextlib
import time

import numpy as np


def tiny_instance():
    from mrta.instance import Instance, TaskGroup

    return Instance(2, (TaskGroup((1.0, 2.0, 3.0), ((0, 1), (0, 2))), TaskGroup((2.0,))))


def compile_all() -> float:
    """Run each compiled path once on a tiny instance (an episode of each rule, stepped and whole, the copies
    and the searches); return the seconds it took."""
    from mrta.execution import ExecutionModel
    from mrta.schedulers import SCHEDULERS, make_scheduler
    from mrta.sim import MRTAEnv

    started = time.perf_counter()
    instance = tiny_instance()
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
        model.transfer_times(np.array([-1, 0]), np.array([0, 1]))  # the travel rule over arrays, from Python
    return time.perf_counter() - started


_LOADED = False
_WARM = "warm"
"""The file in the cache folder that says every path of the core compiled there."""


def load(announce: bool = False) -> None:
    """Load every compiled path into this process once (from the disk cache; compiled first on a cold one), so
    that no decision time counts compilation and the workers a pool forks from this process inherit the code.
    ``announce``: on a cold cache, say on stderr that it compiles, and how long it took."""
    global _LOADED
    if _LOADED:
        return
    import sys

    from mrta.core import cache_folder

    marker = cache_folder() / _WARM
    cold = not marker.exists()
    if cold and announce:
        print("mrta: compiling the simulation core once (cached for every later command; a minute or two)",
              file=sys.stderr, flush=True)  # fmt: skip
    seconds = compile_all()
    _LOADED = True
    if cold:
        if announce:
            print(f"mrta: compiled in {seconds:.0f} s", file=sys.stderr, flush=True)
        with contextlib.suppress(OSError):  # a read-only cache: the next command only announces again
            marker.touch()


if __name__ == "__main__":
    started = time.perf_counter()
    load()
    print(f"compiled the core in {time.perf_counter() - started:.1f} s")
