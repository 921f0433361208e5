"""A brute force over every action sequence the simulator accepts, memoized on the exact state: the reference the
exact search and every bound are checked against.

It shares no code with :mod:`mrta.exact`'s search, only the definition of the penalized objective's charges
(:func:`mrta.exact.penalty.charge`), and a finer notion of "the same state" than its search: two states share
a memo entry only when every field a step of :mod:`mrta.core.events` reads is bit for bit the same, the counts
derived from others included, the robots in id order, and the order of the robots' pending parts as their rank
(what :func:`mrta.core.events.advance_to_decision` reads of ``event_seq``). Left out are only the fields no step
reads (start and expected end times, the cost integral, the counters, the log, the finished groups' completions):
the memo holds the best sum of the groups still open. Entries are found by hash and then compared in full, so a
hash collision costs a comparison, never a wrong value.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
from numba import njit
from numba import types as nbtypes
from numba.typed import Dict, List

from mrta.core.events import copy_state, step
from mrta.core.state import (
    CLOCK,
    COUNT,
    EXECUTABLE,
    OK,
)
from mrta.exact.penalty import charge
from mrta.execution import ExecutionModel
from mrta.files import atomic_write_text
from mrta.generate import GeneratorConfig, generate_instance
from mrta.instance import Instance
from mrta.sim import Assign, MRTAEnv


@njit(cache=True)
def _put(out: np.ndarray, i: int, a: np.ndarray) -> int:
    """``a``'s entries as raw bits into ``out[i:]``; the next free index."""
    for j in range(a.size):
        x = np.empty(1)
        x[0] = a[j]
        out[i + j] = x.view(np.uint64)[0]
    return i + a.size


@njit(cache=True)
def _exact_state(s) -> np.ndarray:
    """Every field a step could read, as raw bits, the pending parts' order as ranks."""
    robots, tasks, groups = s.free.size, s.task_state.size, s.group_busy.size
    out = np.empty(4 + 4 * tasks + 2 * groups + 5 * robots, dtype=np.uint64)
    i = _put(out, 0, s.clock[CLOCK.time : CLOCK.time + 1])
    i = _put(out, i, s.count[COUNT.unfinished : COUNT.unfinished + 1])
    i = _put(out, i, s.count[COUNT.num_free : COUNT.num_free + 1])
    i = _put(out, i, s.count[COUNT.num_executable : COUNT.num_executable + 1])
    i = _put(out, i, s.task_state)
    i = _put(out, i, s.pending_preds)
    i = _put(out, i, s.robots_on_task)
    i = _put(out, i, s.parts_left)
    i = _put(out, i, s.group_busy)
    i = _put(out, i, s.group_tasks_left)
    i = _put(out, i, s.event_end)
    i = _put(out, i, s.location)
    i = _put(out, i, s.robot_task)
    for r in range(robots):
        out[i] = 1 if s.free[r] else 0
        rank = 0
        if s.event_end[r] < math.inf:
            for q in range(robots):
                if s.event_end[q] < math.inf and s.event_seq[q] < s.event_seq[r]:
                    rank += 1
        out[i + 1] = rank
        i += 2
    return out[:i]


@njit(cache=True)
def _hash(v: np.ndarray) -> np.int64:
    h = np.uint64(1469598103934665603)
    for x in v:
        h = (h ^ x) * np.uint64(1099511628211)
        h ^= h >> np.uint64(29)
    return np.int64(h)


@njit(cache=True)
def _finished_after(s, before) -> float:
    """The sum of completions of the groups finished in ``s`` but not in ``before``."""
    total = 0.0
    for g in range(s.group_completion.size):
        done, was_done = (
            s.group_completion[g] == s.group_completion[g],
            before.group_completion[g] == before.group_completion[g],
        )
        if done and not was_done:
            total += s.group_completion[g]
    return total


@njit(cache=True)
def _best(s, static, penalty, charged, alone, heads, states, values, chain, limit) -> float:
    """The least sum of the completions of the groups unfinished in ``s``, plus the continuation's charges
    (:func:`mrta.exact.penalty.charge` of ``penalty``, ``charged`` and ``alone``), over every continuation of ``s``
    (``nan`` once more than ``limit`` states are stored)."""
    if len(states) > limit:
        return math.nan
    exact = _exact_state(s)
    h = _hash(exact)
    first = heads[h] if h in heads else np.int64(-1)
    i = first
    while i >= 0:
        if np.array_equal(states[i], exact):
            return values[i]
        i = chain[i]
    best = math.inf
    free = s.count[COUNT.num_free]
    for u in range(s.task_state.size):
        if s.task_state[u] != EXECUTABLE:
            continue
        for k in range(1, free + 1):
            child = copy_state(s, False)
            if step(child, static, u, k) != OK:
                continue
            after = _finished_after(child, s) + charge(s, static, penalty, charged, alone, u, k)
            if child.count[COUNT.unfinished] > 0:
                after += _best(child, static, penalty, charged, alone, heads, states, values, chain, limit)
            if after != after:
                return math.nan
            best = min(best, after)
    chain.append(first)
    heads[h] = len(states)
    states.append(exact)
    values.append(best)
    return best


BRUTE_FORCE_STATES = 2_000_000
"""The most states the brute force stores (about a gigabyte); a case that needs more is skipped, and counted."""


def brute_force(instance, model, seed=0, limit: int = BRUTE_FORCE_STATES, penalty: np.ndarray | None = None,
                charged: int | None = None, alone: bool = False) -> tuple[float, int]:  # fmt: skip
    """The least average group completion of episode ``seed`` of ``instance`` under ``model`` over every action
    sequence, and the number of distinct states it took (``nan`` when it would store more than ``limit``).
    ``penalty``: a charge per action, ``penalty[task, k - 1]``, added to the sum of completions (none: zeros), at
    the first ``charged`` decisions (default every one), only where the task is its group's only activity if
    ``alone`` (:func:`mrta.exact.penalty.charge`)."""
    env = MRTAEnv(instance, model, record_schedule=False)
    env.reset(seed=seed)
    heads = Dict.empty(key_type=nbtypes.int64, value_type=nbtypes.int64)
    states = List.empty_list(nbtypes.uint64[::1])
    values = List.empty_list(nbtypes.float64)
    chain = List.empty_list(nbtypes.int64)
    state, static = env.core_state()
    penalty = np.zeros(static.mean.shape) if penalty is None else np.ascontiguousarray(penalty, dtype=np.float64)
    total = float(np.nansum(state.group_completion))
    if state.count[COUNT.unfinished] > 0:
        charged = instance.num_tasks if charged is None else charged
        total += _best(state, static, penalty, charged, alone, heads, states, values, chain, limit)
    return total / instance.num_groups, len(states)


def children(env: MRTAEnv) -> Iterator[MRTAEnv]:
    """A copy of ``env`` after each action it accepts at its state (each executable task with ``1..free``
    robots), ``env`` left as it is."""
    obs = env._observation()
    for task in obs.executable.tolist():
        for k in range(1, obs.num_free + 1):
            twin = env.copy()
            twin.step(Assign(task, k))
            yield twin


def every_state(env: MRTAEnv, visit: Callable[[MRTAEnv, float], None] | None = None) -> float:
    """The least sum of group completions from the state ``env`` is in over every action sequence, with no memo
    (small trees only); ``visit(state, optimum)`` at every unfinished state of the tree, after its optimum, so a
    test can hold any bound at a state against that state's own optimum."""
    if env.done:
        return float(np.sum(env.group_completion))
    best = min((every_state(twin, visit) for twin in children(env)), default=math.inf)
    if visit is not None:
        visit(env, best)
    return best


SWEEP_SEED = 40
"""The sweep's seed: case ``i`` draws its shape, model, instance and episode from ``(SWEEP_SEED, i)``."""
SWEEP_SHAPES = ((2, 4), (3, 4), (2, 5), (3, 3))
"""``(robots, groups)`` of the sweep's cases, in turn; each group has 1 to 3 tasks."""
SWEEP_RELEASES = ("robot", "coalition")
SWEEP_INTERVALS = (972.0, 0.0, 400.0, 3000.0)
"""The decision intervals the protocol (972, the calibrated model's) and the tests use (0 is event-driven)."""


def sweep_case(index: int) -> tuple[Instance, ExecutionModel, int, dict]:
    """Case ``index`` of the sweep: its instance, model, episode seed and a description."""
    rng = np.random.default_rng((SWEEP_SEED, index))
    robots, groups = SWEEP_SHAPES[index % len(SWEEP_SHAPES)]
    release = SWEEP_RELEASES[int(rng.integers(len(SWEEP_RELEASES)))]
    interval = SWEEP_INTERVALS[int(rng.integers(len(SWEEP_INTERVALS)))]
    noisy = bool(rng.integers(2))
    episode = int(rng.integers(1000))
    instance = generate_instance(robots, groups, rng, GeneratorConfig(min_tasks=1, max_tasks=3))
    model = ExecutionModel(release=release, decision_interval=interval)
    model = model if noisy else model.nominal()
    about = {"case": index, "robots": robots, "groups": groups, "tasks": instance.num_tasks, "release": release,
             "interval": interval, "noisy": noisy, "episode": episode}  # fmt: skip
    return instance, model, episode, about


def check_case(index: int, bounds: dict[str, Callable] | None = None) -> dict:
    """Case ``index`` solved by brute force and by the search, each of the search's claims checked against it:

    * ``wrong_optimal``: a search that ended within its budget gives another value than the optimum, or a
      schedule that does not replay to its value;
    * ``bound_above``: a bound above the optimum: the search's own stopped at a quarter of the nodes the
      whole search took, from the worst rule's schedule (so that its open nodes' bound is what it reports), its
      bound at the root, the protocol's (:func:`mrta.exact.solve.solve` noise-free,
      :func:`mrta.exact.solve.hindsight` under noise), and each of ``bounds`` (``name: f(instance, model,
      episode) -> bound``).
    """
    from mrta.bounds.node import lower_bound, tables
    from mrta.exact.search import branch_and_bound
    from mrta.exact.solve import SolverSettings, actions_of, hindsight, incumbents, play, solve

    instance, model, episode, row = sweep_case(index)
    optimum, states = brute_force(instance, model, episode)
    if optimum != optimum:  # too many states for the brute force: no reference, no verdict
        return {**row, "skipped": True, "states": states, "wrong_optimal": False, "bounds": {}, "bound_above": []}
    full = branch_and_bound(instance, model, episode, nodes=10**8)
    replayed = play(instance, model, full.actions, episode).average_completion
    rules = incumbents(instance, model, rollout=False, seed=episode)
    worst = max(rules.values(), key=lambda r: r.average_completion)  # the longest way down
    stopped = branch_and_bound(instance, model, episode, (worst.average_completion, actions_of(worst)),
                               nodes=max(1, full.nodes // 4))  # fmt: skip
    env = MRTAEnv(instance, model, record_schedule=False)
    env.reset(seed=episode)
    state, static = env.core_state()
    root = lower_bound(state, static, tables(instance, static)) / instance.num_groups
    quick = SolverSettings(nodes=max(1, full.nodes // 4), rollout=False)
    if model.noise_std > 0:
        protocol = hindsight(instance, model, episode, quick)
        protocol_bound, protocol_optimal, protocol_value = protocol.bound, protocol.proven, protocol.value
    else:
        solved = solve(instance, model, quick)
        protocol_bound, protocol_optimal, protocol_value = solved.bound, solved.status == "optimal", solved.objective
    found = {"search_stopped": stopped.bound, "root": root, "protocol": protocol_bound}
    for name, bound in (bounds or {}).items():
        found[name] = float(bound(instance, model, episode))
    above = sorted(name for name, value in found.items() if value > optimum * (1 + 1e-9))
    exact = math.isclose(full.objective, optimum, rel_tol=1e-9)
    replays = math.isclose(replayed, full.objective, rel_tol=1e-12)
    wrong = (full.proven and not (exact and replays)) or (
        protocol_optimal and not math.isclose(protocol_value, optimum, rel_tol=1e-9)
    )
    return {**row, "optimum": optimum, "states": states, "nodes": full.nodes, "proven": full.proven,
            "wrong_optimal": bool(wrong), "bounds": found, "bound_above": above}  # fmt: skip


def colgen_bound(instance: Instance, model: ExecutionModel, episode: int) -> float:
    """The column-generation bound of the case (:mod:`mrta.bounds.colgen`); ``-inf`` where it does not apply."""
    from mrta.bounds.colgen import column_generation_bound

    found = column_generation_bound(instance, model, episode)
    return -math.inf if found is None else found.bound


SWEEP_BOUNDS: dict[str, Callable] = {"colgen": colgen_bound}
"""The bounds besides the search's that the sweep checks."""


def sweep(count: int, path: str | Path, bounds: dict[str, Callable] | None = None,
          progress: Callable[[str], None] = print) -> dict:  # fmt: skip
    """Cases ``0, 1, ...`` checked (:func:`check_case`, with ``bounds``, default :data:`SWEEP_BOUNDS`) until
    ``count`` have a verdict (a case too large for the brute force is skipped, and counted), into the JSON file
    ``path``, rewritten atomically every few cases and resumed where it stopped; a case checked before
    a bound was added gets that bound against its stored optimum. Its ``summary`` counts the cases, the wrong
    verdicts and the bounds above the optimum."""
    bounds = SWEEP_BOUNDS if bounds is None else bounds
    target = Path(path)
    data = json.loads(target.read_text()) if target.exists() else {"format": "mrta-sweep", "cases": []}
    done = {row["case"] for row in data["cases"]}
    started = time.perf_counter()

    def save(force: bool = False) -> None:
        if force or len(data["cases"]) % 20 == 0:
            data["cases"].sort(key=lambda r: r["case"])
            data["summary"] = summary(data["cases"])
            atomic_write_text(target, json.dumps(data, indent=1) + "\n")

    for n, row in enumerate(data["cases"]):
        missing = [] if row.get("skipped") else [name for name in bounds if name not in row["bounds"]]
        if missing:
            instance, model, episode, _ = sweep_case(row["case"])
            for name in missing:
                row["bounds"][name] = float(bounds[name](instance, model, episode))
            row["bound_above"] = sorted(k for k, v in row["bounds"].items() if v > row["optimum"] * (1 + 1e-9))
            if n % 100 == 99:
                save(force=True)
                progress(f"sweep: {n + 1} cases given {missing}, {time.perf_counter() - started:.0f} s")
    index = -1
    while sum(not r.get("skipped") for r in data["cases"]) < count:  # until ``count`` cases have a verdict
        index += 1
        if index in done:
            continue
        data["cases"].append(check_case(index, bounds))
        save()
        if len(data["cases"]) % 20 == 0:
            progress(f"sweep: {len(data['cases'])} cases, {data['summary']}, {time.perf_counter() - started:.0f} s")
    save(force=True)
    return data


def summary(cases: list[dict]) -> dict:
    """The counts of a sweep's cases: those checked (the skipped ones, too large for the brute force, apart)."""
    checked = [r for r in cases if not r.get("skipped")]
    return {
        "cases": len(checked),
        "skipped": len(cases) - len(checked),
        "noisy": sum(r["noisy"] for r in checked),
        "proven": sum(r["proven"] for r in checked),
        "wrong_optimal": sum(r["wrong_optimal"] for r in cases),
        "bound_above": sum(bool(r["bound_above"]) for r in cases),
    }
