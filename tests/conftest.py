"""Shared helpers: scripted schedulers and schedule checks."""

from __future__ import annotations

import signal
from collections.abc import Sequence

from mrta.schedulers import Scheduler
from mrta.sim import Action, Observation


class Scripted(Scheduler):
    """Plays a fixed list of actions, in order."""

    name = "scripted"

    def __init__(self, actions: Sequence[Action]):
        self.actions = list(actions)
        self.seen: list[Observation] = []

    def reset(self, instance, seed=None) -> None:
        self._next = iter(self.actions)
        self.seen = []

    def act(self, obs: Observation) -> Action:
        self.seen.append(obs)
        return next(self._next)


class RandomParallelism(Scheduler):
    """A random executable task with a random feasible parallelism limit: exercises the paper's (t, p)."""

    name = "random-p"

    def reset(self, instance, seed=None) -> None:
        import numpy as np

        self._rng = np.random.default_rng(seed)

    def act(self, obs: Observation) -> Action:
        from mrta.sim import SetParallelism

        task = int(self._rng.choice(obs.executable))
        feasible = [p for p, ok in enumerate(obs.limit_mask(int(obs.instance.task_group[task])), start=1) if ok]
        return SetParallelism(task, int(self._rng.choice(feasible)))


def default_sigint() -> None:
    """A child process's ``preexec_fn``: the default SIGINT. A test run started in the background (``make test &``)
    gives its children an ignored SIGINT, which a command rightly keeps ignoring; tests of Ctrl-C need the default
    that an interactive Ctrl-C meets."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
