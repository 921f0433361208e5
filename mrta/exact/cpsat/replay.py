"""A model's schedule as the simulator's actions: the replay that makes a CP-SAT solution a schedule.

The model chooses, for each task, its tick, its coalition size and where each member robot comes from (the depot
or a group). ``Assign(task, k)`` instead takes the nearest free robots in the order a tick's actions are taken, so
the replay orders each tick's assignments (a small search over orders) until the rule takes every coalition from
the places the model chose. Free robots at one place are interchangeable, so the simulator's state then equals
the model's up to the robots' names, and the replayed objective equals the model's. Where no order works, the
replay takes the model's order anyway and says so (``matched`` false): the episode is still a legal schedule,
only not the model's.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from mrta.core.state import EXECUTABLE
from mrta.execution import DEPOT, ExecutionModel
from mrta.instance import Instance
from mrta.observation import Assign, EpisodeResult, Observation
from mrta.sim import MRTAEnv


@dataclass(frozen=True)
class Assignment:
    """One task's assignment in a model's schedule."""

    tick: int
    """The decision tick (time ``tick * decision_interval``)."""
    task: int
    robots: int
    origins: tuple[int, ...]
    """Where each member robot comes from (a group, or ``-1`` for the depot), ascending."""

    def to_dict(self) -> dict:
        return {"tick": self.tick, "task": self.task, "robots": self.robots, "origins": list(self.origins)}

    @classmethod
    def from_dict(cls, data: dict) -> Assignment:
        return cls(int(data["tick"]), int(data["task"]), int(data["robots"]), tuple(int(o) for o in data["origins"]))


def assignments_of(instance: Instance, model: ExecutionModel, result: EpisodeResult) -> list[Assignment]:
    """A simulator schedule as assignments (each robot's origin read from its previous part)."""
    interval = model.decision_interval
    where = {}
    parts: dict[int, list[int]] = {}
    start: dict[int, float] = {}
    for part in sorted(result.schedule, key=lambda p: (p.transfer_start, p.task)):
        parts.setdefault(part.task, []).append(where.get(part.robot, DEPOT))
        start[part.task] = part.transfer_start
        where[part.robot] = part.group
    out = [Assignment(int(round(start[t] / interval)), t, len(o), tuple(sorted(o))) for t, o in parts.items()]
    return sorted(out, key=lambda a: (a.tick, a.task))


def _nearest(free: list[tuple[int, int]], group: int, k: int, model: ExecutionModel) -> list[tuple[int, int]]:
    """The ``k`` robots ``Assign`` takes for a task of ``group`` from ``free`` (``(robot, location)`` pairs), one
    after another by the simulator's own rule (:func:`mrta.core.laws.nearest_free`)."""
    from mrta.core.laws import nearest_free

    size = 1 + max((robot for robot, _ in free), default=-1)
    location = np.full(size, DEPOT, dtype=np.int64)
    available = np.zeros(size, dtype=np.bool_)
    for robot, where in free:
        location[robot], available[robot] = where, True
    taken = []
    for _ in range(min(k, len(free))):
        robot = int(nearest_free(location, available, group, model.transfer_time, model.depot_transfer_time))
        available[robot] = False
        taken.append((robot, int(location[robot])))
    return taken


def _order(free: list[tuple[int, int]], todo: list[Assignment], groups: np.ndarray, model: ExecutionModel,
           budget: list[int]) -> list[Assignment] | None:  # fmt: skip
    """An order of ``todo`` in which the nearest-robot rule takes each coalition from its origins, or ``None``."""
    if not todo:
        return []
    for i, a in enumerate(todo):
        budget[0] -= 1
        if budget[0] < 0:
            return None
        taken = _nearest(free, int(groups[a.task]), a.robots, model)
        if len(taken) < a.robots or Counter(loc for _, loc in taken) != Counter(a.origins):
            continue
        rest = [rl for rl in free if rl not in taken]
        tail = _order(rest, todo[:i] + todo[i + 1 :], groups, model, budget)
        if tail is not None:
            return [a, *tail]
    return None


@dataclass
class Replay:
    """The simulator's episode of a model schedule."""

    result: EpisodeResult
    actions: list[Assign]
    matched: bool
    """Whether every assignment was taken at its tick from its origins (the episode is the model's schedule)."""


def replay(instance: Instance, model: ExecutionModel, assignments: list[Assignment], seed: int = 0) -> Replay:
    """Play ``assignments`` in the simulator (``model``, episode ``seed``), each tick's in an order the
    nearest-robot rule agrees with; where the schedule and the simulator part, the rest of the episode follows
    the order given, and where that is impossible, the simulator's ``srpt`` rule finishes it."""
    from mrta.schedulers import make_scheduler

    env = MRTAEnv(instance, model)
    obs, _ = env.reset(seed=seed)
    interval = model.decision_interval
    by_tick: dict[int, list[Assignment]] = {}
    for a in assignments:
        by_tick.setdefault(a.tick, []).append(a)
    groups = instance.task_group
    actions: list[Assign] = []
    matched = True
    while not env.done:
        tick = int(round(obs.time / interval))
        todo = [a for a in by_tick.get(tick, []) if obs.task_state[a.task] == EXECUTABLE]
        if abs(obs.time - tick * interval) > 1e-6 * max(1.0, obs.time) or not todo:
            matched = False
            break
        order = _order(_free(obs), todo, groups, model, [10_000])
        if order is None:
            matched = False
            order = todo
        nxt = order[0]
        if nxt.robots > obs.num_free:
            matched = False
            break
        action = Assign(nxt.task, nxt.robots)
        actions.append(action)
        by_tick[tick].remove(nxt)
        obs, _, _, _, _ = env.step(action)
    if not env.done:
        rule = make_scheduler("srpt").compiled_rule()
        env.run(rule.rule, rule.params, rule.rng)
    if any(by_tick.values()):
        matched = False
    return Replay(env.result(), actions, matched)


def _free(obs: Observation) -> list[tuple[int, int]]:
    return list(zip(obs.free_robots.tolist(), obs.free_robot_location.tolist(), strict=True))
