"""What the scheduler-visible nominal model says about an instance, computed once.

Everything here uses only ``ExecutionModel.nominal_time`` (``delta(d, k)`` with no
hidden congestion factor and no noise) and the DAGs, so a scheduler may read it
without seeing anything it may not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrta.execution import ExecutionModel
from mrta.instance import Instance
from mrta.sim import DONE, RUNNING, Observation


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


def longest_paths(instance: Instance, durations: np.ndarray) -> np.ndarray:
    """For every task, the longest sum of ``durations`` along a path from it to a sink (itself included)."""
    out = np.array(durations, dtype=np.float64)
    for offset, group in zip(instance.group_offsets[:-1], instance.groups, strict=True):
        for t in reversed(group.topological_order):
            succ = group.successors[t]
            if succ:
                out[offset + t] += max(out[offset + s] for s in succ)
    return out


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
