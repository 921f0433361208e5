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

from mrta.instance import Instance
from mrta.nominal import NominalTables, group_critical_path, group_remaining_work
from mrta.schedulers.base import Scheduler
from mrta.sim import Assign, Observation


def coalition_sizes(ordered: np.ndarray, free: int, tables: NominalTables, min_marginal_speedup: float) -> np.ndarray:
    """Robots for each task of ``ordered`` (priority order) when ``free`` robots are shared among them."""
    count = len(ordered)
    k = np.ones(count, dtype=np.int64)
    spare = free - count
    if spare <= 0:
        return k
    solo = tables.solo[ordered]
    times = tables.times[ordered]
    cap = tables.num_robots
    for _ in range(spare):
        grow = np.minimum(k, cap - 1)  # index of delta(d, k + 1)
        gain = solo / times[np.arange(count), grow] - solo / times[np.arange(count), k - 1]
        gain = np.round(gain, 9)  # equal speed-ups (same k, any workload) must tie exactly despite rounding
        gain[k >= cap] = -np.inf
        best = int(np.argmax(gain))  # the first in priority order among equal gains
        if gain[best] < min_marginal_speedup:
            break
        k[best] += 1
    return k


class PriorityListScheduler(Scheduler):
    """List scheduling by :meth:`group_key` (smaller first), then longest tail, then lower id."""

    name = "priority"

    def __init__(self, min_marginal_speedup: float = 0.5, locality_weight: float = 5.0):
        if not 0.0 < min_marginal_speedup <= 1.0:
            raise ValueError("min_marginal_speedup must lie in (0, 1]")
        if locality_weight < 0:
            raise ValueError("locality_weight must be non-negative")
        self.min_marginal_speedup = min_marginal_speedup
        self.locality_weight = locality_weight
        self._tables: NominalTables | None = None
        self._for: tuple | None = None

    def reset(self, instance: Instance, seed: int | None = None) -> None:
        self._tables, self._for = None, None

    def tables(self, obs: Observation) -> NominalTables:
        """The nominal tables of the observation's instance and duration law, computed once per episode."""
        key = (obs.instance, obs.model.duration)
        if self._for is None or self._for[0] is not key[0] or self._for[1] is not key[1]:
            self._tables, self._for = NominalTables.of(obs.instance, obs.model), key
        return self._tables

    def group_key(self, obs: Observation, tables: NominalTables) -> np.ndarray:
        """One number per group; the group with the smallest goes first."""
        raise NotImplementedError

    def priority_order(self, obs: Observation) -> np.ndarray:
        """The executable tasks, first to start first."""
        return self.ordered_with_tables(obs, self.tables(obs))

    def ordered_with_tables(self, obs: Observation, tables: NominalTables) -> np.ndarray:
        """:meth:`priority_order` with the instance's nominal tables given."""
        tasks = obs.executable
        groups = obs.instance.task_group[tasks]
        here = np.zeros(obs.instance.num_groups + 1, dtype=bool)  # the last slot stands for the depot (-1)
        here[obs.free_robot_location] = True
        away = ~here[groups]
        score = self.group_key(obs, tables)[groups] + self.locality_weight * obs.model.transfer_time * away
        return tasks[np.lexsort((tasks, -tables.tail[tasks], score))]

    def act(self, obs: Observation) -> Assign:
        ordered = self.priority_order(obs)
        k = coalition_sizes(ordered, obs.num_free, self.tables(obs), self.min_marginal_speedup)
        return Assign(int(ordered[0]), int(k[0]))


class ShortestRemainingWork(PriorityListScheduler):
    """Smith's rule / SRPT over groups: least remaining robot-time first."""

    name = "srpt"

    def group_key(self, obs: Observation, tables: NominalTables) -> np.ndarray:
        return group_remaining_work(obs, tables)


class ShortestCriticalPath(PriorityListScheduler):
    """Critical-path list scheduling: the group with the shortest remaining critical path first."""

    name = "cpath"

    def group_key(self, obs: Observation, tables: NominalTables) -> np.ndarray:
        return group_critical_path(obs, tables)
