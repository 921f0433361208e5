"""Random: a uniformly random executable task gets all free robots (the paper's first baseline)."""

from __future__ import annotations

import numpy as np

from mrta.core import rules
from mrta.instance import Instance
from mrta.schedulers.base import CompiledRule, Scheduler
from mrta.sim import Assign, Observation


class RandomScheduler(Scheduler):
    """Random: all free robots to a uniformly random executable task."""

    name = "random"

    def __init__(self) -> None:
        self._rng = np.random.default_rng(0)

    def reset(self, instance: Instance, seed: int | None = None) -> None:
        self._rng = np.random.default_rng(seed)

    def act(self, obs: Observation) -> Assign:
        seen, _ = obs.core_view
        task, k = rules.random_rule(seen, self._rng)
        return Assign(int(task), int(k))

    def compiled_rule(self) -> CompiledRule | None:
        return CompiledRule(rules.RANDOM, np.zeros(2), self._rng) if type(self) is RandomScheduler else None
