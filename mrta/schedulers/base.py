"""The one interface every scheduler implements, heuristic or learned."""

from __future__ import annotations

from abc import ABC, abstractmethod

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


class Oracle(Scheduler):
    """A diagnostic, not a scheduler a system could run: the harness hands it the episode's environment itself.

    :func:`mrta.evaluate.run_episode` calls :meth:`attach` after every reset, with the environment whose hidden
    state (the congestion factors, every future noise draw) a legal scheduler never sees. What an oracle scores
    bounds nothing about legal schedulers by itself; it measures what knowing the future is worth
    (:mod:`mrta.replication.headroom`)."""

    @abstractmethod
    def attach(self, env: MRTAEnv) -> None:
        """The environment of the episode that has just been reset."""
