"""A lookahead scheduler: the pilot method over a priority rule (our addition to the paper).

The pilot method (Duin and Voss 1999), or rollout algorithm (Bertsekas, Tsitsiklis and
Wu 1997), improves a constructive rule by trying each of its best few candidate actions
and completing the schedule with the rule itself. Here the rule is
:class:`~mrta.schedulers.priority.ShortestRemainingWork` and the candidates are its
``candidates`` first tasks, each with the coalition the rule would give it. Each trial
runs on the *nominal* model from the current state (``MRTAEnv.from_observation``: no
noise, no hidden congestion, each running part ending at its nominal end; without noise the
copy is exact), to the end of the episode; the candidate whose trial gives the smallest sum of completion times
of the unfinished groups is taken, ties to the rule's own first choice.

With a deterministic base rule, the rollout's schedule on the nominal model is never
worse than the rule's own (the rule's choice is among the candidates and its trial is
exactly the rule's schedule), the cost-improvement property of rollout. Under noise this
holds only in expectation of the nominal model, and the tables report what happens.
A decision costs up to ``candidates`` simulated episode remainders, in compiled code (the harness measures it).
"""

from __future__ import annotations

import numpy as np

from mrta.instance import Instance
from mrta.schedulers.base import Scheduler
from mrta.schedulers.priority import ShortestRemainingWork
from mrta.sim import Assign, MRTAEnv, Observation


class Lookahead(Scheduler):
    """Pilot method: the SRPT rule's best few actions, each tried by rolling the rule out on the nominal model."""

    name = "lookahead"
    rule_class = ShortestRemainingWork
    """The base rule: it proposes the candidates, on the real observation, and completes each trial, on the
    nominal copies."""
    env_class = MRTAEnv
    """What a copy of the state is (:meth:`~mrta.sim.MRTAEnv.from_observation`)."""

    def __init__(self, candidates: int = 3):
        if candidates < 1:
            raise ValueError("candidates must be at least 1")
        self.candidates = candidates
        self.rule = self.rule_class()
        self.pilot = self.rule_class()
        self._nominal = None

    def reset(self, instance: Instance, seed: int | None = None) -> None:
        self.rule.reset(instance, seed)
        self.pilot.reset(instance, seed)
        self._nominal = None

    def _nominal_model(self, obs: Observation):
        if self._nominal is None or self._nominal[0] is not obs.model:
            self._nominal = (obs.model, obs.model.nominal())
        return self._nominal[1]

    def act(self, obs: Observation) -> Assign:
        ordered = self.rule.priority_order(obs)
        k = self.rule.sizes(obs, ordered)
        if obs.num_free >= len(ordered) or self.candidates == 1:
            # Every executable task starts in this epoch whatever the order: nothing to choose between.
            return Assign(int(ordered[0]), int(k[0]))
        # Fewer robots than tasks: which tasks start is the choice; each candidate keeps the rule's coalition.
        options = [Assign(int(t), int(n)) for t, n in zip(ordered[: self.candidates], k, strict=False)]
        env = self.env_class.from_observation(obs, self._nominal_model(obs))
        costs = self.trials(env, options, ~obs.group_done)
        return options[int(np.argmin(costs))]  # argmin keeps the first of equal costs: the rule's own

    def trials(self, env: MRTAEnv, actions: list[Assign], unfinished: np.ndarray) -> list[float]:
        """For each action, the sum of the completion times of the ``unfinished`` groups when it is taken in
        ``env`` (a nominal copy of the state) and the rule decides every later step, in compiled code."""
        pilot = self.pilot.compiled_rule()
        return [float(row[unfinished].sum()) for row in env.rollouts(actions, pilot.rule, pilot.params)]
