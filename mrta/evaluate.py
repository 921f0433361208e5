"""Evaluation harness: schedulers on fixed instance sets with common random numbers.

Every method sees the same instances and, for a given ``(instance, seed)``, the
same execution-noise stream: the environment is reset with the seed
``(seed, instance_index)``, whatever the method. A scheduler's own randomness
(Random's choices, a sampled policy) comes from the separate seed
``(seed, instance_index, 1)``, so it never shifts the noise.
"""

from __future__ import annotations

import csv
import io
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, fields

import numpy as np

from mrta import warmup
from mrta.execution import ExecutionModel
from mrta.files import atomic_write_text
from mrta.instance import Instance
from mrta.parallel import backend_name, default_workers, parallel_map
from mrta.schedulers import Scheduler, make_scheduler
from mrta.schedulers.base import Oracle
from mrta.seeding import check_seeds
from mrta.sim import EpisodeResult, MRTAEnv

SchedulerFactory = Callable[[], Scheduler]


def episode_seed(seed: int, index: int) -> tuple[int, int]:
    """The noise seed of episode ``seed`` of a set's ``index``-th instance, as ``MRTAEnv.reset`` takes it: every
    method sees these draws, and so does a hindsight search of that episode (:mod:`mrta.exact.protocol`)."""
    return (seed, index)


def scheduler_seed(seed: int, index: int) -> tuple[int, int, int]:
    """The seed of a scheduler's own randomness in that episode, apart from the noise."""
    return (seed, index, 1)


@dataclass(frozen=True)
class EpisodeRecord:
    """One row of the tidy results table."""

    method: str
    robots: int
    groups: int
    instance: int
    seed: int
    average_completion: float
    makespan: float
    decisions: int
    mean_decision_ms: float


def run_episode(
    instance: Instance,
    scheduler: Scheduler,
    model: ExecutionModel | None = None,
    seed: int | Sequence[int] | None = 0,
    scheduler_seed: int | Sequence[int] | None = None,
    record_schedule: bool = True,
) -> tuple[EpisodeResult, np.ndarray]:
    """Run one episode; return its result and the wall time of every decision, in seconds. An
    :class:`~mrta.schedulers.base.Oracle` is handed the environment after its reset. A scheduler that is a
    compiled rule (:meth:`~mrta.schedulers.base.Scheduler.compiled_rule`) plays the whole episode in compiled
    code, with the same decisions; each of its decision times is then the episode's wall time over its decisions
    (the simulator's steps included)."""
    env = MRTAEnv(instance, model, record_schedule=record_schedule)
    scheduler.reset(instance, scheduler_seed if scheduler_seed is not None else seed)
    obs, _ = env.reset(seed=seed)
    if isinstance(scheduler, Oracle):
        scheduler.attach(env)
    clock = time.perf_counter
    compiled = None if isinstance(scheduler, Oracle) else scheduler.compiled_rule()
    if compiled is not None:
        start = clock()
        env.run(compiled.rule, compiled.params, compiled.rng)
        elapsed = clock() - start
        return env.result(), np.full(env.decisions, elapsed / env.decisions)
    decision_times = []
    done = False
    while not done:
        start = clock()
        action = scheduler.act(obs)
        decision_times.append(clock() - start)
        obs, _, done, _, _ = env.step(action)
    return env.result(), np.array(decision_times)


Method = str | Scheduler | SchedulerFactory
"""A registry name, a scheduler (reset before each episode, so one object serves them all) or a factory."""


def scheduler_factory(method: Method) -> SchedulerFactory:
    """A function making ``method``'s scheduler (a ``TypeError`` for anything that is not a :data:`Method`)."""
    if isinstance(method, str):
        return lambda: make_scheduler(method)
    if isinstance(method, Scheduler):
        return lambda: method
    if callable(method):
        return method
    raise TypeError(
        f"a method is a registry name, a Scheduler or a function returning one, got {type(method).__name__}"
    )


def _run_jobs(
    job: tuple[str, Method, list[tuple[int, Instance]], Sequence[int], ExecutionModel],
) -> list[EpisodeRecord]:
    name, method, indexed, seeds, model = job
    factory = scheduler_factory(method)
    scheduler = factory()
    rows = []
    for index, instance in indexed:
        for seed in seeds:
            result, times = run_episode(
                instance,
                scheduler,
                model,
                episode_seed(seed, index),
                scheduler_seed(seed, index),
                record_schedule=False,
            )
            rows.append(
                EpisodeRecord(
                    method=name,
                    robots=instance.num_robots,
                    groups=instance.num_groups,
                    instance=index,
                    seed=seed,
                    average_completion=result.average_completion,
                    makespan=result.makespan,
                    decisions=result.decisions,
                    mean_decision_ms=float(times.mean() * 1e3),
                )
            )
    return rows


def evaluate(
    methods: Sequence[str] | Mapping[str, Method],
    instances: Sequence[Instance],
    model: ExecutionModel | None = None,
    seeds: Sequence[int] = (0,),
    workers: int | None = None,
    backend: str | None = None,
    progress: bool = False,
) -> list[EpisodeRecord]:
    """Run every method on every instance and seed; rows come back in a fixed order (the methods' order given).

    ``methods`` are registry names, or a mapping ``label -> name, Scheduler or factory`` (a
    scheduler or factory must be picklable when ``workers > 1``). ``workers`` defaults to the
    number of cores (the cluster's CPUs on Ray). ``backend``: ``local`` or ``ray`` (default ``MRTA_BACKEND``, else
    local); the rows are the same on both. Instance ``i`` keeps index ``i`` in the table. ``progress``: a bar on
    stderr, one step per method and instance (the jobs are then that fine; the rows are the same).
    """
    model = model if model is not None else ExecutionModel()
    if not isinstance(model, ExecutionModel):
        raise TypeError(f"model must be an ExecutionModel, got {type(model).__name__}")
    named = dict(methods) if isinstance(methods, Mapping) else {m: m for m in methods}
    if not named:
        raise ValueError("methods: give at least one method")
    if not isinstance(methods, Mapping) and len(named) < len(methods):
        raise ValueError("methods: a method is given more than once")
    for method in named.values():
        scheduler_factory(method)  # refuse a wrong kind here, not in a worker
    instances = list(instances)
    if not instances:
        raise ValueError("instances: give at least one instance")
    for i, instance in enumerate(instances):
        if not isinstance(instance, Instance):
            raise TypeError(f"instances: item {i} is a {type(instance).__name__}, not an Instance")
    seeds = check_seeds(seeds)
    backend_name(backend)  # an unknown backend is refused before anything runs
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers must be a positive integer or None (one per core), got {workers!r}")
    workers = workers or default_workers(backend)
    # Before any clock starts: no decision time counts compilation, and the pool's forked workers inherit the
    # compiled core instead of each loading it.
    warmup.load(announce=progress)
    indexed = list(enumerate(instances))
    chunks = len(indexed) if progress else max(1, min(len(indexed), 4 * workers // max(1, len(named))))
    # Chunk by chunk, every method in each: the jobs' costs then come evenly in time, and so does a bar's ETA.
    jobs = [
        (name, method, indexed[c::chunks], tuple(seeds), model) for c in range(chunks) for name, method in named.items()
    ]
    batches = parallel_map(_run_jobs, jobs, workers, backend=backend, progress="evaluate" if progress else None)
    order = {name: i for i, name in enumerate(named)}
    rows = [row for batch in batches for row in batch]
    return sorted(rows, key=lambda r: (order[r.method], r.robots, r.groups, r.instance, r.seed))


def to_csv(rows: Iterable[EpisodeRecord]) -> str:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow([f.name for f in fields(EpisodeRecord)])
    for row in rows:
        writer.writerow(asdict(row).values())
    return out.getvalue()


def write_csv(rows: Iterable[EpisodeRecord], path: str | os.PathLike, replace: bool = True) -> None:
    """Write the tidy table atomically (``replace=False``: never over an existing file)."""
    atomic_write_text(path, to_csv(rows), replace)
