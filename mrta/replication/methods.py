"""The replication's one vocabulary: each method's key in the episode files, its label in the tables, its colour in
the figures, and the spelling of a scale.

A method's key is what the harness writes in an episode file's ``method`` column; the schedulers of the library
keep their registry names (:mod:`mrta.schedulers`), the learned policies are named here. The DAgger runs shown
beside the shipped DAgger policy (notebook 09) are methods too: their keys and labels are their runs' own
(:attr:`mrta.replication.runs.Run.method`), so a run and its row are written once, in the registry.
"""

from __future__ import annotations

from collections.abc import Iterable

from mrta.generate import parse_scale, scale_name  # noqa: F401 (the replication's spelling of a scale)
from mrta.replication import runs
from mrta.training.config import EXACT_TEACHER

POLICY = "policy"
"""The paper policy: the paper's network, trained by the paper's REINFORCE (Table I's "Ours")."""
EXTENDED = "extended"
"""The extended policy (ours): decision features and srpt's advice, cloning srpt, then PPO."""
DAGGER = "dagger"
"""The DAgger policy (ours): the extended network 3x wider, taught by the search (DAgger), then PPO."""
SEARCH = "rollout"
"""The rollout search (ours): without noise the exact rollout, with noise its Monte Carlo version."""
TEACHER = "rollout_nominal"
"""The rollout on the model's noise-free copy: the DAgger teacher."""
DEEP = "rollout_deep"
"""The rollout search two decisions deep (ours)."""
MONTE_CARLO = "rollout_mc"
"""The Monte Carlo rollout search, 8 candidates x 64 samples (ours): the teacher of DAgger under noise."""
EXACT = EXACT_TEACHER
"""The branch and bound at every decision (:class:`mrta.exact.replan.ExactReplanning`): the exact teacher."""
CLAIRVOYANT = "rollout_clairvoyant"
"""The clairvoyant rollout: an oracle that knows an episode's future draws, not a scheduler."""
CLIENT = "maskable_ppo"
"""The Gymnasium env's reference client, sb3-contrib's MaskablePPO (:data:`mrta.gym.client.LABEL`)."""

STRONG_CLASSICAL: tuple[str, ...] = ("srpt", "cpath", "lookahead", SEARCH)
"""Our strong classical schedulers and the searches over them (not the paper's)."""

LABELS: dict[str, str] = {
    "random": "Random",
    "gch": "GCH",
    "mininterfere": "MinInterfere",
    POLICY: "Policy ('Ours')",
    "srpt": "SRPT (ours)",
    "cpath": "CritPath (ours)",
    "lookahead": "Lookahead (ours)",
    SEARCH: "Rollout search (ours)",
    TEACHER: "Rollout on the nominal copy (ours; the DAgger teacher)",
    DEEP: "Rollout search two decisions deep (ours)",
    MONTE_CARLO: "Monte Carlo rollout search, 8 x 64 (ours)",
    EXACT: "Branch and bound at every decision (ours; the exact teacher)",
    CLAIRVOYANT: "Clairvoyant rollout (ours; an oracle, not a scheduler: it knows the episode's future draws)",
    EXTENDED: "Extended policy (ours)",
    DAGGER: "DAgger policy (ours)",
    CLIENT: "MaskablePPO on the Gymnasium env (ours; sb3-contrib)",
}
"""Each method's label in every table and legend (the DAgger runs' own come from the registry)."""

NAMES: dict[str, str] = {POLICY: "paper policy", EXTENDED: "extended policy", DAGGER: "DAgger policy"}
"""The learned policies' names inside a sentence."""

LEARNED: tuple[str, ...] = (POLICY, EXTENDED, DAGGER)
"""The learned policies; each one's shipped run at a scale is the registry's (:func:`mrta.replication.runs.run_of`)."""

COLOURS: dict[str, str] = {
    "random": "C0",
    "gch": "C1",
    "mininterfere": "C2",
    POLICY: "C3",
    "srpt": "C4",
    "cpath": "C5",
    "lookahead": "C6",
    SEARCH: "C7",
    EXTENDED: "C8",
    CLIENT: "C9",
    TEACHER: "dimgray",
    DEEP: "black",
    "dagger_stage": "darkgoldenrod",
    DAGGER: "teal",
}
"""One colour per method in every figure; any other method is drawn black."""


_RUN_LABELS = {r.method: r.label for r in runs.RUNS.values() if r.method and r.label}


def label(method: str) -> str:
    """``method``'s label (:data:`LABELS`, else its run's in the registry, else the key itself)."""
    return LABELS.get(method) or _RUN_LABELS.get(method, method)


def labels(methods: Iterable[str]) -> dict[str, str]:
    """The labels of ``methods``, by key (for a figure's legend)."""
    return {m: label(m) for m in methods}


def colour(method: str) -> str:
    return COLOURS.get(method, "black")


def by_size(scales: Iterable[str]) -> list[str]:
    """The scales, each once, smallest first."""
    return sorted(set(scales), key=parse_scale)
