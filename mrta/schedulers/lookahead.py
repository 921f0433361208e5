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

from mrta.schedulers.rollout import Rollout
from mrta.sim import Assign, Observation


class Lookahead(Rollout):
    """Pilot method: the SRPT rule's best few actions, each tried by rolling the rule out on the nominal model.

    A :class:`~mrta.schedulers.rollout.Rollout` on the nominal copy (``samples=0``) whose candidates are the
    rule's first ``candidates`` tasks at the rule's own coalition sizes, and the rule's choice alone when every
    executable task starts in this epoch whatever the order."""

    name = "lookahead"

    def __init__(self, candidates: int = 3):
        if isinstance(candidates, bool) or not isinstance(candidates, int) or candidates < 1:
            raise ValueError("candidates must be at least 1")
        super().__init__(samples=0)
        self.width = candidates

    def candidates(self, obs: Observation) -> list[Assign]:
        ordered = self.rule.priority_order(obs)
        k = self.rule.sizes(obs, ordered)
        if obs.num_free >= len(ordered) or self.width == 1:
            # Every executable task starts in this epoch whatever the order: nothing to choose between.
            return [Assign(int(ordered[0]), int(k[0]))]
        # Fewer robots than tasks: which tasks start is the choice; each candidate keeps the rule's coalition.
        return [Assign(int(t), int(n)) for t, n in zip(ordered[: self.width], k, strict=False)]
