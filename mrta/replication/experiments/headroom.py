"""How much room there is over ``srpt`` under noise (ours): the rollout search given the episode's own future.

A clairvoyant rollout (:class:`~mrta.schedulers.clairvoyant.ClairvoyantRollout`) is not a scheduler but an
:class:`~mrta.schedulers.base.Oracle`, which the harness hands
the episode's environment: at each decision it forks the *real* environment, with its hidden
congestion factors and every noise draw of the rest of the episode (:class:`~mrta.sim.MRTAEnv` draws them all at
reset), scores the search's candidates (:meth:`~mrta.schedulers.rollout.Rollout.candidates`, every executable task
x coalition sizes around ``srpt``'s) by rolling ``srpt`` out on each fork, and takes the best. Its rollouts are
exact, so it is never worse than ``srpt`` on any episode, and the gain it finds is what one step of search over
``srpt`` can take when nothing about the future is uncertain. It bounds nothing (a policy may look further than
one step), but it tells whether a margin over ``srpt`` under noise is within reach of one-step search at all: a
legal scheduler knows less.
"""

from __future__ import annotations

from collections.abc import Sequence

from mrta.evaluate import EpisodeRecord, evaluate
from mrta.execution import ExecutionModel
from mrta.instance import Instance
from mrta.replication.methods import CLAIRVOYANT
from mrta.schedulers.clairvoyant import ClairvoyantRollout


def evaluate_clairvoyant(
    instances: Sequence[Instance],
    model: ExecutionModel | None = None,
    seeds: Sequence[int] = (0,),
    workers: int | None = None,
) -> list[EpisodeRecord]:
    """The clairvoyant rollout's episode rows on ``instances``: :func:`mrta.evaluate.evaluate`'s episodes
    (instances, indices and noise seeds), so they pair with its other rows."""
    return evaluate({CLAIRVOYANT: ClairvoyantRollout}, instances, model, seeds, workers)
