"""How closely a learned policy follows the search that taught it (ours): the teacher's regret of each decision.

The DAgger runs teach a policy the noise-free rollout search (:class:`~mrta.schedulers.rollout.NominalRollout`).
Here the policy plays its own greedy episodes without noise, and at every decision where the teacher has more than
one candidate the teacher scores them as it does when it labels a state (:meth:`~mrta.schedulers.rollout.Rollout.
scores`: the sum of the unfinished groups' completion times when the candidate is taken and ``srpt`` decides every
later step, on the exact copy of the state). The policy's own choice (the paper's ``(task, p)``, as the robots it
assigns) is scored the same way, by one more rollout if it is not among the candidates. Its *regret* is its cost
over the best candidate's, minus 1: 0 when the policy takes the teacher's choice or one as good.

What this measures is the imitation, not the policy's quality: a policy's later decisions are its own, not
``srpt``'s, so a decision the teacher scores worse may still fit the policy's own continuation, and regrets do not
add up to the difference in completion time.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from mrta.evaluate import Method, episode_seed, run_episode, scheduler_factory, scheduler_seed
from mrta.execution import ExecutionModel
from mrta.instance import Instance
from mrta.parallel import default_workers, parallel_map
from mrta.schedulers.base import Scheduler
from mrta.schedulers.rollout import NominalRollout
from mrta.sim import Assign, Observation, SetParallelism
from mrta.stats import mean_ci

CLOSE = 0.002
"""A regret at most this (0.2%) counts as close: the DAgger runs' label temperature, within which candidates share
the soft label."""
COSTLY = 0.01
"""A regret above this (1%) counts as costly."""


@dataclass(frozen=True)
class DecisionRegret:
    """One decision of a policy's episode, scored by the teacher."""

    method: str
    robots: int
    groups: int
    instance: int
    step: int
    candidates: int
    regret: float
    """The policy's choice's cost over the best candidate's, minus 1 (0: the teacher's choice or one as good)."""


class ScoredScheduler(Scheduler):
    """``scheduler`` itself in the episode of test instance ``index``, its every decision scored by ``teacher`` as it
    is taken (into :attr:`rows`)."""

    def __init__(self, method: str, scheduler: Scheduler, teacher: NominalRollout, index: int):
        self.method, self.scheduler, self.teacher, self.index = method, scheduler, teacher, index
        self.rows: list[DecisionRegret] = []
        self.step = 0

    def reset(self, instance: Instance, seed: int | tuple[int, ...] | None = None) -> None:
        self.scheduler.reset(instance, seed)
        self.teacher.reset(instance, seed)
        self.step = 0

    def act(self, obs: Observation) -> Assign:
        action = self.scheduler.act(obs)
        if isinstance(action, SetParallelism):
            action = Assign(action.task, obs.robots_for_limit(action.task, action.limit))
        teacher = self.teacher
        options, costs = teacher.scores(obs)
        if len(options) > 1:
            if action in options:
                cost = costs[options.index(action)]
            else:
                cost = teacher.trial(teacher.exact_copy(obs), action, ~obs.group_done)
            regret = max(0.0, float(cost / costs.min() - 1.0))  # max: a tie may round a hair below the best
            instance = obs.instance
            self.rows.append(DecisionRegret(self.method, instance.num_robots, instance.num_groups, self.index,
                                            self.step, len(options), regret))  # fmt: skip
        self.step += 1
        return action


def episode_regrets(
    method: str, scheduler: Scheduler, instance: Instance, index: int, model: ExecutionModel, teacher: NominalRollout
) -> list[DecisionRegret]:
    """Every scored decision of ``scheduler``'s episode on ``instance`` (test index ``index``): the harness's
    episode of that index and noise seed 0 (:func:`mrta.evaluate.run_episode`)."""
    scored = ScoredScheduler(method, scheduler, teacher, index)
    run_episode(instance, scored, model, episode_seed(0, index), scheduler_seed(0, index), record_schedule=False)
    return scored.rows


def _job(job: tuple[str, Method, list[tuple[int, Instance]], ExecutionModel]) -> list[DecisionRegret]:
    name, method, indexed, model = job
    scheduler, teacher = scheduler_factory(method)(), NominalRollout()
    return [row for index, instance in indexed for row in episode_regrets(name, scheduler, instance, index, model,
                                                                           teacher)]  # fmt: skip


def decision_regrets(
    methods: Mapping[str, Method],
    instances: Sequence[Instance],
    model: ExecutionModel | None = None,
    workers: int | None = None,
) -> list[DecisionRegret]:
    """The teacher's regret of every decision of each method's greedy episodes on ``instances`` (index ``i`` for
    instance ``i``, noise seed 0 as in :func:`mrta.evaluate.evaluate`) in ``model`` (default: the calibrated model
    without noise, where the teacher is exact)."""
    model = model if model is not None else ExecutionModel().nominal()
    if not model.is_nominal:
        raise ValueError("the teacher's regret is exact only without noise: give a model with noise_std=0 and "
                         "congestion_spread=0")  # fmt: skip
    if not methods or not instances:
        raise ValueError("decision_regrets: give at least one method and one instance")
    workers = workers or default_workers()
    indexed = list(enumerate(instances))
    jobs = [(name, method, [pair], model) for name, method in methods.items() for pair in indexed]
    return [row for batch in parallel_map(_job, jobs, workers) for row in batch]


_MEASURES = {
    "as_good": lambda x: np.mean(x == 0.0),
    "close": lambda x: np.mean(x <= CLOSE),
    "costly": lambda x: np.mean(x > COSTLY),
    "mean_regret_pct": lambda x: 100 * np.mean(x),
}
"""What :func:`regret_summary` reports of each episode's regrets."""


def regret_summary(rows: Sequence[DecisionRegret]) -> list[dict]:
    """Per scale and method: the decisions scored, and over episodes (mean ± 95% CI of each episode's value) the
    share of decisions as good as the teacher's choice, the share within :data:`CLOSE`, the share above
    :data:`COSTLY`, and the mean regret in %."""
    out = []
    keys = dict.fromkeys((r.robots, r.groups, r.method) for r in rows)
    for robots, groups, method in keys:
        sel = [r for r in rows if (r.robots, r.groups, r.method) == (robots, groups, method)]
        episodes = sorted({r.instance for r in sel})
        per_episode = [np.array([r.regret for r in sel if r.instance == i]) for i in episodes]
        row: dict = {"scale": f"{robots}x{groups}", "method": method, "episodes": len(episodes),
                     "decisions": len(sel)}  # fmt: skip
        for name, measure in _MEASURES.items():
            row[name], row[f"{name}_ci95"] = mean_ci([measure(x) for x in per_episode])
        out.append(row)
    return out
