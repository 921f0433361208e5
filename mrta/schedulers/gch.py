"""GCH: the greedy constructive heuristic of Bischoff et al., made explicit.

For every executable task ``t`` of group ``g`` it estimates what the objective
(the sum of group completion times) would gain if *all* free robots were given to
``t``, and picks the task with the smallest increase. The estimate is the one of a
constructive schedule:

* the task's expected end if started now by all ``F`` free robots is
  ``f_t = now + max_r transfer(r, g) + delta(d_t, F)``, with the nominal ``delta``;
* the group's completion in the partial schedule, ``C_g``, is the latest end among
  ``g``'s assigned tasks (their nominal expected end while running, their actual end
  once done; 0 if none is assigned);
* the increase is ``max(0, f_t - C_g)``.

Ties go to the smaller ``f_t``, then to the lower task id.
"""

from __future__ import annotations

import numpy as np

from mrta.core import rules
from mrta.nominal import NominalTables
from mrta.schedulers.base import CompiledRule, Scheduler
from mrta.sim import Assign, Observation


class GreedyConstructive(Scheduler):
    """GCH (Bischoff et al.): all free robots to the task that raises the sum of group completions least."""

    name = "gch"

    def act(self, obs: Observation) -> Assign:
        seen, static = obs.core_view
        task, k = rules.gch(seen, static, NominalTables.of(obs.instance, obs.model))
        return Assign(int(task), int(k))

    def compiled_rule(self) -> CompiledRule | None:
        return CompiledRule(rules.GCH, np.zeros(2)) if type(self) is GreedyConstructive else None
