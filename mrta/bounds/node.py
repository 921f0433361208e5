"""The lower bound of the exact search (:mod:`mrta.exact.search`) at any state of the simulator.

Per unfinished group, a critical path from the state: running tasks end when their robots' parts end; a task
starts at the first tick after its predecessors end, and works no earlier than a robot can reach its group; each
task at its fastest coalition. Then the robots' capacity: sort the groups by completion; the ``j``-th to finish
waits for all the remaining work of the first ``j`` (each task at its least robot-time, a part with successors
engaging its robot to the next tick), done by ``m`` robots from now, each giving none of its time before it is free
(or, counting the work unrounded, before it can reach one of those groups). The least sum over orders is a program
over subsets of groups. Every piece holds for noise-free and realized durations alike, and the tests check the
bound at every state of small trees against each state's true optimum.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from mrta.core.events import next_tick, robot_times, transfer
from mrta.core.state import (
    CLOCK,
    DONE,
    PARAM,
    RUNNING,
)
from mrta.instance import Instance

SUBSET_GROUPS = 12
"""Up to this many unfinished groups the capacity bound takes the best order (a program over ``2^n`` subsets);
beyond, the closed form's sorted bound."""


class Tables(NamedTuple):
    """What the bound reads of an instance and an episode, per task (global ids)."""

    order: np.ndarray
    """The tasks in a topological order."""
    preds_ptr: np.ndarray
    preds: np.ndarray
    fastest: np.ndarray
    """The least time of the task over coalition sizes (its slowest member's, under noise)."""
    least_work: np.ndarray
    """The least robot-time over sizes, each part engaging its robot to the next tick where the task has
    successors (that tick comes before its group's completion)."""
    least_time: np.ndarray
    """The least robot-time over sizes, as worked (no rounding: a robot's travel may then be counted too)."""
    has_successors: np.ndarray


@njit(cache=True)
def _tick(t: float, interval: float) -> float:
    """The first decision tick at or after ``t`` (``t`` itself when decisions are event-driven)."""
    return next_tick(t, interval) if interval > 0.0 else t


@njit(cache=True)
def _task_tables(static, has_successors: np.ndarray, robots: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = static.mean.shape[0]
    interval = static.params[PARAM.decision_interval]
    fastest = np.full(n, np.inf)
    least_work = np.full(n, np.inf)
    least_time = np.full(n, np.inf)
    times = np.empty(robots)
    for t in range(n):
        for k in range(1, robots + 1):
            mean = static.mean[t, k - 1]
            if not 0.0 < mean < math.inf:
                continue
            robot_times(static, t, k, mean, times)
            longest, work, worked = 0.0, 0.0, 0.0
            for slot in range(k):
                longest = max(longest, times[slot])
                worked += times[slot]
                work += _tick(times[slot], interval) if has_successors[t] else times[slot]
            fastest[t] = min(fastest[t], longest)
            least_work[t] = min(least_work[t], work)
            least_time[t] = min(least_time[t], worked)
    return fastest, least_work, least_time


def tables(instance: Instance, static) -> Tables:
    """The bound's tables of ``instance`` in the episode ``static`` describes."""
    order, preds = [], []
    for offset, group in zip(instance.group_offsets[:-1], instance.groups, strict=True):
        order += [int(offset) + t for t in group.topological_order]
        preds += [[int(offset) + p for p in ps] for ps in group.predecessors]
    has_successors = np.diff(static.successors_ptr) > 0
    fastest, least_work, least_time = _task_tables(static, has_successors, instance.num_robots)
    ptr = np.zeros(instance.num_tasks + 1, dtype=np.int64)
    ptr[1:] = np.cumsum([len(p) for p in preds])
    flat = np.array([p for ps in preds for p in ps], dtype=np.int64)
    return Tables(np.array(order, dtype=np.int64), ptr, flat, fastest, least_work, least_time, has_successors)


@njit(cache=True)
def task_end(s, u: int, now: float) -> float:
    """When running task ``u`` completes: its last pending part's end (``now`` if none is pending)."""
    end = now
    for r in range(s.robot_task.size):
        if s.robot_task[r] == u and s.event_end[r] < math.inf:
            end = max(end, s.event_end[r])
    return end


@njit(cache=True)
def _robots_reach(s, static, now: float, interval: float):
    """Each robot's time until it is free (its part engaged to the next tick), its time until it can work in each
    group (then its trip there, 0 from the group itself), and each group's earliest such time."""
    groups = s.group_completion.size
    robots = s.location.size
    busy = np.zeros(robots)
    for r in range(robots):
        if not s.free[r]:
            end = s.event_end[r]
            if end == math.inf:  # done with its part, held by its coalition: free when the task is
                end = task_end(s, s.robot_task[r], now)
            busy[r] = _tick(end, interval) - now
    to_work = np.empty((robots, groups))
    reach = np.full(groups, np.inf)
    for r in range(robots):
        for g in range(groups):
            to_work[r, g] = busy[r] + transfer(static, s.location[r], g)
            reach[g] = min(reach[g], to_work[r, g])
    return busy, to_work, reach


@njit(cache=True)
def _critical_paths(s, static, tb, reach, durations, now: float, interval: float, rounded: bool) -> np.ndarray:
    """Each group's latest end over its paths from ``s``: running tasks end when their parts end, a task not yet
    started lasts ``durations[task]``, starts no earlier than a robot can reach its group and than its
    predecessors end, rounded up to the next tick after each predecessor (``rounded``) or after running ones only
    (the ends of tasks not yet started are then not known times)."""
    critical = np.zeros(s.group_completion.size)
    finish = np.empty(s.task_state.size)
    for u in tb.order:
        state = s.task_state[u]
        if state == DONE:
            continue
        g = static.task_group[u]
        if state == RUNNING:
            finish[u] = task_end(s, u, now)
        else:
            ready = now
            for i in range(tb.preds_ptr[u], tb.preds_ptr[u + 1]):
                p = tb.preds[i]
                if s.task_state[p] == DONE:
                    continue
                if rounded or s.task_state[p] == RUNNING:
                    ready = max(ready, _tick(finish[p], interval))
                else:
                    ready = max(ready, finish[p])
            finish[u] = max(ready, now + reach[g]) + durations[u]
        critical[g] = max(critical[g], finish[u])
    return critical


@njit(cache=True)
def lower_bound(s, static, tb) -> float:
    """A lower bound on the sum of group completion times of every episode continuing from ``s``."""
    now = s.clock[CLOCK.time]
    interval = static.params[PARAM.decision_interval]
    groups = s.group_completion.size
    busy, to_work, reach = _robots_reach(s, static, now, interval)
    critical = _critical_paths(s, static, tb, reach, tb.fastest, now, interval, True)
    work = np.zeros((2, groups))  # rounded to ticks, and as worked
    for u in tb.order:  # in the order the sums were always taken, so that the bound stays bit for bit
        if s.task_state[u] < RUNNING:
            g = static.task_group[u]
            work[0, g] += tb.least_work[u]
            work[1, g] += tb.least_time[u]
    total = 0.0
    open_groups = np.empty(groups, dtype=np.int64)
    n_open = 0
    for g in range(groups):
        if s.group_completion[g] == s.group_completion[g]:  # finished (not nan)
            total += s.group_completion[g]
        else:
            open_groups[n_open] = g
            n_open += 1
    if n_open == 0:
        return total
    if n_open <= SUBSET_GROUPS:
        return total + _best_order(open_groups[:n_open], critical, work, busy, to_work, now)
    # the closed form's sorted bound: the j-th smallest critical path and the j smallest works
    cp = np.sort(critical[open_groups[:n_open]])
    w = np.sort(work[0, open_groups[:n_open]])
    acc = 0.0
    for j in range(n_open):
        acc += w[j]
        total += max(cp[j], now + acc / s.location.size)
    return total


@njit(cache=True)
def path_bound(s, static, tb, durations: np.ndarray) -> float:
    """The sum over the unfinished groups of their longest path from ``s``, each task not yet started lasting
    ``durations[task]`` and starting no earlier than its predecessors end (no tick rounding after a task not yet
    started: only the running tasks' ends are known), plus the finished groups' completions. With the realized
    times it is below the episode's completions; the penalized search gives it each task's least time plus charge
    (:mod:`mrta.exact.penalty` says why that bounds the completions plus the charges)."""
    now = s.clock[CLOCK.time]
    interval = static.params[PARAM.decision_interval]
    _, _, reach = _robots_reach(s, static, now, interval)
    critical = _critical_paths(s, static, tb, reach, durations, now, interval, False)
    total = 0.0
    for g in range(critical.size):
        total += s.group_completion[g] if s.group_completion[g] == s.group_completion[g] else critical[g]
    return total


@njit(cache=True)
def _best_order(open_groups, critical, work, busy, to_work, now: float) -> float:
    """``min`` over orders of the open groups of ``sum_j C_j``, where the last of a set ``S`` of groups to finish
    ends after every critical path of ``S`` and after the robots have done the work of ``S`` from now: each robot
    gives ``S`` none of the time before it is free (its part engaged to the next tick) or, counting the work
    unrounded, before it can reach a group of ``S`` (either time capped at the critical paths': a robot gives no
    more than the time there is)."""
    n = open_groups.size
    robots = to_work.shape[0]
    size = 1 << n
    best = np.full(size, np.inf)
    best[0] = 0.0
    rounded = np.zeros(size)
    worked = np.zeros(size)
    latest = np.zeros(size)
    before = np.full((size, robots), np.inf)
    for subset in range(1, size):
        low = subset & -subset
        i = 0
        while (1 << i) != low:
            i += 1
        g = open_groups[i]
        rest = subset ^ low
        rounded[subset] = rounded[rest] + work[0, g]
        worked[subset] = worked[rest] + work[1, g]
        latest[subset] = max(latest[rest], critical[g])
        span = latest[subset] - now
        engaged, away = 0.0, 0.0
        for r in range(robots):
            before[subset, r] = min(before[rest, r], to_work[r, g])
            engaged += min(busy[r], span)
            away += min(before[subset, r], span)
        end = max(latest[subset], now + (rounded[subset] + engaged) / robots, now + (worked[subset] + away) / robots)
        # the set's last group ends at ``end`` whichever it is: the best order of the others before it
        before_last = np.inf
        for j in range(n):
            if subset & (1 << j):
                before_last = min(before_last, best[subset ^ (1 << j)])
        best[subset] = before_last + end
    return best[size - 1]
