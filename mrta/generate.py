"""Seeded random instances in the paper's setting, and the named evaluation sets.

The paper draws its DAGs "by the method of Suslova et al.", a recipe that is not
public. This module uses the order-based Erdos-Renyi construction common in the
scheduling literature (e.g. Cordeiro et al., "Random graph generation for
scheduling simulations", SIMUTools 2010):

1. draw the number of tasks ``n`` uniformly from ``[min_tasks, max_tasks]``;
2. draw each workload uniformly from ``[min_workload, max_workload]``;
3. for every pair ``i < j`` (in a random permutation of the tasks) add the
   edge ``i -> j`` with probability ``edge_probability``;
4. while the group has more than one weakly connected component, join the
   component holding the first task (in permutation order) to another one by an
   edge between a uniformly chosen task of each, oriented along the permutation.

Step 3 yields every DAG whose topological order is the permutation; step 4
makes each group one weakly connected DAG, as a task group of the paper is, while
keeping multiple sources and sinks possible.

The evaluation sets are derived from the seeds written below: instance ``i`` of
the ``test`` set at scale ``m x n`` is ``generate_instance(m, n, seed=(TEST_SEED, m, n, i))``,
so everyone regenerates the same sets and a set's first ``k`` instances are the
same whatever its size.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from mrta.instance import MAX_ROBOTS, MAX_TASK_ROBOT_PAIRS, MAX_TASKS, Instance, TaskGroup

TEST_SEED = 2022_0001
"""Seed of the Table I / Figure 4 test sets (50 instances per scale, as in the paper)."""
VALIDATION_SEED = 2022_0002
"""Seed of the validation sets used while training; disjoint from the test sets."""
TRAINING_SEED = 2022_0003
"""Seed of the default stream of training instances."""

INSTANCE_SETS: dict[str, int] = {"test": TEST_SEED, "validation": VALIDATION_SEED}


@dataclass(frozen=True)
class GeneratorConfig:
    """Distribution of random task groups (defaults: the paper's Section V-A)."""

    min_tasks: int = 2
    """Fewest tasks in a group (paper: 2)."""
    max_tasks: int = 15
    """Most tasks in a group (paper: 15)."""
    min_workload: float = 1000.0
    """Lower end of the uniform workload interval (paper: 1000)."""
    max_workload: float = 10000.0
    """Upper end of the uniform workload interval (paper: 10000)."""
    edge_probability: float = 0.3
    """Probability of each order-respecting edge; not given by the paper."""

    def __post_init__(self) -> None:
        if not 1 <= self.min_tasks <= self.max_tasks:
            raise ValueError("need 1 <= min_tasks <= max_tasks")
        if not 0 < self.min_workload <= self.max_workload:
            raise ValueError("need 0 < min_workload <= max_workload")
        if not 0.0 <= self.edge_probability <= 1.0:
            raise ValueError("edge_probability must lie in [0, 1]")


def _weak_components(n: int, edges: list[tuple[int, int]]) -> list[int]:
    parent = list(range(n))

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for u, v in edges:
        parent[find(u)] = find(v)
    return [find(x) for x in range(n)]


def generate_group(rng: np.random.Generator, config: GeneratorConfig = GeneratorConfig()) -> TaskGroup:
    """One random, weakly connected task group."""
    n = int(rng.integers(config.min_tasks, config.max_tasks + 1))
    workloads = rng.uniform(config.min_workload, config.max_workload, size=n)
    order = rng.permutation(n)
    rank = np.empty(n, dtype=np.int64)
    rank[order] = np.arange(n)
    upper = np.triu(rng.random((n, n)) < config.edge_probability, k=1)
    edges = [(int(order[i]), int(order[j])) for i, j in zip(*np.nonzero(upper), strict=True)]
    while True:
        comp = _weak_components(n, edges)
        roots = sorted(set(comp), key=lambda r: min(rank[t] for t in range(n) if comp[t] == r))
        if len(roots) == 1:
            break
        first = [t for t in range(n) if comp[t] == roots[0]]
        other_root = roots[int(rng.integers(1, len(roots)))]
        other = [t for t in range(n) if comp[t] == other_root]
        a = first[int(rng.integers(len(first)))]
        b = other[int(rng.integers(len(other)))]
        edges.append((a, b) if rank[a] < rank[b] else (b, a))
    return TaskGroup(tuple(float(w) for w in workloads), tuple(sorted(edges)))


def check_scale(num_robots: int, num_groups: int, config: GeneratorConfig = GeneratorConfig()) -> None:
    """Refuse (``ValueError``) a scale whose instances could exceed the instance limits, before generating any:
    with ``max_tasks`` tasks per group, ``num_groups`` groups and ``num_robots`` robots."""
    for name, value, high in (("robots", num_robots, MAX_ROBOTS), ("groups", num_groups, MAX_TASKS)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 1 <= value <= high:
            raise ValueError(f"{name} must be an integer from 1 to {high}, got {value!r}")
    tasks = num_groups * config.max_tasks
    if tasks > MAX_TASKS or tasks * num_robots > MAX_TASK_ROBOT_PAIRS:
        raise ValueError(
            f"{num_robots} robots and {num_groups} groups of up to {config.max_tasks} tasks give up to {tasks} tasks "
            f"and {tasks * num_robots:.3g} task-robot pairs (the limits: {MAX_TASKS} tasks, "
            f"{MAX_TASK_ROBOT_PAIRS:.0e} pairs)"
        )


def generate_instance(
    num_robots: int,
    num_groups: int,
    seed: int | tuple[int, ...] | np.random.Generator,
    config: GeneratorConfig = GeneratorConfig(),
) -> Instance:
    """A random instance; the same seed gives the same instance."""
    check_scale(num_robots, num_groups, config)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    groups = tuple(generate_group(rng, config) for _ in range(num_groups))
    return Instance(num_robots, groups)


def instance_set(
    kind: Literal["test", "validation"],
    num_robots: int,
    num_groups: int,
    size: int = 50,
    config: GeneratorConfig = GeneratorConfig(),
) -> list[Instance]:
    """The named, fixed evaluation set at one scale."""
    base = INSTANCE_SETS[kind]
    return [generate_instance(num_robots, num_groups, (base, num_robots, num_groups, i), config) for i in range(size)]


def training_instance(
    num_robots: int, num_groups: int, index: int, seed: int = 0, config: GeneratorConfig = GeneratorConfig()
) -> Instance:
    """Instance ``index`` of the training stream of run ``seed`` (seeds disjoint from the evaluation sets)."""
    return generate_instance(num_robots, num_groups, (TRAINING_SEED, seed, index), config)


def training_stream(num_robots: int, num_groups: int, seed: int = 0, config: GeneratorConfig = GeneratorConfig()):
    """The endless stream of :func:`training_instance` for run ``seed``."""
    i = 0
    while True:
        yield training_instance(num_robots, num_groups, i, seed, config)
        i += 1


def scale_name(scale: tuple[int, int]) -> str:
    """``(10, 20)`` as ``"10x20"``: robots by groups."""
    return f"{scale[0]}x{scale[1]}"


def parse_scale(name: str) -> tuple[int, int]:
    """``"10x20"`` as ``(10, 20)``; a ``ValueError`` naming the text otherwise."""
    robots, sep, groups = name.partition("x")
    if not sep or not robots.isdigit() or not groups.isdigit():
        raise ValueError(f"{name!r}: not a scale (ROBOTSxGROUPS, e.g. 10x10)")
    return int(robots), int(groups)
