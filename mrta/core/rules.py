"""The classical rules, compiled and written once: ``srpt``, ``cpath``, MinInterfere, GCH and Random.

Each rule reads only what a scheduler may see: the state's observable fields (``clock``, ``count``,
``task_state``, ``task_start``, ``task_expected_end``, ``free``, ``location``), the instance's arrays and the
nominal model (:class:`~mrta.core.tables.NominalTables`), never the hidden congestion factors or the noise draws.
A rule runs on the simulator's own :class:`~mrta.core.state.State` (in compiled episodes and rollouts) or on
the :class:`Seen` state of an :class:`~mrta.sim.Observation` (the Python schedulers of :mod:`mrta.schedulers`);
the rules' documentation, and why each is what it is, lives with those schedulers.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from mrta.core.laws import travel
from mrta.core.state import (
    CLOCK,
    COUNT,
    DONE,
    EXECUTABLE,
    PARAM,
    RUNNING,
)

RANDOM, GCH, MININTERFERE, SRPT, CPATH = range(5)
"""Rule ids, for :func:`decide`."""
MIN_MARGINAL_SPEEDUP, LOCALITY_WEIGHT = range(2)
"""Slots of a priority rule's parameters."""


class Seen(NamedTuple):
    """The observable part of a state, as the rules read it (built from an observation)."""

    clock: np.ndarray
    count: np.ndarray
    task_state: np.ndarray
    task_start: np.ndarray
    task_expected_end: np.ndarray
    free: np.ndarray
    location: np.ndarray


@njit(cache=True, inline="always")
def executable_tasks(s) -> np.ndarray:
    return np.flatnonzero(s.task_state == EXECUTABLE)


@njit(cache=True, inline="always")
def remaining_workload(state: int, workload: float, start: float, expected_end: float, now: float) -> float:
    """The paper's ``w1`` of one task, written once: its workload before it starts, 0 once done, and while it
    runs its workload times the nominal share of its time still ahead (in ``[0, 1]``; a span that rounds to 0,
    a tiny workload, is over at once)."""
    if state == DONE:
        return 0.0
    if state != RUNNING:
        return workload
    span = expected_end - start
    fraction = (now - start) / span if span > 0 else 1.0
    return workload * min(max(1.0 - fraction, 0.0), 1.0)


@njit(cache=True)
def remaining_workloads(task_state, workloads, task_start, task_expected_end, now: float) -> np.ndarray:
    """:func:`remaining_workload` of every task (what :attr:`mrta.observation.Observation.remaining_workload`
    shows)."""
    out = np.empty(workloads.size)
    for t in range(workloads.size):
        out[t] = remaining_workload(task_state[t], workloads[t], task_start[t], task_expected_end[t], now)
    return out


@njit(cache=True, inline="always")
def group_remaining_work(s, static, tables) -> np.ndarray:
    """Per group, the robot-time still ahead at one robot's pace (the key of ``srpt``)."""
    now = s.clock[CLOCK.time]
    out = np.zeros(static.group_offsets.size - 1)
    for t in range(s.task_state.size):
        remaining = remaining_workload(s.task_state[t], static.workloads[t], s.task_start[t], s.task_expected_end[t],
                                       now)  # fmt: skip
        out[static.task_group[t]] += remaining * tables.solo_per_workload[t]
    return out


@njit(cache=True, inline="always")
def group_critical_path(s, static, tables) -> np.ndarray:
    """Per group, its remaining critical path (the key of ``cpath``)."""
    now = s.clock[CLOCK.time]
    groups = static.group_offsets.size - 1
    out = np.zeros(groups)
    for g in range(groups):
        longest = -np.inf
        for t in range(static.group_offsets[g], static.group_offsets[g + 1]):
            state = s.task_state[t]
            if state == DONE:
                path = 0.0
            elif state == RUNNING:
                path = max(s.task_expected_end[t] - now, 0.0) + (tables.tail[t] - tables.solo[t])
            else:
                path = tables.tail[t]
            longest = max(longest, path)
        out[g] = longest
    return out


@njit(cache=True, inline="always")
def priority_order(s, static, tables, group_key: np.ndarray, locality_weight: float) -> np.ndarray:
    """The executable tasks by their group's key (a free robot at the group takes ``locality_weight`` transfer
    times off it), then the longest tail, then the lower id."""
    tasks = executable_tasks(s)
    groups = static.group_offsets.size - 1
    here = np.zeros(groups + 1, dtype=np.bool_)  # the last slot stands for the depot (-1)
    for robot in range(s.free.size):
        if s.free[robot]:
            here[s.location[robot]] = True
    bonus = locality_weight * static.params[PARAM.transfer_time]
    score = np.empty(tasks.size)
    for i in range(tasks.size):
        g = static.task_group[tasks[i]]
        score[i] = group_key[g] + (0.0 if here[g] else bonus)
    # By (score, -tail, id): two stable sorts of the tasks, which come in ascending ids.
    by_tail = np.argsort(-tables.tail[tasks], kind="mergesort")
    by_score = np.argsort(score[by_tail], kind="mergesort")
    return tasks[by_tail[by_score]]


@njit(cache=True, inline="always")
def coalition_sizes(ordered: np.ndarray, free: int, tables, min_marginal_speedup: float) -> np.ndarray:
    """Robots for each task of ``ordered`` when ``free`` robots are shared among them: one each, then each spare
    robot where it adds the most speed-up, while it adds at least ``min_marginal_speedup``."""
    count = ordered.size
    k = np.ones(count, dtype=np.int64)
    spare = free - count
    cap = tables.times.shape[1]
    gain = np.empty(count)
    for _ in range(spare):
        for i in range(count):
            if k[i] >= cap:
                gain[i] = -np.inf
                continue
            task = ordered[i]
            solo = tables.solo[task]
            raw = solo / tables.times[task, k[i]] - solo / tables.times[task, k[i] - 1]
            gain[i] = np.rint(raw * 1e9) / 1e9  # equal speed-ups must tie exactly despite rounding
        best = np.argmax(gain)  # the first in priority order among equal gains
        if gain[best] < min_marginal_speedup:
            break
        k[best] += 1
    return k


@njit(cache=True, inline="always")
def priority_rule(s, static, tables, critical_path: bool, rule_params: np.ndarray) -> tuple[int, int]:
    key = group_critical_path(s, static, tables) if critical_path else group_remaining_work(s, static, tables)
    ordered = priority_order(s, static, tables, key, rule_params[LOCALITY_WEIGHT])
    k = coalition_sizes(ordered, s.count[COUNT.num_free], tables, rule_params[MIN_MARGINAL_SPEEDUP])
    return ordered[0], k[0]


@njit(cache=True, inline="always")
def mininterfere(s, static) -> tuple[int, int]:
    """The largest executable task (the lower id among equals), with ``ceil(free / executable)`` robots."""
    best, count = -1, 0
    for t in range(s.task_state.size):
        if s.task_state[t] == EXECUTABLE:
            count += 1
            if best < 0 or static.workloads[t] > static.workloads[best]:
                best = t
    free = s.count[COUNT.num_free]
    return best, -(-free // count)


@njit(cache=True, inline="always")
def gch(s, static, tables) -> tuple[int, int]:
    """All free robots to the executable task whose expected end raises its group's partial completion least."""
    tasks = executable_tasks(s)
    free = s.count[COUNT.num_free]
    now = s.clock[CLOCK.time]
    groups = static.group_offsets.size - 1
    partial = np.empty(groups)
    for g in range(groups):
        latest = -np.inf
        for t in range(static.group_offsets[g], static.group_offsets[g + 1]):
            end = s.task_expected_end[t]
            latest = max(latest, 0.0 if np.isnan(end) else end)
        partial[g] = latest
    best, best_increase, best_end = -1, 0.0, 0.0
    depot = static.params[PARAM.depot_transfer_time]
    for t in tasks:
        g = static.task_group[t]
        far = 0.0
        for robot in range(s.free.size):
            if s.free[robot]:
                far = max(far, travel(s.location[robot], g, static.params[PARAM.transfer_time], depot))
        end = now + far + tables.times[t, free - 1]
        increase = max(0.0, end - partial[g])
        if best < 0 or increase < best_increase or (increase == best_increase and end < best_end):
            best, best_increase, best_end = t, increase, end
    return best, free


@njit(cache=True, inline="always")
def random_rule(s, rng) -> tuple[int, int]:
    """All free robots to a uniformly random executable task (``rng``: a numpy ``Generator``)."""
    tasks = executable_tasks(s)
    return tasks[rng.integers(0, tasks.size)], s.count[COUNT.num_free]


@njit(cache=True, inline="always")
def decide(rule: int, s, static, tables, rule_params: np.ndarray, rng) -> tuple[int, int]:
    """Rule ``rule``'s action ``(task, robots)`` in state ``s`` (``rng``: a numpy ``Generator`` for ``RANDOM``,
    else ``None``)."""
    if rule == SRPT:
        return priority_rule(s, static, tables, False, rule_params)
    if rule == CPATH:
        return priority_rule(s, static, tables, True, rule_params)
    if rule == MININTERFERE:
        return mininterfere(s, static)
    if rule == GCH:
        return gch(s, static, tables)
    if rng is None:  # compiled away for a generator: the other rules take None, which is cheaper to pass
        return -1, 0
    return random_rule(s, rng)
