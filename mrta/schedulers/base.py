"""The one interface every scheduler implements, heuristic or learned."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from mrta.instance import Instance
from mrta.sim import Action, MRTAEnv, Observation


class Scheduler(ABC):
    """Chooses one action per decision epoch.

    The harness calls :meth:`reset` once per episode, with the episode's seed, then
    :meth:`act` at every decision. A scheduler that draws random numbers must draw
    them from a generator seeded in :meth:`reset`, never from global state.
    """

    name: str = "scheduler"

    def reset(self, instance: Instance, seed: int | None = None) -> None:  # noqa: B027 (optional hook)
        """Prepare for a new episode on ``instance``."""

    @abstractmethod
    def act(self, obs: Observation) -> Action:
        """The action for this decision; it must be feasible in ``obs``."""

    def compiled_rule(self) -> CompiledRule | None:
        """The compiled rule that decides as :meth:`act` does, if this scheduler is one: the harness then plays
        its whole episode in compiled code (:meth:`~mrta.sim.MRTAEnv.run`), with the same decisions."""
        return None


class CompiledRule(NamedTuple):
    """A rule of :mod:`mrta.core.rules`, with its parameters and the generator its random choices come from."""

    rule: int
    params: np.ndarray
    rng: np.random.Generator | None = None


class Oracle(Scheduler):
    """A diagnostic, not a scheduler a system could run: the harness hands it the episode's environment itself.

    :func:`mrta.evaluate.run_episode` calls :meth:`attach` after every reset, with the environment whose hidden
    state (the congestion factors, every future noise draw) a legal scheduler never sees. What an oracle scores
    bounds nothing about legal schedulers by itself; it measures what knowing the future is worth
    (:mod:`mrta.replication.experiments.headroom`)."""

    @abstractmethod
    def attach(self, env: MRTAEnv) -> None:
        """The environment of the episode that has just been reset."""
