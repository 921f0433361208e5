"""Random: a uniformly random executable task gets all free robots (the paper's first baseline)."""

from __future__ import annotations

import numpy as np

from mrta.instance import Instance
from mrta.schedulers.base import Scheduler
from mrta.sim import Assign, Observation


class RandomScheduler(Scheduler):
    """Random: all free robots to a uniformly random executable task."""

    name = "random"

    def __init__(self) -> None:
        self._rng = np.random.default_rng(0)

    def reset(self, instance: Instance, seed: int | None = None) -> None:
        self._rng = np.random.default_rng(seed)

    def act(self, obs: Observation) -> Assign:
        executable = obs.executable
        return Assign(int(executable[self._rng.integers(len(executable))]), obs.num_free)
