"""The registry's runs as files: where each checkpoint lies, which checkpoint each table uses, and how a group of
runs is trained into them (on the library's one executor, :func:`mrta.training.plan.train_plan`)."""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

from mrta.replication.methods import scale_name
from mrta.replication.runs import CHECKPOINTS, RUNS, Run, run, run_of, selected
from mrta.training.config import TrainConfig

REPOSITORY = Path(__file__).resolve().parents[2]
"""The repository's root: relative paths of the replication are read from it, whatever the working directory
(``make lab`` runs its kernels in ``notebooks/``)."""


def in_repository(path: str | os.PathLike) -> Path:
    """``path`` itself if absolute, else the same path under :data:`REPOSITORY`."""
    path = Path(path)
    return path if path.is_absolute() else REPOSITORY / path


def relocated(run: Run, root: str | os.PathLike = CHECKPOINTS) -> tuple[TrainConfig, Path]:
    """``run``'s config and checkpoint with the checkpoints folder at ``root`` (a run it continues included)."""
    root = Path(root)
    config = run.config
    if run.after is not None:
        config = replace(config, init_from=str(root / f"{run.after}.pt"))
    return config, root / f"{run.name}.pt"


def checkpoint_path(name: str, root: str | os.PathLike = CHECKPOINTS) -> Path:
    """Run ``name``'s checkpoint with the checkpoints folder at ``root`` (a relative root is the repository's)."""
    return in_repository(relocated(run(name), root)[1])


def table1_runs(scales, root: str | os.PathLike = CHECKPOINTS) -> dict[tuple[int, int], str]:
    """Table I's "Ours" at each scale: the paper policy at the paper's budget (``paper-budget/SCALE``) where its
    checkpoint is under ``root``, else the shipped 500-iteration run."""
    out = {}
    for scale in scales:
        longer = f"paper-budget/{scale_name(scale)}"
        found = longer in RUNS and checkpoint_path(longer, root).exists()
        out[scale] = longer if found else scale_name(scale)
    return out


def policy_checkpoints(policy: str, scales, root: str | os.PathLike = CHECKPOINTS) -> dict[tuple[int, int], Path]:
    """The shipped checkpoint of learned method ``policy`` (:func:`~mrta.replication.runs.run_of`) at each
    scale under ``root``, or of Table I's "Ours" for ``table1`` (:func:`table1_runs`); a missing one is a
    ``FileNotFoundError`` naming it (a table never loses its policy column silently)."""
    if policy == "table1":
        names = table1_runs(scales, root)
    else:
        names = {scale: run_of(policy, scale_name(scale)).name for scale in scales}
    out = {scale: checkpoint_path(name, root) for scale, name in names.items()}
    missing = [str(p) for p in out.values() if not p.exists()]
    if missing:
        raise FileNotFoundError(f"missing checkpoint(s): {', '.join(missing)} (make train writes them)")
    return out


def describe(name: str, root: str | os.PathLike = CHECKPOINTS) -> str:
    """A run's checkpoint in words: its name, its iterations of those planned, and which iteration's weights it
    holds (the best validation's, what every table uses)."""
    from mrta.training.checkpoint import read_log
    from mrta.training.logs import best_validation

    log = read_log(checkpoint_path(name, root))
    best, _ = best_validation(log)
    done, planned = int(log["iteration"].max()), run(name).config.iterations
    return f"`{name}` ({done} of {planned} iterations; the weights of iteration {best}, its best validation)"


def smoke(config: TrainConfig) -> TrainConfig:
    """The quick path's stand-in of a recipe: three iterations of two rollouts (the warm start kept if any)."""
    return replace(config, iterations=3, imitation_iterations=min(2, config.imitation_iterations), rollouts=2,
                   validation_instances=2)  # fmt: skip


def plan(names: list[str], root: str | os.PathLike = CHECKPOINTS, quick: bool = False) -> list:
    """The training plan (:class:`~mrta.training.plan.PlannedRun`) of the runs of ``names`` (groups or runs,
    :func:`~mrta.replication.runs.selected`) with their checkpoints under ``root``; ``quick``: their :func:`smoke`
    versions (never into the shipped checkpoints)."""
    from mrta.training.plan import PlannedRun

    if quick and Path(root).resolve() == CHECKPOINTS.resolve():
        raise ValueError("the quick path's runs never go into the shipped checkpoints; give another root")
    out = []
    for r in selected(names):
        config, path = relocated(r, root)
        out.append(PlannedRun(r.name, smoke(config) if quick else config, path, r.after))
    return out


def train_runs(
    names: list[str], root: str | os.PathLike = CHECKPOINTS, quick: bool = False, backend: str | None = None
) -> list[Path]:
    """Train (or continue) the runs of ``names`` into ``root`` (:func:`plan`), each after the run it continues
    (the Ray backend submits them all at once). Returns the checkpoints."""
    from mrta.training.plan import train_plan

    runs = plan(names, root, quick)
    train_plan(runs, backend=backend)
    return [r.path for r in runs]


def runs_markdown(root: str | os.PathLike = CHECKPOINTS, command: str = "") -> str:
    """Every run of the registry as a table: its group, status, iterations done of those planned, best greedy
    validation (from its training log under ``root``; without noise where its model has none) and note."""
    from mrta.stats import markdown
    from mrta.training.checkpoint import log_path, read_log
    from mrta.training.logs import best_validation

    cells = []
    for r in RUNS.values():
        path = checkpoint_path(r.name, root)
        done, best = "not trained", "-"
        if log_path(path).exists():
            log = read_log(path)
            done = f"{len(log)} of {r.config.iterations}"
            iteration, value = best_validation(log)
            best = f"{value:.0f} (iteration {iteration}{', no noise' if r.config.model.noise_std == 0 else ''})"
        cells.append([f"`{r.name}`", r.group, r.status, done, best, r.note])
    header = ["run", "group", "status", "iterations", "best validation", "note"]
    note = (
        "A run is *shipped* when a table here reads its weights and a *probe* when none does (its log and config are "
        "in git, its weights are not). Validation: the mean completion time of greedy decoding on the run's "
        "validation instances, the measure that picks the weights a checkpoint keeps."
    )
    return markdown(header, cells) + f"\n\n{note}\n\nMade by: `{command}`\n"
