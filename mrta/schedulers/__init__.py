"""Schedulers behind one interface, and a registry ``name -> factory``."""

from __future__ import annotations

import re
from collections.abc import Callable

from mrta.schedulers.base import Oracle, Scheduler
from mrta.schedulers.clairvoyant import ClairvoyantRollout
from mrta.schedulers.gch import GreedyConstructive
from mrta.schedulers.lookahead import Lookahead
from mrta.schedulers.mininterfere import MinInterfere
from mrta.schedulers.priority import PriorityListScheduler, ShortestCriticalPath, ShortestRemainingWork
from mrta.schedulers.random_task import RandomScheduler
from mrta.schedulers.rollout import DeepRollout, MonteCarloRollout, NominalRollout, Rollout

SCHEDULERS: dict[str, Callable[[], Scheduler]] = {
    "random": RandomScheduler,
    "gch": GreedyConstructive,
    "mininterfere": MinInterfere,
    "srpt": ShortestRemainingWork,
    "cpath": ShortestCriticalPath,
    "lookahead": Lookahead,
    "rollout": Rollout,
    "rollout_nominal": NominalRollout,
    "rollout_deep": DeepRollout,
    "rollout_mc": MonteCarloRollout,
}
"""Every built-in scheduler by the name the CLI and the harness use: the paper's three baselines (Table I),
then the strong classical schedulers that are our additions."""
PAPER_SCHEDULERS: tuple[str, ...] = ("random", "gch", "mininterfere")
"""The registry's entries that the paper defines (its Table I baselines); every other entry is ours. The
:class:`ClairvoyantRollout`, an :class:`~mrta.schedulers.base.Oracle` handed the episode's own environment, is
importable here but not registered: it schedules only where the harness attaches it."""


def origin(name: str) -> str:
    """Where a registered scheduler comes from: ``"paper"`` or ``"ours"``."""
    if name not in SCHEDULERS:
        raise ValueError(f"unknown method {name!r}")
    return "paper" if name in PAPER_SCHEDULERS else "ours"


def describe(name: str) -> str:
    """A scheduler's one-line description: the first sentence of its class docstring (its first paragraph's,
    joined across the docstring's line breaks)."""
    factory = SCHEDULERS[name]
    paragraph = " ".join((factory.__doc__ or "").strip().split("\n\n")[0].split())
    end = re.search(r"(?<!\bal)(?<!\be\.g)(?<!\bi\.e)\.\s", paragraph)  # not after "et al.", "e.g.", "i.e."
    return paragraph if end is None else paragraph[: end.start() + 1]


def make_scheduler(name: str) -> Scheduler:
    """A fresh scheduler by registry name."""
    try:
        return SCHEDULERS[name]()
    except KeyError:
        known = ", ".join(sorted(SCHEDULERS))
        raise ValueError(f"unknown method {name!r} (known: {known})") from None


__all__ = [
    "PAPER_SCHEDULERS",
    "ClairvoyantRollout",
    "Oracle",
    "SCHEDULERS",
    "GreedyConstructive",
    "Lookahead",
    "MinInterfere",
    "NominalRollout",
    "PriorityListScheduler",
    "RandomScheduler",
    "Rollout",
    "Scheduler",
    "ShortestCriticalPath",
    "ShortestRemainingWork",
    "DeepRollout",
    "describe",
    "make_scheduler",
    "origin",
]
