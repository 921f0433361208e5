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
