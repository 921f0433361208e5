"""The classical rules and the rollout search as they were before the compiled core: numpy per decision, over
:class:`~mrta.reference.sim.ReferenceEnv` for the rollouts. Kept, unchanged, for the tests that check the
compiled rules against them and for ``make bench``'s speed-ups; the schedulers of :mod:`mrta.schedulers` document
each rule. Nothing in the library uses this module.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from mrta import schedulers
from mrta.core.tables import longest_paths
from mrta.execution import ExecutionModel
from mrta.instance import Instance
from mrta.reference.sim import ReferenceEnv
from mrta.schedulers.base import Scheduler
from mrta.sim import DONE, RUNNING, Assign, Observation


@dataclass(frozen=True, eq=False)
class NominalTables:
    """Per-task nominal times of one instance under one model, indexed by global task id."""

    times: np.ndarray
    """``(num_tasks, num_robots)``: ``times[t, k - 1] = delta(d_t, k)``."""
    solo: np.ndarray
    """``delta(d_t, 1)``: the time of one robot alone, which is also its robot-time (work)."""
    tail: np.ndarray
    """Longest path of ``solo`` times from the task to a sink of its group, the task included
    (the upward rank of list scheduling)."""

    @classmethod
    def of(cls, instance: Instance, model: ExecutionModel) -> NominalTables:
        ks = np.arange(1, instance.num_robots + 1)
        times = np.array([[model.nominal_time(d, int(k)) for k in ks] for d in instance.workloads])
        solo = times[:, 0].copy()
        return cls(times=times, solo=solo, tail=longest_paths(instance, solo))

    @property
    def num_robots(self) -> int:
        return self.times.shape[1]


def remaining_work(obs: Observation, tables: NominalTables) -> np.ndarray:
    """Robot-time still ahead per task at one robot's pace: a running task's share of its workload still
    ahead (the paper's ``w1``) times ``delta(d, 1) / d``."""
    return obs.remaining_workload * (tables.solo / obs.instance.workloads)


def group_remaining_work(obs: Observation, tables: NominalTables) -> np.ndarray:
    """:func:`remaining_work` summed per group (the key of shortest-remaining-work-first)."""
    inst = obs.instance
    return np.bincount(inst.task_group, weights=remaining_work(obs, tables), minlength=inst.num_groups)


def group_critical_path(obs: Observation, tables: NominalTables) -> np.ndarray:
    """Per group, its remaining critical path: the longest tail among its unstarted tasks, and the nominal
    time still ahead of its running ones plus their successors' tails."""
    inst = obs.instance
    state = obs.task_state
    ahead = np.fmax(obs.task_expected_end - obs.time, 0.0)  # read for running tasks only (NaN before a start)
    successors_tail = tables.tail - tables.solo  # the longest tail among a task's successors
    path = np.where(state == RUNNING, ahead + successors_tail, tables.tail)
    path[state == DONE] = 0.0
    return np.maximum.reduceat(path, inst.group_offsets[:-1])  # every group has a task; every path is >= 0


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


class PriorityListScheduler(schedulers.PriorityListScheduler):
    """:class:`mrta.schedulers.PriorityListScheduler`'s arguments; its order and coalitions computed here, in numpy,
    from this module's tables."""

    def __init__(self, min_marginal_speedup: float = 0.5, locality_weight: float = 5.0):
        super().__init__(min_marginal_speedup, locality_weight)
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

    def ordered_with_tables(self, obs: Observation, tables: NominalTables) -> np.ndarray:
        tasks = obs.executable
        groups = obs.instance.task_group[tasks]
        here = np.zeros(obs.instance.num_groups + 1, dtype=bool)  # the last slot stands for the depot (-1)
        here[obs.free_robot_location] = True
        away = ~here[groups]
        score = self.group_key(obs, tables)[groups] + self.locality_weight * obs.model.transfer_time * away
        return tasks[np.lexsort((tasks, -tables.tail[tasks], score))]

    def sizes(self, obs: Observation, ordered: np.ndarray) -> np.ndarray:
        return coalition_sizes(ordered, obs.num_free, self.tables(obs), self.min_marginal_speedup)

    def compiled_rule(self) -> None:
        return None


class ShortestRemainingWork(PriorityListScheduler, schedulers.ShortestRemainingWork):
    def group_key(self, obs: Observation, tables: NominalTables) -> np.ndarray:
        return group_remaining_work(obs, tables)


class ShortestCriticalPath(PriorityListScheduler, schedulers.ShortestCriticalPath):
    def group_key(self, obs: Observation, tables: NominalTables) -> np.ndarray:
        return group_critical_path(obs, tables)


class GreedyConstructive(Scheduler):
    """GCH (Bischoff et al.): all free robots to the task that raises the sum of group completions least."""

    name = "gch"

    def act(self, obs: Observation) -> Assign:
        inst, model = obs.instance, obs.model
        tasks = obs.executable
        free = obs.num_free
        groups = inst.task_group[tasks]
        # The longest trip of the free robots to each candidate's group.
        far = model.transfer_times(obs.free_robot_location[None, :], groups[:, None]).max(axis=1)
        expected_end = obs.time + far + model.nominal_time(inst.workloads[tasks], free)
        assigned_end = np.nan_to_num(obs.task_expected_end, nan=0.0)
        partial_completion = np.maximum.reduceat(assigned_end, inst.group_offsets[:-1])[groups]
        increase = np.maximum(0.0, expected_end - partial_completion)
        best = np.lexsort((tasks, expected_end, increase))[0]
        return Assign(int(tasks[best]), free)


class MinInterfere(Scheduler):
    """MinInterfere (Zhang and Parker): free robots spread evenly over the executable tasks, largest first."""

    name = "mininterfere"

    def act(self, obs: Observation) -> Assign:
        tasks = obs.executable
        task = int(tasks[int(obs.instance.workloads[tasks].argmax())])
        return Assign(task, -(-obs.num_free // len(tasks)))


class RandomScheduler(schedulers.RandomScheduler):
    def act(self, obs: Observation) -> Assign:
        executable = obs.executable
        return Assign(int(executable[self._rng.integers(len(executable))]), obs.num_free)


class _ReferenceRollouts:
    """A search of :mod:`mrta.schedulers` over this module's rule, its rollouts on
    :class:`~mrta.reference.sim.ReferenceEnv`, one Python step at a time."""

    rule_class = ShortestRemainingWork
    env_class = ReferenceEnv

    def trials(self, env: ReferenceEnv, actions: list[Assign], unfinished: np.ndarray) -> list[float]:
        """For each action, the sum of the completion times of the ``unfinished`` groups when it is taken in a copy
        of ``env`` and the rule decides every later step."""
        costs = []
        for action in actions:
            trial = copy.deepcopy(env)  # a fresh copy of the state, its random draws included
            state, _, done, _, _ = trial.step(action)
            while not done:
                state, _, done, _, _ = trial.step(self.pilot.act(state))
            costs.append(float(trial.group_completion[unfinished].sum()))
        return costs


class Rollout(_ReferenceRollouts, schedulers.Rollout):
    pass


class NominalRollout(_ReferenceRollouts, schedulers.NominalRollout):
    pass


class Lookahead(_ReferenceRollouts, schedulers.Lookahead):
    pass
