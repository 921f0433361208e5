"""The branch and bound as a scheduler: at every decision, the best schedule of the rest of the episode on the
nominal model, searched from the state the scheduler sees, and its first action (our addition to the paper).

Without noise the nominal copy of the state is the episode itself (:meth:`~mrta.sim.MRTAEnv.from_observation`),
so a decision whose search ends within its budget is an optimal one: the exact labels a learner can imitate on
the states it visits (DAgger with an optimal teacher). A search stopped by its budget returns the best schedule
it found, never worse than its incumbents: the rollout search's episode from the same state, and the rest of the
previous decision's best schedule. So without noise an episode is never worse than its first decision's
search found, nor than the rollout search. Under noise it replans on the nominal model at every decision, as a
model-predictive controller does (the previous plan an incumbent where the simulator still accepts it).
"""

from __future__ import annotations

import math

import numpy as np

from mrta.exact.search import SearchResult, search_from
from mrta.instance import Instance
from mrta.schedulers.base import Scheduler
from mrta.schedulers.rollout import NominalRollout
from mrta.sim import Assign, MRTAEnv, Observation

REPLAN_NODES = 20_000
"""The search's budget of nodes per decision: enough to end most searches from the states of a 3x3 episode."""


class ExactReplanning(Scheduler):
    """Replanning by the branch and bound: each decision is the first action of the best schedule the search
    finds from the current state on the nominal model, within ``nodes`` searched nodes."""

    name = "exact"

    def __init__(self, nodes: int = REPLAN_NODES):
        if isinstance(nodes, bool) or not isinstance(nodes, int) or nodes < 1:
            raise ValueError(f"nodes must be a positive integer, got {nodes!r}")
        self.nodes = nodes
        self.incumbent = NominalRollout()
        self._plan: tuple[tuple[int, int], ...] = ()
        self.decided = 0
        """Decisions taken since :meth:`reset`."""
        self.proven = 0
        """Of them, those whose search ended within its budget: optimal for the nominal model."""
        self.last: SearchResult | None = None
        """The last decision's search (``None`` where the state had one action only)."""

    def reset(self, instance: Instance, seed: int | None = None) -> None:
        self.incumbent.reset(instance, seed)
        self._plan, self.last = (), None
        self.decided = self.proven = 0

    def act(self, obs: Observation) -> Assign:
        self.decided += 1
        plan, self._plan, self.last = self._plan, (), None
        if len(obs.executable) == 1 and obs.num_free == 1:  # the only action
            self.proven += 1
            self._plan = plan[1:]
            return Assign(int(obs.executable[0]), 1)
        upper = min(self._rollout(obs), self._replayed(obs, plan))
        self.last = result = search_from(MRTAEnv.from_observation(obs), upper, self.nodes)
        self.proven += result.proven
        self._plan = result.actions[1:]
        task, k = result.actions[0]
        return Assign(task, k)

    def _rollout(self, obs: Observation) -> tuple[float, tuple[tuple[int, int], ...]]:
        """The rollout search's episode from the state: its value on the search's scale
        (:func:`~mrta.exact.search.search_from`) and its actions."""
        env = MRTAEnv.from_observation(obs)
        seen, actions = obs, []
        while not env.done:
            action = self.incumbent.act(seen)
            actions.append((action.task, action.robots))
            seen, _, _, _, _ = env.step(action)
        return _value(env), tuple(actions)

    @staticmethod
    def _replayed(obs: Observation, plan: tuple[tuple[int, int], ...]) -> tuple[float, tuple[tuple[int, int], ...]]:
        """``plan`` played from the state, its value on the search's scale (``inf`` if the simulator refuses it or
        it ends before the episode does)."""
        if not plan:  # none yet (the episode's first decision)
            return math.inf, plan
        env = MRTAEnv.from_observation(obs)
        try:
            for task, k in plan:
                env.step(Assign(task, k))
        except (ValueError, RuntimeError):
            return math.inf, plan
        return (_value(env), plan) if env.done else (math.inf, plan)


def _value(env: MRTAEnv) -> float:
    """A finished copy's sum of the completions it has seen, over the groups: the search's scale."""
    return float(np.nansum(env.group_completion)) / env.instance.num_groups


__all__ = ["REPLAN_NODES", "ExactReplanning"]
