"""What a training run's log says: the iteration of its best validation (the weights its checkpoint keeps) and what
the run cost, with the runs it started from."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

from mrta.training.checkpoint import config_path, log_path, read_log


def best_validation(log) -> tuple[int, float]:
    """The iteration of a training log's (:func:`~mrta.training.checkpoint.read_log`) best (lowest) greedy
    validation, and that validation: the weights a checkpoint schedules with."""
    validated = log.dropna(subset=["validation/average_completion"])
    best = validated.loc[validated["validation/average_completion"].idxmin()]
    return int(best["iteration"]), float(best["validation/average_completion"])


@dataclass(frozen=True)
class TrainingCost:
    """What a checkpoint's training took, from its logs, with the runs it started from."""

    iterations: int
    """Iterations logged so far."""
    planned: int
    """Iterations its configs ask for (more than ``iterations`` while a run is still under way)."""
    hours: float

    def iterations_text(self) -> str:
        if self.iterations >= self.planned:
            return str(self.iterations)
        return f"{self.iterations} of {self.planned} (still training)"

    def columns(self) -> dict:
        """The table columns of this cost."""
        return {"iterations": self.iterations, "planned_iterations": self.planned, "hours": self.hours,
                "iterations_text": self.iterations_text()}  # fmt: skip


def run_cost(checkpoint: str | os.PathLike) -> TrainingCost:
    """What the run that wrote ``checkpoint`` cost (from its log and config), with the run it started from (its
    config's ``init_from``, followed back): a curriculum's later stage costs its earlier ones too. A missing log
    or config counts as nothing done or planned."""
    iterations, planned, hours = 0, 0, 0.0
    path, seen = Path(checkpoint), set()
    while path not in seen:
        seen.add(path)
        if log_path(path).exists():
            log = read_log(path)
            iterations += len(log)
            hours += float(log["time/seconds"].sum()) / 3600
        config = config_path(path)
        stored = json.loads(config.read_text()) if config.exists() else {}
        planned += int(stored.get("iterations", 0))
        if not stored.get("init_from"):
            break
        path = Path(stored["init_from"])
    return TrainingCost(iterations, max(planned, iterations), hours)
