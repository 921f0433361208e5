"""Priority list schedulers aimed at the sum of group completion times (our additions to the paper).

Both rules are list scheduling (Graham 1969): at every decision, order the executable
tasks by a priority and start the first. They differ in the priority of a group; the
rest is shared:

* **Within a group**, the task with the longest *tail* first: the longest path of
  single-robot nominal times from the task to a sink, the upward rank of HEFT
  (Topcuoglu et al. 2002) and of critical-path list scheduling.
* **Locality**: a task whose group has a free robot standing at it is preferred, as if
  its group's key were ``locality_weight * transfer_time`` smaller (a robot from
  elsewhere first travels ``transfer_time``, robot-time that does no work).
* **Coalition size** from the nominal law ``delta(d, k)`` alone. With ``F`` free robots
  and ``E`` executable tasks, ``F <= E`` gives every started task one robot, the most
  work-efficient size (``k delta(d, k)`` grows with ``k`` under congestion). With
  ``F > E`` every task starts, and the ``F - E`` spare robots (who would otherwise idle
  until the next event) join coalitions one at a time where they add the most speed-up
  ``delta(d, 1) / delta(d, k)``, but only while a robot adds at least
  ``min_marginal_speedup`` of a lone robot's speed: past that, congestion wastes it.
  The plan is recomputed at every call, so the decisions of one epoch are consistent.

The two group priorities:

* :class:`ShortestRemainingWork` (``srpt``): the group with the least remaining
  robot-time first. Smith's rule (1956) with unit weights, i.e. shortest processing
  time first, minimises the sum of completion times on one machine; its preemptive
  form SRPT, and SPT on parallel machines, are the classical rules for this objective.
  Here a group is the job and its remaining work the processing time.
* :class:`ShortestCriticalPath` (``cpath``): the group whose remaining critical path
  (the longest tail among its unstarted tasks, and the nominal time still ahead of its
  running ones plus their successors' tails) is shortest first: the group that could
  finish soonest is finished first.

Both read only the observation and the nominal model, never the hidden congestion
factors or the noise; both are deterministic.
"""

from __future__ import annotations

import numpy as np

from mrta.core import rules
from mrta.nominal import NominalTables
from mrta.schedulers.base import CompiledRule, Scheduler
from mrta.sim import Assign, Observation


def coalition_sizes(ordered: np.ndarray, free: int, tables: NominalTables, min_marginal_speedup: float) -> np.ndarray:
    """Robots for each task of ``ordered`` (priority order) when ``free`` robots are shared among them."""
    return rules.coalition_sizes(np.asarray(ordered, dtype=np.int64), int(free), tables, float(min_marginal_speedup))


class PriorityListScheduler(Scheduler):
    """List scheduling by :meth:`group_key` (smaller first), then longest tail, then lower id."""

    name = "priority"
    rule = -1
    """The compiled rule (:mod:`mrta.core.rules`) of a subclass whose key is compiled; -1: none."""

    def __init__(self, min_marginal_speedup: float = 0.5, locality_weight: float = 5.0):
        if not 0.0 < min_marginal_speedup <= 1.0:
            raise ValueError("min_marginal_speedup must lie in (0, 1]")
        if locality_weight < 0:
            raise ValueError("locality_weight must be non-negative")
        self.min_marginal_speedup = min_marginal_speedup
        self.locality_weight = locality_weight
        self.rule_params = np.zeros(2)
        self.rule_params[rules.MIN_MARGINAL_SPEEDUP] = min_marginal_speedup
        self.rule_params[rules.LOCALITY_WEIGHT] = locality_weight

    def tables(self, obs: Observation) -> NominalTables:
        """The nominal tables of the observation's instance and duration law (computed once per instance and law)."""
        return NominalTables.of(obs.instance, obs.model)

    def group_key(self, obs: Observation, tables: NominalTables) -> np.ndarray:
        """One number per group; the group with the smallest goes first."""
        raise NotImplementedError

    def priority_order(self, obs: Observation) -> np.ndarray:
        """The executable tasks, first to start first."""
        return self.ordered_with_tables(obs, self.tables(obs))

    def ordered_with_tables(self, obs: Observation, tables: NominalTables) -> np.ndarray:
        """:meth:`priority_order` with the instance's nominal tables given."""
        seen, static = obs.core_view
        return rules.priority_order(seen, static, tables, self.group_key(obs, tables), float(self.locality_weight))

    def act(self, obs: Observation) -> Assign:
        if self.compiled_rule() is not None:
            seen, static = obs.core_view
            task, k = rules.priority_rule(seen, static, self.tables(obs), self.rule == rules.CPATH, self.rule_params)
            return Assign(int(task), int(k))
        ordered = self.priority_order(obs)
        return Assign(int(ordered[0]), int(self.sizes(obs, ordered)[0]))

    def sizes(self, obs: Observation, ordered: np.ndarray) -> np.ndarray:
        """Robots for each task of ``ordered`` when the free robots are shared among them (:func:`coalition_sizes`)."""
        return coalition_sizes(ordered, obs.num_free, self.tables(obs), self.min_marginal_speedup)

    def compiled_rule(self) -> CompiledRule | None:
        # Only the rules themselves: a subclass may change the key or the order in Python.
        if self.rule < 0 or type(self) not in (ShortestRemainingWork, ShortestCriticalPath):
            return None
        return CompiledRule(self.rule, self.rule_params)


class ShortestRemainingWork(PriorityListScheduler):
    """Smith's rule / SRPT over groups: least remaining robot-time first."""

    name = "srpt"
    rule = rules.SRPT

    def group_key(self, obs: Observation, tables: NominalTables) -> np.ndarray:
        seen, static = obs.core_view
        return rules.group_remaining_work(seen, static, tables)


class ShortestCriticalPath(PriorityListScheduler):
    """Critical-path list scheduling: the group with the shortest remaining critical path first."""

    name = "cpath"
    rule = rules.CPATH

    def group_key(self, obs: Observation, tables: NominalTables) -> np.ndarray:
        seen, static = obs.core_view
        return rules.group_critical_path(seen, static, tables)
