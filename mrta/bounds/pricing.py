"""The column generation's pricing, compiled: one task group's cheapest schedule under the master's duals.

A schedule's priced value is ``C + sum_t pi_t use(t)``: the group's completion and its robots engaged at each
tick, counted in the schedule's favour (never more than the simulator engages).

Pricing is exact by dynamic programming over ticks on a relaxation of the DAG: each task keeps one successor, so
the group is an in-forest whose schedules decompose (a task's cost given the tick by which it must be done, summed
over the predecessors that kept it). Dropping edges only adds schedules, so the least value stays a least value.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from mrta.core.events import robot_times

EPS = 1e-9
"""Relative slack of tick rounding: a time within it of a tick counts as on the tick."""


@njit(cache=True)
def ticks_at(t: float, interval: float) -> int:
    """The whole ticks from 0 to the first tick at or after ``t``, never more than the simulator's clock counts
    (a time within :data:`EPS` above a tick counts as on it)."""
    return max(0, int(math.ceil(t / interval - EPS * max(1.0, t / interval))))


@njit(cache=True)
def task_times(static, robots: int) -> tuple[np.ndarray, np.ndarray]:
    """Each robot's time per task and size, sorted (``inf``: no usable time), and the slowest robot's."""
    n = static.mean.shape[0]
    times = np.full((n, robots, robots), np.inf)
    slowest = np.full((n, robots), np.inf)
    out = np.empty(robots)
    for t in range(n):
        for k in range(1, robots + 1):
            mean = static.mean[t, k - 1]
            if not 0.0 < mean < math.inf:
                continue
            robot_times(static, t, k, mean, out)
            ok = True
            for i in range(k):
                if not 0.0 < out[i] < math.inf:
                    ok = False
            if not ok:
                continue
            times[t, k - 1, :k] = np.sort(out[:k])
            slowest[t, k - 1] = times[t, k - 1, k - 1]
    return times, slowest


@njit(cache=True)
def slots(times_tk, k: int, travel: float, interval: float, coalition: bool, out) -> None:
    """How many ticks each of the ``k`` robots stays engaged from its assignment, into ``out[:k]``."""
    end = travel + times_tk[k - 1]
    for i in range(k):
        out[i] = ticks_at(end if coalition else travel + times_tk[i], interval)


@njit(cache=True)
def _engaged(prefix, a: int, spans, k: int) -> float:
    """The dual weight of ``k`` robots engaged from tick ``a`` for ``spans[:k]`` ticks (``prefix``: cumulative)."""
    total = 0.0
    for r in range(k):
        total += prefix[min(a + spans[r], prefix.size - 1)] - prefix[a]
    return total


@njit(cache=True)
def price_from(tasks, rpreds_ptr, rpreds, sinks, times, slowest, prefix, robots, first, travel_first, interval,
               coalition, horizon, deadline, arg_a, arg_k, h, release, floor):  # fmt: skip
    """The least priced value of one group's relaxed schedules whose first assignment is at tick ``first`` (its
    tasks there travelling ``travel_first``), ``inf`` if none; ``prefix``: the cumulative ``pi``. Task ``i`` is
    assigned no earlier than tick ``release[i]`` and the group completes no earlier than ``floor`` (its tasks
    already running, from a state of an episode; zeros and 0 from its start). Fills the argmins ``arg_a``,
    ``arg_k`` (per task and tick by which it must be done) and returns the chosen sinks' ``(a, k)``."""
    n = tasks.size
    ticks = h.shape[1]
    h[:, :] = np.inf
    spans = np.empty(robots, dtype=np.int64)
    cand_c = np.empty(0)
    cand_v = np.empty(0)
    cand_s = np.empty(0, dtype=np.int64)
    cand_a = np.empty(0, dtype=np.int64)
    cand_k = np.empty(0, dtype=np.int64)
    count = 0
    is_sink = np.zeros(n, dtype=np.bool_)
    for s in sinks:
        is_sink[s] = True
    capacity = sinks.size * (horizon - first) * robots
    if capacity > 0:
        cand_c = np.empty(capacity)
        cand_v = np.empty(capacity)
        cand_s = np.empty(capacity, dtype=np.int64)
        cand_a = np.empty(capacity, dtype=np.int64)
        cand_k = np.empty(capacity, dtype=np.int64)
    for i in range(n):  # a topological order of the group
        t = tasks[i]
        best_at = np.full(ticks, np.inf)
        best_a = np.full(ticks, -1, dtype=np.int64)
        best_k = np.full(ticks, -1, dtype=np.int64)
        for a in range(max(first, release[i]), horizon):
            base = 0.0
            for j in range(rpreds_ptr[i], rpreds_ptr[i + 1]):
                base += h[rpreds[j], a]
            if base == np.inf:
                continue
            travel = travel_first if a == first else 0.0
            for k in range(1, robots + 1):
                if slowest[t, k - 1] == np.inf:
                    continue
                completion = a * interval + travel + slowest[t, k - 1]
                if completion > deadline:
                    continue
                slots(times[t, k - 1], k, travel, interval, coalition, spans)
                value = base + _engaged(prefix, a, spans, k)
                if is_sink[i]:
                    cand_c[count], cand_v[count], cand_s[count] = completion, value, i
                    cand_a[count], cand_k[count] = a, k
                    count += 1
                else:
                    ready = min(a + ticks_at(travel + slowest[t, k - 1], interval), ticks - 1)
                    if value < best_at[ready]:
                        best_at[ready], best_a[ready], best_k[ready] = value, a, k
        if not is_sink[i]:
            run, ra, rk = np.inf, -1, -1
            for e in range(ticks):
                if best_at[e] < run:
                    run, ra, rk = best_at[e], best_a[e], best_k[e]
                h[i, e], arg_a[i, e], arg_k[i, e] = run, ra, rk
    # every sink done by D: D plus each sink's cheapest way to be done by D, least over D
    order = np.argsort(cand_c[:count], kind="mergesort")
    per_sink = np.full(n, np.inf)
    per_a = np.full(n, -1, dtype=np.int64)
    per_k = np.full(n, -1, dtype=np.int64)
    best, chosen_a, chosen_k = np.inf, per_a.copy(), per_k.copy()
    for idx in order:
        s = cand_s[idx]
        if cand_v[idx] < per_sink[s]:
            per_sink[s], per_a[s], per_k[s] = cand_v[idx], cand_a[idx], cand_k[idx]
        total = max(cand_c[idx], floor)
        for q in sinks:
            total += per_sink[q]
        if total < best:
            best, chosen_a, chosen_k = total, per_a.copy(), per_k.copy()
    return best, chosen_a, chosen_k


@njit(cache=True)
def column_use(tasks, times, robots, a_of, k_of, first, travel_first, interval, coalition, columns_ticks):
    """A schedule's robots engaged per tick, each task ``i`` assigned at ``a_of[i]`` with ``k_of[i]`` robots."""
    use = np.zeros(columns_ticks)
    spans = np.empty(robots, dtype=np.int64)
    for i in range(tasks.size):
        a, k = a_of[i], k_of[i]
        slots(times[tasks[i], k - 1], k, travel_first if a == first else 0.0, interval, coalition, spans)
        for r in range(k):
            for j in range(a, min(a + spans[r], columns_ticks)):
                use[j] += 1.0
    return use


@njit(cache=True)
def relaxed_schedule(rpreds_ptr, rpreds, sinks, arg_a, arg_k, sink_a, sink_k):
    """The relaxed program's argmin read back from its tables, each task's ``(a, k)`` (a task is the relaxed
    predecessor of one task only, so each is chosen once)."""
    n = rpreds_ptr.size - 1
    a_of = np.full(n, -1, dtype=np.int64)
    k_of = np.full(n, -1, dtype=np.int64)
    for s in sinks:
        a_of[s], k_of[s] = sink_a[s], sink_k[s]
    for i in range(n - 1, -1, -1):  # successors before predecessors
        if a_of[i] < 0:
            continue
        for j in range(rpreds_ptr[i], rpreds_ptr[i + 1]):
            p = rpreds[j]
            a_of[p], k_of[p] = arg_a[p, a_of[i]], arg_k[p, a_of[i]]
    return a_of, k_of
