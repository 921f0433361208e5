"""The rollout search given the episode's own future (ours): an oracle, not a scheduler, for measuring how much
room one step of search over ``srpt`` has under noise (notebook 09's headroom)."""

from __future__ import annotations

from mrta.instance import Instance
from mrta.schedulers.base import Oracle
from mrta.schedulers.rollout import Rollout
from mrta.sim import MRTAEnv, Observation


class ClairvoyantRollout(Rollout, Oracle):
    """The rollout search (one rollout per candidate) on forks of the episode's own environment instead of the
    nominal copy of its observation: exact under noise too, because it knows the future."""

    name = "rollout_clairvoyant"

    def __init__(self, tasks: int = 32, sizes: int = 3, budget: int = 64):
        super().__init__(tasks=tasks, sizes=sizes, samples=0, budget=budget)
        self._env: MRTAEnv | None = None

    def attach(self, env: MRTAEnv) -> None:
        self._env = env

    def reset(self, instance: Instance, seed: int | None = None) -> None:
        super().reset(instance, seed)
        self._env = None

    def exact_copy(self, obs: Observation) -> MRTAEnv:
        if self._env is None or self._env.instance is not obs.instance:
            raise RuntimeError("the clairvoyant rollout decides only in an episode the harness attached it to")
        return self._env.copy()
