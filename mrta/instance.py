"""Problem instances: robots and task groups whose tasks form DAGs.

An :class:`Instance` is ``num_robots`` homogeneous robots and a tuple of
:class:`TaskGroup`. A group is a list of task workloads and precedence edges
``(u, v)``: task ``u`` must complete before task ``v`` may start. Both classes
are immutable and validated on construction; nothing is silently repaired.

The JSON file format (version 1)::

    {
      "format": "mrta-instance",
      "version": 1,
      "robots": 2,
      "groups": [
        {"workloads": [3000, 1000, 2000], "edges": [[0, 1], [0, 2]]},
        {"workloads": [5000], "edges": []}
      ],
      "name": "optional free text"
    }

Tasks are numbered from 0 within their group. A group may also carry an
optional ``"name"``. Any other key, a key given twice, or a value out of the
limits below is an error naming the file and the key.

Limits (far beyond the paper's 20 robots and workloads up to 10000, and small
enough that every time stays exact to well under one unit in float64 and the
simulator's per-(task, robot) arrays fit in memory): at most
:data:`MAX_ROBOTS` robots, workloads at most :data:`MAX_WORKLOAD`, at most
:data:`MAX_TASKS` tasks in all, and at most :data:`MAX_TASK_ROBOT_PAIRS` tasks times robots
(the simulator draws one noise number per task and robot: 80 MB at the limit).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from mrta.files import atomic_write_text, read_bounded

FORMAT_NAME = "mrta-instance"
FORMAT_VERSION = 1
MAX_ROBOTS = 10_000
"""The most robots an instance may have."""
MAX_WORKLOAD = 1e9
"""The largest workload a task may have."""
MAX_TASKS = 100_000
"""The most tasks an instance may have, over all its groups."""
MAX_TASK_ROBOT_PAIRS = 10_000_000
"""The most tasks times robots an instance may have (the simulator's per-(task, robot) arrays)."""
MAX_FILE_BYTES = 64 * 2**20
"""Instance files larger than this are refused before parsing."""


class InstanceError(ValueError):
    """An instance (or instance file) is invalid; the message names the problem and where."""


def _is_integer(value: object) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _workload(value: object, where: str) -> float:
    """A workload as a float: a real number (not a bool, not a string), finite, positive, within the limit."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InstanceError(f"{where}: workload {value!r} is not a number")
    if _is_integer(value) and abs(int(value)) > MAX_WORKLOAD:  # before float(): a huge int overflows it
        raise InstanceError(f"{where}: workload {_short(value)} is above the limit {MAX_WORKLOAD:g}")
    w = float(value)
    if not math.isfinite(w):
        raise InstanceError(f"{where}: workload {w} is not finite")
    if w <= 0:
        raise InstanceError(f"{where}: workload {w} is not positive")
    if w > MAX_WORKLOAD:
        raise InstanceError(f"{where}: workload {w:g} is above the limit {MAX_WORKLOAD:g}")
    return w


def _robots(value: object, where: str) -> int:
    if not _is_integer(value):
        raise InstanceError(f"{where}: expected an integer number of robots, got {_short(value)}")
    if not 1 <= value <= MAX_ROBOTS:
        raise InstanceError(f"{where}: {_short(value)} is out of range (an instance has 1 to {MAX_ROBOTS} robots)")
    return int(value)


def _edge(edge: object, where: str) -> tuple[int, int]:
    if not isinstance(edge, (tuple, list)) or len(edge) != 2 or not all(_is_integer(x) for x in edge):
        raise InstanceError(f"{where}: edge {_short(edge)} is not a pair of task indices (u, v)")
    return int(edge[0]), int(edge[1])


def _short(value: object, limit: int = 40) -> str:
    """``repr(value)``, cut to ``limit`` characters (a hostile value may be huge)."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 128:
        return f"an integer of about {int(value.bit_length() * 0.30103)} digits"
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _find_cycle(num_tasks: int, successors: Sequence[Sequence[int]]) -> list[int] | None:
    """Return the tasks of one directed cycle (first task repeated at the end), or None."""
    white, grey, black = 0, 1, 2
    colour = [white] * num_tasks
    parent = [-1] * num_tasks
    for root in range(num_tasks):
        if colour[root] != white:
            continue
        stack = [(root, iter(successors[root]))]
        colour[root] = grey
        while stack:
            node, children = stack[-1]
            for child in children:
                if colour[child] == white:
                    colour[child] = grey
                    parent[child] = node
                    stack.append((child, iter(successors[child])))
                    break
                if colour[child] == grey:
                    cycle = [node]
                    while cycle[-1] != child:
                        cycle.append(parent[cycle[-1]])
                    cycle.reverse()
                    return cycle + [child]
            else:
                colour[node] = black
                stack.pop()
    return None


@dataclass(frozen=True)
class TaskGroup:
    """One task group: a DAG of tasks with workloads.

    Args:
        workloads: the workload of each task (positive and finite).
        edges: precedence pairs ``(u, v)``, meaning ``u`` completes before ``v`` starts.
        name: optional label.
    """

    workloads: tuple[float, ...]
    edges: tuple[tuple[int, int], ...] = ()
    name: str = ""
    _where: str = field(default="group", repr=False, compare=False)

    def __post_init__(self) -> None:
        where = self._where
        for name in ("workloads", "edges"):
            value = getattr(self, name)
            if isinstance(value, (str, bytes, dict)) or not isinstance(value, Iterable):
                raise InstanceError(f"{where}: {name} must be a sequence, got {type(value).__name__}")
        workloads = tuple(_workload(w, f"{where}, task {i}") for i, w in enumerate(self.workloads))
        object.__setattr__(self, "workloads", workloads)
        object.__setattr__(self, "edges", tuple(_edge(e, where) for e in self.edges))
        if not self.workloads:
            raise InstanceError(f"{where}: empty task group (it needs at least one task)")
        if len(self.workloads) > MAX_TASKS:
            raise InstanceError(f"{where}: {len(self.workloads)} tasks (at most {MAX_TASKS})")
        n = len(self.workloads)
        seen: set[tuple[int, int]] = set()
        for u, v in self.edges:
            for end in (u, v):
                if not 0 <= end < n:
                    raise InstanceError(f"{where}: edge ({u}, {v}) names unknown task {end} (tasks are 0..{n - 1})")
            if u == v:
                raise InstanceError(f"{where}: self-loop on task {u}")
            if (u, v) in seen:
                raise InstanceError(f"{where}: duplicate edge ({u}, {v})")
            seen.add((u, v))
        cycle = _find_cycle(n, self.successors)
        if cycle is not None:
            path = " -> ".join(str(t) for t in cycle)
            raise InstanceError(f"{where}: precedence cycle through tasks {path}")

    @property
    def num_tasks(self) -> int:
        return len(self.workloads)

    def _adjacency(self, forward: bool) -> tuple[tuple[int, ...], ...]:
        out: list[list[int]] = [[] for _ in self.workloads]
        for u, v in self.edges:
            head, tail = (u, v) if forward else (v, u)
            out[head].append(tail)
        return tuple(tuple(a) for a in out)

    @cached_property
    def successors(self) -> tuple[tuple[int, ...], ...]:
        return self._adjacency(forward=True)

    @cached_property
    def predecessors(self) -> tuple[tuple[int, ...], ...]:
        return self._adjacency(forward=False)

    @cached_property
    def topological_order(self) -> tuple[int, ...]:
        """Kahn's order, smallest ready task first (deterministic)."""
        import heapq

        indegree = [len(p) for p in self.predecessors]
        ready = [t for t, d in enumerate(indegree) if d == 0]
        heapq.heapify(ready)
        order: list[int] = []
        while ready:
            t = heapq.heappop(ready)
            order.append(t)
            for s in self.successors[t]:
                indegree[s] -= 1
                if indegree[s] == 0:
                    heapq.heappush(ready, s)
        return tuple(order)

    @cached_property
    def levels(self) -> tuple[int, ...]:
        """Number of edges on the longest path from each task to a sink (sinks are level 0)."""
        level = [0] * self.num_tasks
        for t in reversed(self.topological_order):
            if self.successors[t]:
                level[t] = 1 + max(level[s] for s in self.successors[t])
        return tuple(level)

    @cached_property
    def total_workload(self) -> float:
        return float(sum(self.workloads))

    def to_dict(self) -> dict:
        out: dict = {"workloads": list(self.workloads), "edges": [list(e) for e in self.edges]}
        if self.name:
            out["name"] = self.name
        return out


@dataclass(frozen=True)
class Instance:
    """``num_robots`` homogeneous robots and the task groups they must complete."""

    num_robots: int
    groups: tuple[TaskGroup, ...]
    name: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "num_robots", _robots(self.num_robots, "robots"))
        if isinstance(self.groups, (str, bytes)) or not isinstance(self.groups, Iterable):
            raise InstanceError(f"groups: expected a sequence of TaskGroup, got {type(self.groups).__name__}")
        object.__setattr__(self, "groups", tuple(self.groups))
        if not self.groups:
            raise InstanceError("groups: an instance needs at least one task group")
        for i, g in enumerate(self.groups):
            if not isinstance(g, TaskGroup):
                raise InstanceError(f"groups: group {i} is a {type(g).__name__}, not a TaskGroup")
        total = sum(g.num_tasks for g in self.groups)
        if total > MAX_TASKS:
            raise InstanceError(f"groups: {total} tasks in all (at most {MAX_TASKS})")
        if total * self.num_robots > MAX_TASK_ROBOT_PAIRS:
            raise InstanceError(
                f"{total} tasks x {self.num_robots} robots = {total * self.num_robots:.3g} task-robot pairs, above "
                f"the limit {MAX_TASK_ROBOT_PAIRS:.0e} (the simulator keeps one noise draw per task and robot)"
            )

    @property
    def num_groups(self) -> int:
        return len(self.groups)

    @cached_property
    def group_offsets(self) -> np.ndarray:
        """``offsets[g]`` is the global id of group g's task 0; ``offsets[-1]`` the task count."""
        return np.concatenate([[0], np.cumsum([g.num_tasks for g in self.groups])]).astype(np.int64)

    @property
    def num_tasks(self) -> int:
        return int(self.group_offsets[-1])

    @cached_property
    def task_group(self) -> np.ndarray:
        """Group index of every task, by global task id."""
        return np.repeat(np.arange(self.num_groups), [g.num_tasks for g in self.groups])

    @cached_property
    def workloads(self) -> np.ndarray:
        """Workload of every task, by global task id."""
        return np.array([w for g in self.groups for w in g.workloads], dtype=np.float64)

    @cached_property
    def task_levels(self) -> np.ndarray:
        """Level (longest path to a sink) of every task, by global task id."""
        return np.array([lv for g in self.groups for lv in g.levels], dtype=np.int64)

    @cached_property
    def edge_index(self) -> np.ndarray:
        """All precedence edges in global task ids, shape ``(2, E)``."""
        pairs = [
            (int(off) + u, int(off) + v)
            for off, g in zip(self.group_offsets[:-1], self.groups, strict=True)
            for u, v in g.edges
        ]
        return np.array(pairs, dtype=np.int64).reshape(-1, 2).T

    def to_dict(self) -> dict:
        out: dict = {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "robots": self.num_robots,
            "groups": [g.to_dict() for g in self.groups],
        }
        if self.name:
            out["name"] = self.name
        return out

    @classmethod
    def from_dict(cls, data: object, where: str = "instance") -> Instance:
        return instance_from_dict(data, where)


_INSTANCE_KEYS = {"format", "version", "robots", "groups", "name"}
_GROUP_KEYS = {"workloads", "edges", "name"}


def _require_keys(data: dict, required: Iterable[str], allowed: set[str], where: str) -> None:
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise InstanceError(f"{where}: unknown key(s) {', '.join(map(repr, unknown))}")
    for key in required:
        if key not in data:
            raise InstanceError(f"{where}: missing field {key!r}")


def _group_from_dict(data: object, where: str) -> TaskGroup:
    if not isinstance(data, dict):
        raise InstanceError(f"{where}: expected an object, got {type(data).__name__}")
    _require_keys(data, ["workloads"], _GROUP_KEYS, where)
    workloads = data["workloads"]
    if not isinstance(workloads, list):
        raise InstanceError(f"{where}: 'workloads' must be a list")
    edges = data.get("edges", [])
    if not isinstance(edges, list):
        raise InstanceError(f"{where}: 'edges' must be a list of [u, v] pairs")
    name = data.get("name", "")
    if not isinstance(name, str):
        raise InstanceError(f"{where}: 'name' must be a string")
    return TaskGroup(tuple(workloads), tuple(edges), name, _where=where)


def instance_from_dict(data: object, where: str = "instance") -> Instance:
    """Build and validate an instance from its JSON object."""
    if not isinstance(data, dict):
        raise InstanceError(f"{where}: expected a JSON object, got {type(data).__name__}")
    _require_keys(data, ["format", "version", "robots", "groups"], _INSTANCE_KEYS, where)
    if data["format"] != FORMAT_NAME:
        raise InstanceError(f"{where}: format is {data['format']!r}, expected {FORMAT_NAME!r}")
    if not _is_integer(data["version"]) or data["version"] != FORMAT_VERSION:
        raise InstanceError(
            f"{where}: unsupported version {_short(data['version'])} (this library reads {FORMAT_VERSION})"
        )
    groups = data["groups"]
    if not isinstance(groups, list):
        raise InstanceError(f"{where}: 'groups' must be a list")
    name = data.get("name", "")
    if not isinstance(name, str):
        raise InstanceError(f"{where}: 'name' must be a string")
    _robots(data["robots"], f"{where}: robots")
    if len(groups) > MAX_TASKS:
        raise InstanceError(f"{where}: {len(groups)} groups (at most {MAX_TASKS} tasks in all)")
    parsed = tuple(_group_from_dict(g, f"{where}: group {i}") for i, g in enumerate(groups))
    try:
        return Instance(data["robots"], parsed, name)
    except InstanceError as exc:
        raise InstanceError(f"{where}: {exc}") from None


def _unique_keys(pairs: list[tuple[str, object]]) -> dict:
    """``object_pairs_hook`` that refuses a key given twice (``json`` would silently keep the last)."""
    out: dict = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKey(key)
        out[key] = value
    return out


class _DuplicateKey(ValueError):
    pass


def load_instance(path: str | os.PathLike) -> Instance:
    """Read and validate an instance file; errors name the file and the problem."""
    if not os.fspath(path):
        raise InstanceError("'': an empty file name, not an instance file")
    path = Path(path)
    try:
        if path.is_dir():
            raise InstanceError(f"{path}: is a directory, not an instance file")
        raw = read_bounded(path, MAX_FILE_BYTES)
    except OSError as exc:
        raise InstanceError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except ValueError as exc:  # too large, or endless (a device or a pipe)
        raise InstanceError(f"{path}: {exc}; not read") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise InstanceError(f"{path}: not UTF-8 text (an instance file is UTF-8 JSON)") from None
    try:
        data = json.loads(text, object_pairs_hook=_unique_keys)
    except _DuplicateKey as exc:
        raise InstanceError(f"{path}: key {exc.args[0]!r} is given more than once") from None
    except json.JSONDecodeError as exc:
        raise InstanceError(f"{path}: not valid JSON ({exc})") from None
    except RecursionError:
        raise InstanceError(f"{path}: JSON nested too deeply") from None
    except ValueError as exc:  # e.g. an integer literal of thousands of digits
        raise InstanceError(f"{path}: not valid JSON ({exc})") from None
    return instance_from_dict(data, where=str(path))


def save_instance(instance: Instance, path: str | os.PathLike, replace: bool = True) -> None:
    """Write an instance file atomically (``replace=False``: never over an existing file)."""
    atomic_write_text(path, json.dumps(instance.to_dict(), indent=1) + "\n", replace)
