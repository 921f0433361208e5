"""MinInterfere of Zhang and Parker, restricted to executable tasks as the paper does.

It starts as many executable tasks as possible as soon as possible, spreading the
free robots evenly: with ``F`` free robots and ``E`` executable tasks, the task
chosen gets ``ceil(F / E)`` robots. Called repeatedly within one decision epoch
this splits the robots as evenly as integers allow (shares differ by at most one,
larger shares first) and, when ``E >= F``, starts ``F`` tasks with one robot each.
Tasks are taken largest workload first, ties by lower id: the paper does not give
an order, and longest-first keeps the big tasks from becoming stragglers.
"""

from __future__ import annotations

import numpy as np

from mrta.core import rules
from mrta.schedulers.base import CompiledRule, Scheduler
from mrta.sim import Assign, Observation


class MinInterfere(Scheduler):
    """MinInterfere (Zhang and Parker): free robots spread evenly over the executable tasks, largest first."""

    name = "mininterfere"

    def act(self, obs: Observation) -> Assign:
        seen, static = obs.core_view
        task, k = rules.mininterfere(seen, static)
        return Assign(int(task), int(k))

    def compiled_rule(self) -> CompiledRule | None:
        return CompiledRule(rules.MININTERFERE, np.zeros(2)) if type(self) is MinInterfere else None
