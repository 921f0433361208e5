"""One task group's cheapest schedule under tick prices, exactly: a dynamic program over ticks (ours).

The column generation (:mod:`mrta.bounds.colgen`) prices each group's schedules. The in-forest program of
:mod:`mrta.bounds.pricing` is fast but relaxes twice: it drops DAG edges, and it lets a group engage more robots
at a tick than there are (its branches run side by side). This program keeps every edge and at most ``m`` robots
engaged at every tick, so each schedule it prices is one the group could run alone:

* a state at tick ``t``, before its decisions, is the set of tasks done (ready for their successors by ``t``) and
  the running tasks, each with its coalition size, its travel and the tick it is done;
* a decision starts any executable tasks with any sizes, at most the free robots in all (none: robots idle);
* a task's robots are engaged from its assignment to the tick it is done; the tasks of the group's first tick
  travel in from outside (the depot's time at tick 0, the shorter of the depot's and a transfer's later), later
  tasks travel nothing (the robots may stand at the group);
* the cost is the priced use of robots, ``sum_t pi_t engaged(t)``, plus the group's completion, the last task's.

States with the same tasks done and the same running tasks (size, travel, done tick) are merged, the cheaper kept.
It applies where every robot of a coalition takes the same time (noise-free), tasks are at most
:data:`MAX_TASKS`, running tasks at most :data:`MAX_RUNNING`, and the states of a tick stay within ``max_states``;
elsewhere it returns ``nan`` and the caller falls back on the relaxation.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numba.typed import Dict

import mrta.core  # noqa: F401  (the compiled code's cache folder, set before numba decorates)

MAX_TASKS = 16
"""Tasks of a group the program takes (a task is 4 bits of a state's key)."""
MAX_RUNNING = 8
"""Running tasks of a state the program takes (so at most this many robots; two to an int64 of its key)."""
_KEY = types.UniTuple(types.int64, 5)


@njit(cache=True)
def _decode(e: np.int64) -> tuple[int, int, int, int]:
    """A running task's entry: its task, size, travel class and done tick."""
    return int((e >> 13) & 15), int((e >> 19) & 15), int((e >> 17) & 3), int(e & 8191)


@njit(cache=True)
def _encode(task: int, k: int, travel_class: int, ready: int) -> np.int64:
    return np.int64((k << 19) | (travel_class << 17) | (task << 13) | ready)


@njit(cache=True)
def _pack(done: int, entries: np.ndarray, count: int):
    """A state's key, exact: the done mask, then the running tasks' 23-bit entries, sorted, two to an int64."""
    s = np.sort(entries[:count])
    words = np.zeros(4, dtype=np.int64)
    for j in range(count):
        words[j // 2] |= (s[j] + 1) << (32 * (j % 2))
    return (np.int64(done), words[0], words[1], words[2], words[3])


@njit(cache=True)
def price_group(pred_mask, span, offset, tail, prefix, m: int, horizon: int, deadline: float, interval: float,
                upper: float, max_states: int, out_a, out_k) -> float:  # fmt: skip
    """The least ``completion + sum_t pi_t engaged(t)`` over the group's schedules (module docstring), ``inf`` if
    none is priced below ``upper``, ``nan`` where the states of a tick exceed ``max_states``; the argmin's
    assignment tick and size per task into ``out_a``, ``out_k``.

    Per task ``i``, size ``k`` (index ``k - 1``) and travel class ``c`` (0: none; 1: the depot's, at tick 0; 2:
    the group's first tick later): ``span[i, k-1, c]`` the ticks it keeps its robots and is done after (negative:
    no usable time; at most 8191 ticks) and ``offset[i, k-1, c]`` its completion after its assignment tick's time.
    ``pred_mask[i]``: its predecessors. ``tail[i]``: its least time to the group's end from its assignment (its
    own and its successors' least times, over every size and class). ``prefix``: the cumulative tick prices.
    Assignments come before ``horizon``, completions by ``deadline``.

    A state whose cost so far plus a bound on the rest reaches ``upper`` (or the best found) is dropped. The bound:
    each unstarted task's least priced use from the tick its predecessors can be done by; a completion no earlier
    than any running task's, than any unstarted task's earliest tick plus its ``tail``, nor than the tick by
    which ``m`` robots a tick can do the robot-ticks left."""
    n = pred_mask.size
    if n > MAX_TASKS or m > MAX_RUNNING:
        return math.nan
    full = (1 << n) - 1
    ticks = prefix.size - 1
    best = upper
    found = False
    # the least priced use of each task assigned at tick t or later
    rest = np.full((n, horizon + 1), math.inf)
    for i in range(n):
        for a in range(horizon - 1, -1, -1):
            least = rest[i, a + 1]
            for k in range(1, m + 1):
                for c in range(span.shape[2]):
                    sp = span[i, k - 1, c]
                    if sp >= 0:
                        least = min(least, k * (prefix[min(a + sp, ticks)] - prefix[a]))
            rest[i, a] = least
    shortest = np.empty(n, dtype=np.int64)  # each task's fewest ticks from assignment to done
    for i in range(n):
        shortest[i] = 1 << 30
        for k in range(1, m + 1):
            for c in range(span.shape[2]):
                if span[i, k - 1, c] >= 0:
                    shortest[i] = min(shortest[i], span[i, k - 1, c])
    fewest = np.empty(n, dtype=np.int64)  # each task's fewest robot-ticks
    for i in range(n):
        fewest[i] = 1 << 30
        for k in range(1, m + 1):
            for c in range(span.shape[2]):
                if span[i, k - 1, c] >= 0:
                    fewest[i] = min(fewest[i], k * span[i, k - 1, c])
    earliest = np.zeros(n, dtype=np.int64)
    layers = []
    for _ in range(2):
        layers.append(
            (
                np.empty(max_states),
                np.empty(max_states, dtype=np.int64),
                np.empty((max_states, MAX_RUNNING), dtype=np.int64),
                np.empty(max_states, dtype=np.int64),
                np.empty((max_states, n), dtype=np.int16),
                np.empty((max_states, n), dtype=np.int16),
            )
        )
    cost, done_of, ent, cnt, a_of, k_of = layers[0]
    cost[0], done_of[0], cnt[0] = 0.0, 0, 0
    a_of[0, :], k_of[0, :] = -1, -1
    size = 1
    execs = np.empty(n, dtype=np.int64)
    alloc = np.zeros(n, dtype=np.int64)
    running = np.empty(MAX_RUNNING, dtype=np.int64)
    scratch = np.empty(MAX_RUNNING, dtype=np.int64)
    for t in range(horizon):
        n_cost, n_done, n_ent, n_cnt, n_a, n_k = layers[(t + 1) % 2]
        index = Dict.empty(key_type=_KEY, value_type=types.int64)
        n_size = 0
        for s in range(size):
            done, count, engaged, started, latest_running = done_of[s], 0, 0, done_of[s], -math.inf
            for j in range(cnt[s]):  # tasks done by t free their robots
                task, k, c, ready = _decode(ent[s, j])
                started |= 1 << task
                if ready <= t:
                    done |= 1 << task
                else:
                    running[count] = ent[s, j]
                    count += 1
                    engaged += k
                    latest_running = max(latest_running, (ready - span[task, k - 1, c]) * interval
                                         + offset[task, k - 1, c])  # fmt: skip
            free = m - engaged
            travel_class = 0 if started != 0 else (1 if t == 0 else 2)
            n_exec = 0
            for i in range(n):
                if not (started >> i) & 1 and (pred_mask[i] & done) == pred_mask[i]:
                    execs[n_exec] = i
                    n_exec += 1
            alloc[:n_exec] = 0
            used_alloc = 0
            while True:  # every allocation of at most `free` robots to the executable tasks (an odometer)
                used, newly, extra, latest, valid, now_started = 0, 0, 0.0, latest_running, True, started
                for j in range(n_exec):
                    k = alloc[j]
                    if k == 0:
                        continue
                    i = execs[j]
                    sp = span[i, k - 1, travel_class]
                    done_at = t * interval + offset[i, k - 1, travel_class]
                    used += k
                    if sp < 0 or done_at > deadline or used > free:
                        valid = False
                        break
                    scratch[newly] = _encode(i, k, travel_class, t + sp)
                    newly += 1
                    extra += k * (prefix[min(t + sp, ticks)] - prefix[t])
                    latest = max(latest, done_at)
                    now_started |= 1 << i
                total = cost[s] + extra
                if valid and now_started == full:  # the last tasks start: the completion is the latest one's
                    if total + latest < best:
                        best, found = total + latest, True
                        out_a[:] = a_of[s]
                        out_k[:] = k_of[s]
                        for j in range(n_exec):
                            if alloc[j] > 0:
                                out_a[execs[j]], out_k[execs[j]] = t, alloc[j]
                elif valid and t + 1 < horizon:
                    # the rest's bound: each unstarted task no earlier than its predecessors can be done
                    for j in range(count):
                        task, _, _, ready = _decode(running[j])
                        earliest[task] = ready
                    for j in range(newly):
                        task, _, _, ready = _decode(scratch[j])
                        earliest[task] = ready
                    bound, finish, work = total, latest, 0
                    for j in range(count):
                        task, k, _, ready = _decode(running[j])
                        work += k * max(0, ready - t - 1)
                    for j in range(newly):
                        task, k, _, ready = _decode(scratch[j])
                        work += k * max(0, ready - t - 1)
                    for i in range(n):  # a topological order
                        if (now_started >> i) & 1:
                            continue
                        e = t + 1
                        for p in range(i):
                            if (pred_mask[i] >> p) & 1 and not (done >> p) & 1:
                                e = max(e, earliest[p] if (now_started >> p) & 1 else earliest[p] + shortest[p])
                        earliest[i] = e
                        bound += rest[i, min(e, horizon)]
                        finish = max(finish, e * interval + tail[i])
                        work += fewest[i]
                    # m robots a tick do the robot-ticks left from t + 1 on; the last ends after its tick starts
                    finish = max(finish, (t + (work + m - 1) // m) * interval)
                    if bound + finish >= best:
                        valid = False
                if valid and now_started != full and t + 1 < horizon:
                    scratch[newly : newly + count] = running[:count]
                    key = _pack(done, scratch, newly + count)
                    if key in index:
                        at = index[key]
                    else:
                        if n_size >= max_states:
                            return math.nan
                        at = n_size
                        index[key] = at
                        n_size += 1
                        n_cost[at] = math.inf
                    if total < n_cost[at]:
                        n_cost[at], n_done[at], n_cnt[at] = total, done, newly + count
                        n_ent[at, : newly + count] = scratch[: newly + count]
                        n_a[at] = a_of[s]
                        n_k[at] = k_of[s]
                        for j in range(n_exec):
                            if alloc[j] > 0:
                                n_a[at, execs[j]], n_k[at, execs[j]] = t, alloc[j]
                j, total_alloc = 0, used_alloc
                while j < n_exec:  # the next allocation of at most `free` robots in all
                    if total_alloc < free:
                        alloc[j] += 1
                        used_alloc = total_alloc + 1
                        break
                    total_alloc -= alloc[j]
                    alloc[j] = 0
                    j += 1
                if j == n_exec:
                    break
        cost, done_of, ent, cnt, a_of, k_of = n_cost, n_done, n_ent, n_cnt, n_a, n_k
        size = n_size
        if size == 0:
            break
    return best if found else math.inf
