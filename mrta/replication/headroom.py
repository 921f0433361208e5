"""How much room there is over ``srpt`` under noise (ours): the rollout search given the episode's own future.

A clairvoyant rollout is not a scheduler: at each decision it forks the *real* environment, with its hidden
congestion factors and every noise draw of the rest of the episode (:class:`~mrta.sim.MRTAEnv` draws them all at
reset), scores the search's candidates (:meth:`~mrta.schedulers.rollout.Rollout.candidates`, every executable task
x coalition sizes around ``srpt``'s) by rolling ``srpt`` out on each fork, and takes the best. Its rollouts are
exact, so it is never worse than ``srpt`` on any episode, and the gain it finds is what one step of search over
``srpt`` can take when nothing about the future is uncertain. It bounds nothing (a policy may look further than
one step), but it tells whether a margin over ``srpt`` under noise is within reach of one-step search at all: a
legal scheduler knows less.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Sequence

import numpy as np

from mrta.evaluate import EpisodeRecord
from mrta.execution import ExecutionModel
from mrta.instance import Instance
from mrta.parallel import default_workers, parallel_map
from mrta.schedulers.rollout import Rollout
from mrta.sim import MRTAEnv

CLAIRVOYANT = "rollout_clairvoyant"
"""The method label of the clairvoyant rollout's episode rows."""


def fork(env: MRTAEnv) -> MRTAEnv:
    """An independent copy of ``env`` mid-episode, its future draws included (the instance and model, which no
    step changes, are shared)."""
    shared = {id(env.instance): env.instance, id(env.model): env.model}
    forked = copy.deepcopy(env, memo=shared)
    forked.record_schedule = False
    return forked


def clairvoyant_episode(instance: Instance, model: ExecutionModel, seed, search: Rollout | None = None):
    """One episode decided by the clairvoyant rollout, with the harness's seeding (``seed`` as ``run_episode``
    takes it): its result and the wall time of each decision in seconds."""
    search = search if search is not None else Rollout(samples=0)
    env = MRTAEnv(instance, model, record_schedule=False)
    search.reset(instance, seed)
    obs, _ = env.reset(seed=seed)
    times, done = [], False
    while not done:
        started = time.perf_counter()
        options = search.candidates(obs)
        if len(options) == 1:
            action = options[0]
        else:
            unfinished = ~obs.group_done
            costs = [search.trial(fork(env), a, unfinished) for a in options]
            action = options[int(np.argmin(costs))]  # the first of equal costs: srpt's own choice
        times.append(time.perf_counter() - started)
        obs, _, done, _, _ = env.step(action)
    return env.result(), np.array(times)


def _episodes(job: tuple) -> list[EpisodeRecord]:
    indexed, seeds, model = job
    rows = []
    for index, instance in indexed:
        for seed in seeds:
            result, times = clairvoyant_episode(instance, model, (seed, index))  # the harness's noise seed
            rows.append(EpisodeRecord(CLAIRVOYANT, instance.num_robots, instance.num_groups, index, seed,
                                      result.average_completion, result.makespan, result.decisions,
                                      float(times.mean() * 1e3)))  # fmt: skip
    return rows


def evaluate_clairvoyant(
    instances: Sequence[Instance],
    model: ExecutionModel | None = None,
    seeds: Sequence[int] = (0,),
    workers: int | None = None,
) -> list[EpisodeRecord]:
    """The clairvoyant rollout's episode rows on ``instances``, on the same episodes (instances, indices and noise
    seeds) as :func:`mrta.evaluate.evaluate` runs, so they pair with its rows."""
    model = model if model is not None else ExecutionModel()
    indexed = list(enumerate(instances))
    workers = workers or default_workers()
    chunks = max(1, min(len(indexed), 4 * workers))
    jobs = [(indexed[c::chunks], tuple(seeds), model) for c in range(chunks)]
    rows = [row for batch in parallel_map(_episodes, jobs, workers) for row in batch]
    return sorted(rows, key=lambda r: (r.instance, r.seed))
