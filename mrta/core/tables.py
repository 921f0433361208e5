"""Duration tables: every ``delta(d_t, k)`` an episode can need, computed once per instance and duration law.

The compiled code reads tables only, so any :class:`~mrta.execution.DurationModel` works: the calibrated USL is
tabulated in whole arrays (the same operations as its scalar law, so the same values to the last bit), any other
law by one call per task and coalition size, where a call that fails or gives an unusable time leaves ``nan``
(the step that would use it raises the law's own error, as the law would).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from mrta.core.cache import memo
from mrta.execution import DurationModel, ExecutionModel, USLDuration
from mrta.instance import Instance


class NominalTables(NamedTuple):
    """Per-task nominal times of one instance under one model, indexed by global task id: what the classical rules
    read of the scheduler-visible model (``delta(d, k)``, no hidden congestion, no noise)."""

    times: np.ndarray
    """``(num_tasks, num_robots)``: ``times[t, k - 1] = delta(d_t, k)`` (``nan`` where the law gave no usable time)."""
    solo: np.ndarray
    """``delta(d_t, 1)``: the time of one robot alone, which is also its robot-time (work)."""
    tail: np.ndarray
    """Longest path of ``solo`` times from the task to a sink of its group, the task included (the upward rank of
    list scheduling)."""
    solo_per_workload: np.ndarray
    """``solo / workloads``: robot-time per unit of workload."""

    @property
    def num_robots(self) -> int:
        return self.times.shape[1]

    @classmethod
    def of(cls, instance: Instance, model: ExecutionModel) -> NominalTables:
        """The tables of ``instance`` under ``model``'s duration law, computed once per instance and law."""
        return nominal_tables(instance, model.duration)


def longest_paths(instance: Instance, durations: np.ndarray) -> np.ndarray:
    """For every task, the longest sum of ``durations`` along a path from it to a sink (itself included)."""
    out = np.array(durations, dtype=np.float64)
    for offset, group in zip(instance.group_offsets[:-1], instance.groups, strict=True):
        for t in reversed(group.topological_order):
            succ = group.successors[t]
            if succ:
                out[offset + t] += max(out[offset + s] for s in succ)
    return out


def duration_table(instance: Instance, duration: DurationModel, congestion: np.ndarray | None = None) -> np.ndarray:
    """``(num_tasks, num_robots)``: the law's mean per-robot time of each task with ``k`` robots, with each task's
    hidden ``congestion`` factor (default 1); ``nan`` where the law fails or gives no finite positive time."""
    workloads = instance.workloads
    ks = np.arange(1, instance.num_robots + 1)
    factors = np.ones(len(workloads)) if congestion is None else congestion
    if type(duration) is USLDuration:
        return duration.mean_time(workloads[:, None], ks[None, :], factors[:, None])
    table = np.full((len(workloads), len(ks)), np.nan)
    for t, (workload, factor) in enumerate(zip(workloads.tolist(), factors.tolist(), strict=True)):
        for k in ks.tolist():
            try:
                value = float(duration.mean_time(workload, k, factor))
            except Exception:  # noqa: BLE001 (the law's own error is raised again where the time is needed)
                continue
            if 0.0 < value < math.inf:
                table[t, k - 1] = value
    return table


def nominal_tables(instance: Instance, duration: DurationModel) -> NominalTables:
    """:class:`NominalTables` of ``instance`` under ``duration``, kept while the instance lives (per law, when the
    law is hashable, as the built-in one is; :func:`mrta.core.cache.memo`)."""
    per_law = memo(instance).setdefault("nominal_tables", {})
    try:
        return per_law[duration]
    except KeyError:
        pass
    except TypeError:  # an unhashable law: computed each time
        return _compute(instance, duration)
    tables = per_law[duration] = _compute(instance, duration)
    return tables


def _compute(instance: Instance, duration: DurationModel) -> NominalTables:
    times = duration_table(instance, duration)
    solo = times[:, 0].copy()
    return NominalTables(times, solo, longest_paths(instance, solo), solo / instance.workloads)
