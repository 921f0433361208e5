"""Training the scheduling policy: ``config`` (what a run depends on), ``checkpoint`` (its files and the one way to
load a policy), ``logs`` (what a run's log says), ``loop`` (rollouts, demonstrations, the loss, the loop, top to
bottom), ``plan`` (the one executor of a plan of runs, each after the run it continues).

The harness (:mod:`mrta.evaluate`) sits below this package: the loop validates through it, and it loads nothing
from here. The package imports its modules lazily, so that ``mrta.training.checkpoint`` loads without the loop.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "TrainConfig": "config",
    "ConfigError": "config",
    "CheckpointError": "checkpoint",
    "PolicySchedulerFactory": "checkpoint",
    "TrainingState": "checkpoint",
    "load_policy": "checkpoint",
    "read_checkpoint": "checkpoint",
    "read_log": "checkpoint",
    "best_validation": "logs",
    "run_cost": "logs",
    "train": "loop",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'mrta.training' has no attribute {name!r}")
    return getattr(importlib.import_module(f"mrta.training.{_EXPORTS[name]}"), name)
