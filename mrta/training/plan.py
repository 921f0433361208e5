"""A training plan: runs, each after the run it continues, trained one after another in this process or all at once
as one graph of Ray tasks. The one executor of a plan of runs (the replication's ``python -m mrta.replication train
GROUP`` and its notebooks train the registry's runs with it); ``mrta train`` trains one run with
:func:`mrta.training.loop.train` itself, and shares :func:`config_differences` with it.

Every run resumes its own checkpoint, so an interrupted plan continues where it stopped, and a Ray task whose
worker died is retried (:data:`mrta.cluster.RETRIES` times) and continues from the run's last saved iteration,
ending bit-identical to an uninterrupted run. Before anything trains, every checkpoint already there is checked
against the plan: a run whose checkpoint was made with other settings is refused (only ``iterations`` may grow),
and a complete one is left alone, without taking its lock (a run continuing from it may hold it).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from mrta.parallel import backend_name
from mrta.training.config import TrainConfig


@dataclass(frozen=True)
class PlannedRun:
    """One run of a plan."""

    name: str
    config: TrainConfig
    path: Path
    """Its checkpoint; its log and config are written beside it."""
    after: str | None = None
    """The name of the plan's run whose checkpoint this one starts from (``config.init_from``), if any."""


class PlanConflict(ValueError):
    """A run's checkpoint exists with settings other than the plan's."""


def config_differences(wanted: TrainConfig, stored: TrainConfig, name: Callable[[str], str] = str) -> list[str]:
    """Where ``wanted`` departs from a checkpoint's ``stored`` config, one phrase each, the settings named by
    ``name`` (the CLI passes its option names); ``iterations`` may differ (a resumed run may be extended)."""
    out = []
    for f in fields(stored):
        if f.name == "iterations":
            continue
        a, b = getattr(wanted, f.name), getattr(stored, f.name)
        if f.name == "policy":
            out += [
                f"{name(p.name)} {getattr(a, p.name)} (checkpoint: {getattr(b, p.name)})"
                for p in fields(b)
                if getattr(a, p.name) != getattr(b, p.name)
            ]
        elif f.name == "model":
            out += ["the execution-model options"] if a != b else []
        elif a != b:
            out.append(f"{name(f.name)} {a} (checkpoint: {b})")
    return out


def iterations_done(run: PlannedRun) -> int:
    """The iterations in ``run``'s checkpoint (0 without one); a :class:`PlanConflict` if it was made with other
    settings."""
    from mrta.training.checkpoint import read_checkpoint

    if not run.path.exists():
        return 0
    data, stored = read_checkpoint(run.path)
    differences = config_differences(run.config, stored)
    if differences:
        raise PlanConflict(
            f"{run.path}: {'; '.join(differences)}: the checkpoint was made with other settings than run "
            f"{run.name!r}'s; move it away or train to another file"
        )
    return data["iteration"]


def train_plan(plan: Sequence[PlannedRun], backend: str | None = None, log: Callable[[str], Any] = print) -> dict:
    """Train (or continue) every run of ``plan`` that is not complete, each after the run it continues: one after
    another here, or on the Ray backend (``backend`` or ``MRTA_BACKEND``) all submitted at once. Every checkpoint
    is checked first (:func:`iterations_done`). Returns ``name: iterations`` of every run."""
    done = {run.name: iterations_done(run) for run in plan}
    todo = []
    for run in plan:
        if done[run.name] >= run.config.iterations:
            log(f"{run.path}: complete at {done[run.name]} iterations, nothing to do")
        else:
            todo.append(run)
    if not todo:
        return done
    if backend_name(backend) == "ray":
        log(f"{len(todo)} runs submitted to Ray: {', '.join(run.name for run in todo)}")
        for name, (path, iterations) in train_graph(todo).items():
            log(f"wrote {path} ({iterations} iterations)")
            done[name] = iterations
        return done
    from mrta.training.loop import train

    for run in todo:
        log(f"train {run.name}: {run.path}")
        done[run.name] = train(run.config, run.path, resume=True).iteration
    return done


def _train_task(config: TrainConfig, path: str, *after: Any) -> tuple[str, int]:
    """One training run as a Ray task: it resumes its own checkpoint, so a retry continues where a dead worker
    stopped (``after``: the results of the runs it continues, which makes Ray start it after them)."""
    import torch

    from mrta import cluster
    from mrta.training.loop import train

    cluster.mark_task()
    torch.set_num_threads(1)
    state = train(config, path, resume=True, progress=False)
    return path, state.iteration


def train_graph(plan: Sequence[PlannedRun]) -> dict[str, tuple[str, int]]:
    """Train ``plan`` as one graph of Ray tasks, all submitted at once, each started after the run it continues
    where that run is in the plan; the checkpoints are written where the plan says, on the filesystem the nodes
    share. Returns ``name: (path, iterations)``."""
    from mrta import cluster

    ray = cluster.connect()
    remote = ray.remote(num_cpus=1, max_retries=cluster.RETRIES)(_train_task)
    refs: dict[str, Any] = {}
    for run in plan:
        deps = [refs[run.after]] if run.after in refs else []
        refs[run.name] = remote.remote(run.config, str(run.path), *deps)
    try:
        return {name: cluster.result(ray, ref) for name, ref in refs.items()}
    except BaseException:
        for ref in refs.values():
            ray.cancel(ref, force=True)
        raise
