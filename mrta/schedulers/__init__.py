"""Schedulers behind one interface, and a registry ``name -> factory``."""

from __future__ import annotations

from collections.abc import Callable

from mrta.schedulers.base import Scheduler
from mrta.schedulers.gch import GreedyConstructive
from mrta.schedulers.mininterfere import MinInterfere
from mrta.schedulers.random_task import RandomScheduler

SCHEDULERS: dict[str, Callable[[], Scheduler]] = {
    "random": RandomScheduler,
    "gch": GreedyConstructive,
    "mininterfere": MinInterfere,
}
"""The paper's baselines (Table I), by the names the CLI and the harness use."""


def make_scheduler(name: str) -> Scheduler:
    """A fresh scheduler by registry name."""
    try:
        return SCHEDULERS[name]()
    except KeyError:
        known = ", ".join(sorted(SCHEDULERS))
        raise ValueError(f"unknown method {name!r} (known: {known})") from None


__all__ = ["SCHEDULERS", "GreedyConstructive", "MinInterfere", "RandomScheduler", "Scheduler", "make_scheduler"]
