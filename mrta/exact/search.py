"""Branch and bound over the simulator's own actions: exact schedules without a model of the simulator.

The search tree is the episode itself. A node is a decision epoch of the compiled simulator
(:mod:`mrta.core.events`), its children are every action ``MRTAEnv`` accepts there (each executable task with
``1..free`` robots), and a leaf is a finished episode, so every schedule found *is* a simulator schedule and the
tree holds all of them: the nearest-robot rule, the ticks, no idling and either release rule are the simulator's
code, not constraints that could drift from it. The same search on an episode's realized durations (its noise
draws known in advance) gives the clairvoyant optimum of that episode: a lower bound on every scheduler there.

The search, with

* **bounds** at every node (:func:`mrta.bounds.node.lower_bound`: critical paths from the state and the robots'
  capacity over the best order of the groups);
* **transpositions**: a state reached again with no smaller sum of finished groups' completions is not searched
  twice (two 64-bit hashes of what decides its futures, the robots in id order: :func:`state_key` says why that
  is sound);
* **a node budget**, so that the same budget gives the same answer on every machine. Half of it goes depth first
  (good schedules early, little memory); a search not ended by then goes on best first from every node it left
  unexplored, the open node of least bound first, which raises the proven bound (the least bound of the open
  nodes) as fast as the bound allows. A search that ends within the budget proves its best schedule optimal (to
  a relative ``1e-9``); one stopped by it keeps that proven bound.

The objective may carry a **penalty per action**, ``penalty[task, k - 1]`` added when ``task`` starts with ``k``
robots (:mod:`mrta.exact.penalty`, which says why the bound with penalties holds). Without one (zeros) the search
is the plain one.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit
from numba import types as nbtypes
from numba.typed import Dict

from mrta.bounds.node import tables
from mrta.core.events import copy_state, step
from mrta.core.state import (
    CLOCK,
    COUNT,
    EXECUTABLE,
    OK,
)
from mrta.exact.penalty import (
    PenaltyWeights,
    charge,
    node_bound,
    path_durations,
    penalty_decisions,
    penalty_table,
    schedule_charges,
)
from mrta.execution import ExecutionModel
from mrta.instance import Instance

TOLERANCE = 1e-9
"""Relative: a node is cut when its bound is within this fraction of the best schedule's value, so the best
found is optimal to this fraction (the float arithmetic of the bound stays far inside it)."""
Seed = int | tuple[int, ...]
"""An episode's noise seed, as ``MRTAEnv.reset`` takes it."""
DEPTH_FIRST_SHARE = 0.5
"""The share of the node budget searched depth first (for good schedules early); the rest, if the search has not
ended, best first from the nodes it left (for the bound: the least bound of the open nodes only rises)."""


@njit(cache=True, inline="always")
def _mix(h: np.uint64, x: np.uint64) -> np.uint64:
    h ^= x + np.uint64(0x9E3779B97F4A7C15) + (h << np.uint64(6)) + (h >> np.uint64(2))
    h ^= h >> np.uint64(31)
    h *= np.uint64(0xBF58476D1CE4E5B9)
    h ^= h >> np.uint64(29)
    return h


@njit(cache=True)
def state_key(s, seed: np.uint64) -> np.int64:
    """A hash of what decides the futures of ``s``: the clock, every task's state and every robot's location,
    task, pending end and freedom, the robots in id order (the finished groups' completions are kept apart).

    Why it is sound: two states with equal keys have the same successor under every action, so the same set of
    futures, and the search may keep the one whose finished groups sum lower. A step (:func:`mrta.core.events.step`)
    reads of the state only ``clock[CLOCK.time]``, ``task_state``, the robots' ``location``, ``robot_task``,
    ``event_end`` and ``free``, and counts derived from them: ``pending_preds``, ``group_tasks_left``,
    ``NUM_EXECUTABLE`` and ``COUNT.unfinished`` from the tasks' states; ``COUNT.num_free``, ``robots_on_task``,
    ``parts_left`` and ``group_busy`` from the robots' (a task's parts left are its robots still pending, and under
    the coalition rule also those done and held). The noise draws are indexed by task and coalition slot, never by
    robot. The fields it writes and never reads (``task_start``, ``task_expected_end``, ``robot_work_start``,
    ``robot_end``, the cost integral, the counters) change no future. ``event_seq`` orders the parts that end at
    one instant; all of them are applied before the next decision and their effects commute (counters, flags and
    the same clock), so its order changes no future either. The robots are *not* interchangeable:
    :func:`mrta.core.events.take_nearest_free` breaks ties by the lowest id, so a state and its copy with two
    robots' places swapped have different futures; hence id order, not a sorted multiset. Equal keys of unequal
    states need two 64-bit hashes to collide at once (``check`` beside ``key``), a chance below ``n^2 / 2^128``
    for ``n`` stored states."""
    now = np.empty(1)
    now[0] = s.clock[CLOCK.time]
    h = _mix(seed, now.view(np.uint64)[0])
    for u in range(s.task_state.size):
        h = _mix(h, np.uint64(s.task_state[u]))
    ends = s.event_end.view(np.uint64)
    for r in range(s.location.size):  # in id order: robot ids break the simulator's ties
        h = _mix(h, np.uint64(s.location[r] + 2))
        h = _mix(h, np.uint64(s.robot_task[r] + 2))
        h = _mix(h, ends[r])
        h = _mix(h, np.uint64(1 if s.free[r] else 0))
    return np.int64(h)


@njit(cache=True)
def _finished_sum(s) -> float:
    total = 0.0
    for g in range(s.group_completion.size):
        if s.group_completion[g] == s.group_completion[g]:
            total += s.group_completion[g]
    return total


@njit(cache=True)
def _expand(s, charged, static, tb, penalties, best, seen):
    """The children of ``s`` (whose actions were charged ``charged`` penalties) worth searching: each action's
    successor state whose bound is below the best value and that is no transposition of one seen with a sum of
    finished groups and penalties as low. A finished episode better than the best becomes the best (``best[0]``);
    the last such action is returned, ``-1`` if none."""
    free = s.count[COUNT.num_free]
    n = 0
    for u in range(s.task_state.size):
        if s.task_state[u] == EXECUTABLE:
            n += free
    tasks = np.empty(n, dtype=np.int64)
    sizes = np.empty(n, dtype=np.int64)
    bounds = np.empty(n)
    charges = np.empty(n)
    children = [s]
    children.pop()  # typed, empty
    leaf_task, leaf_size, i = -1, 0, 0
    for u in range(s.task_state.size):
        if s.task_state[u] != EXECUTABLE:
            continue
        for k in range(1, free + 1):
            child = copy_state(s, False)
            if step(child, static, u, k) != OK:
                continue
            paid = charged + charge(s, static, penalties[0], penalties[4], penalties[5], u, k)
            if child.count[COUNT.unfinished] == 0:
                value = _finished_sum(child) + paid
                if value < best[0] * (1.0 - TOLERANCE):
                    best[0], leaf_task, leaf_size = value, u, k
                continue
            bound = node_bound(child, static, tb, penalties) + paid
            if bound >= best[0] * (1.0 - TOLERANCE):
                continue
            key = state_key(child, np.uint64(1))
            check = state_key(child, np.uint64(2))
            finished = _finished_sum(child) + paid
            if key in seen:
                stored, stored_check = seen[key]
                if stored_check == check and stored <= finished:
                    continue
            seen[key] = (finished, check)
            tasks[i], sizes[i], bounds[i], charges[i] = u, k, bound, paid
            children.append(child)
            i += 1
    return tasks[:i], sizes[:i], bounds[:i], charges[:i], children, leaf_task, leaf_size


@njit(cache=True)
def _depth_first(root, static, tb, penalties, path, best, best_path, ctx, seen, frontier, frontier_bounds,
                 frontier_paths, frontier_charges) -> None:  # fmt: skip
    """Depth first from ``root``, children in the order of their bounds, until the budget (``ctx[1]``) runs out;
    then every node left unexplored goes to the frontier, with its bound and its path. A stack, not recursion (a
    recursive compiled function does not load back from numba's cache)."""
    stack = [root]
    stack_bounds = [node_bound(root, static, tb, penalties)]
    stack_charges = [0.0]
    stack_depths = [0]
    stack_actions = [(-1, 0)]
    while stack:
        s = stack.pop()
        bound = stack_bounds.pop()
        charged = stack_charges.pop()
        depth = stack_depths.pop()
        task, k = stack_actions.pop()
        if depth > 0:  # the path to this node: its parent's (the path's first depth - 1 actions), then its own
            path[depth - 1, 0], path[depth - 1, 1] = task, k
        if bound >= best[0] * (1.0 - TOLERANCE):
            continue
        if ctx[0] >= ctx[1]:
            ctx[2] = 1
            frontier.append(s)
            frontier_bounds.append(bound)
            frontier_charges.append(charged)
            frontier_paths.append(path[:depth].copy())
            for i in range(len(stack)):  # each a child of a node on this path
                if stack_bounds[i] < best[0] * (1.0 - TOLERANCE):
                    d = stack_depths[i]
                    prefix = path[:d].copy()
                    prefix[d - 1, 0], prefix[d - 1, 1] = stack_actions[i]
                    frontier.append(stack[i])
                    frontier_bounds.append(stack_bounds[i])
                    frontier_charges.append(stack_charges[i])
                    frontier_paths.append(prefix)
            return
        ctx[0] += 1
        tasks, sizes, bounds, charges, children, leaf_task, leaf_size = _expand(s, charged, static, tb, penalties,
                                                                                best, seen)  # fmt: skip
        if leaf_task >= 0:
            best_path[:depth] = path[:depth]
            best_path[depth, 0], best_path[depth, 1] = leaf_task, leaf_size
            ctx[3] = depth + 1
        order = np.argsort(bounds, kind="mergesort")
        for j in range(order.size - 1, -1, -1):  # the least bound on top
            c = order[j]
            stack.append(children[c])
            stack_bounds.append(bounds[c])
            stack_charges.append(charges[c])
            stack_depths.append(depth + 1)
            stack_actions.append((tasks[c], sizes[c]))


@njit(cache=True)
def _best_first(static, tb, penalties, best, best_path, ctx, seen, frontier, frontier_bounds, frontier_paths,
                frontier_charges) -> float:  # fmt: skip
    """Best first from the frontier the depth-first search left (every node it did not explore): always expand
    the open node of least bound, so that the least bound of the open nodes, a bound on the optimum, only rises.
    Returns it when the budget (``ctx[1]``) runs out, ``inf`` when no open node is left below the best schedule
    (the best is then optimal). Only expanded states are kept; an open node is its parent's row and its action,
    stepped again when expanded."""
    capacity = ctx[1] - ctx[0] + len(frontier) + 1
    parent = np.full(capacity, -1, dtype=np.int64)
    origin = np.zeros(capacity, dtype=np.int64)
    actions = np.zeros((capacity, 2), dtype=np.int64)
    expanded = [frontier[0]]
    expanded.pop()  # typed, empty
    expanded_charges = [0.0]
    expanded_charges.pop()
    heap = [(frontier_bounds[i], np.int64(i), np.int64(-1 - i), np.int64(0), np.int64(0)) for i in range(len(frontier))]
    heapq.heapify(heap)
    pushed = np.int64(len(frontier))
    while heap:
        bound, _, row, task, k = heapq.heappop(heap)
        if bound >= best[0] * (1.0 - TOLERANCE):
            return math.inf
        if ctx[0] >= ctx[1]:
            ctx[2] = 1
            return bound
        ctx[0] += 1
        here = len(expanded)
        if row < 0:  # a node of the frontier
            s = frontier[-1 - row]
            charged = frontier_charges[-1 - row]
            origin[here] = -1 - row
        else:
            before = expanded[row]
            s = copy_state(before, False)
            step(s, static, task, k)
            charged = expanded_charges[row] + charge(before, static, penalties[0], penalties[4], penalties[5], task, k)
            parent[here], actions[here, 0], actions[here, 1] = row, task, k
        expanded.append(s)
        expanded_charges.append(charged)
        tasks, sizes, bounds, _, _, leaf_task, leaf_size = _expand(s, charged, static, tb, penalties, best, seen)
        if leaf_task >= 0:
            _record(best_path, ctx, parent, origin, actions, frontier_paths, here, leaf_task, leaf_size)
        for i in range(tasks.size):
            heapq.heappush(heap, (bounds[i], pushed, np.int64(here), tasks[i], sizes[i]))
            pushed += 1
    return math.inf


@njit(cache=True)
def _record(best_path, ctx, parent, origin, actions, frontier_paths, row, task, k) -> None:
    """The best schedule: the path to row ``row``'s frontier node, then the actions down to ``row``, then
    ``(task, k)``."""
    down = 0
    r = row
    while parent[r] >= 0:
        down += 1
        r = parent[r]
    prefix = frontier_paths[origin[r]]
    length = prefix.shape[0]
    best_path[:length] = prefix
    r = row
    for i in range(length + down - 1, length - 1, -1):
        best_path[i, 0], best_path[i, 1] = actions[r, 0], actions[r, 1]
        r = parent[r]
    best_path[length + down, 0], best_path[length + down, 1] = task, k
    ctx[3] = length + down + 1


@njit(cache=True)
def _search(root, static, tb, penalties, best, best_path, ctx, seen, nodes: int) -> float:
    """Depth first for ``ctx[1]`` nodes, then best first from what it left, up to ``nodes`` in all; the least
    bound left open (``inf`` when the search ended)."""
    path = np.zeros_like(best_path)
    frontier = [root]
    frontier.pop()
    frontier_bounds = [0.0]
    frontier_bounds.pop()
    frontier_charges = [0.0]
    frontier_charges.pop()
    frontier_paths = [path[:0].copy()]
    frontier_paths.pop()
    if ctx[1] > 0:
        _depth_first(root, static, tb, penalties, path, best, best_path, ctx, seen, frontier, frontier_bounds,
                     frontier_paths, frontier_charges)  # fmt: skip
        if not ctx[2]:
            return math.inf
    else:
        frontier.append(root)
        frontier_bounds.append(node_bound(root, static, tb, penalties))
        frontier_charges.append(0.0)
        frontier_paths.append(path[:0].copy())
    ctx[1], ctx[2] = nodes, 0
    return _best_first(static, tb, penalties, best, best_path, ctx, seen, frontier, frontier_bounds,
                       frontier_paths, frontier_charges)  # fmt: skip


def _table():
    return Dict.empty(key_type=nbtypes.int64, value_type=nbtypes.Tuple((nbtypes.float64, nbtypes.int64)))


@dataclass(frozen=True)
class SearchResult:
    """One branch-and-bound search of an episode."""

    objective: float
    """The best schedule's average group completion time."""
    bound: float
    """A proven lower bound on the average group completion time (the objective itself when ``proven``)."""
    proven: bool
    """Whether the search ended within its budget: the objective is then the optimum."""
    actions: tuple[tuple[int, int], ...]
    """The best schedule as ``(task, robots)`` actions in order, which ``MRTAEnv`` replays."""
    nodes: int
    seconds: float


def branch_and_bound(
    instance: Instance,
    model: ExecutionModel,
    seed: Seed = 0,
    upper: tuple[float, tuple[tuple[int, int], ...]] | None = None,
    nodes: int = 1_000_000,
    depth_first: float = DEPTH_FIRST_SHARE,
    penalty: PenaltyWeights | None = None,
) -> SearchResult:
    """Search episode ``seed`` of ``instance`` under ``model`` (its noise draws known: noise-free, the problem
    itself). ``upper``: a schedule's average completion and its actions, the search's first incumbent (none:
    the search finds its own). ``nodes``: the budget of searched nodes, the share ``depth_first`` of it depth
    first. ``penalty``: the weights of the episode's penalty per action (:mod:`mrta.exact.penalty`); the
    objective and the bound are then of the average completion plus the penalties over the groups."""
    from mrta.sim import MRTAEnv

    env = MRTAEnv(instance, model, record_schedule=False)
    env.reset(seed=seed)
    if upper is not None and penalty is not None:  # its value with its charges
        upper = (upper[0] + schedule_charges(instance, model, seed, upper[1], penalty) / instance.num_groups,
                 upper[1])  # fmt: skip
    return search_from(env, upper, nodes, depth_first, penalty)


def search_from(env, upper: tuple[float, tuple[tuple[int, int], ...]] | None = None, nodes: int = 1_000_000,
                depth_first: float = DEPTH_FIRST_SHARE, penalty: PenaltyWeights | None = None
                ) -> SearchResult:  # fmt: skip
    """The search of :func:`branch_and_bound` from the state ``env`` (an ``MRTAEnv``) is in, which it leaves as
    it is: the schedules are the rest of the episode, their values the sum of the completions of the groups
    ``env`` has not seen finish (a finished group's own is counted where ``env`` knows it) over all the groups.
    ``upper`` is on that scale, its value with its charges. A penalty's table is the episode's from its start,
    so search with one only from a reset environment."""
    started = time.perf_counter()
    instance = env.instance
    root, static = env.core_state()
    tb = tables(instance, static)
    table = np.zeros(static.mean.shape) if penalty is None else penalty_table(static, penalty)
    charging = bool(np.any(table != 0.0))
    alone = penalty is not None and penalty.alone
    least = np.minimum(table, 0.0) if alone else table  # a task may then go uncharged: its least charge is at most 0
    durations = path_durations(static, least) if charging else np.zeros(instance.num_tasks)
    penalties = (table, least.min(axis=1), durations, charging, penalty_decisions(instance, penalty), alone)
    n_groups = instance.num_groups
    best = np.array([math.inf if upper is None else upper[0] * n_groups * (1.0 + 2 * TOLERANCE)])
    best_path = np.zeros((instance.num_tasks + 1, 2), dtype=np.int64)
    ctx = np.array([0, int(nodes * depth_first), 0, 0], dtype=np.int64)
    root_bound = node_bound(root, static, tb, penalties)
    left = _search(root, static, tb, penalties, best, best_path, ctx, _table(), nodes)
    # The incumbent was raised by 2 TOLERANCE so that the search may reach it; what it finds no better stays it.
    found = int(ctx[3]) > 0 and (upper is None or float(best[0]) / n_groups < upper[0])
    if found:
        actions = tuple((int(t), int(k)) for t, k in best_path[: int(ctx[3])])
        objective = float(best[0]) / n_groups
    elif upper is not None:
        actions, objective = tuple(upper[1]), upper[0]
    else:
        raise RuntimeError("the search found no schedule within its budget and was given none")
    proven = not ctx[2]
    bound = objective if proven else min(objective, max(left, root_bound) / n_groups)
    return SearchResult(objective, bound, proven, actions, int(min(ctx[0], nodes)), time.perf_counter() - started)
