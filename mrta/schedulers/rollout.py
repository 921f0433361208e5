"""A rollout search over tasks and coalition sizes, noise-aware (our addition to the paper).

At each decision the candidates are the base rule's (:class:`~mrta.schedulers.priority.ShortestRemainingWork`)
first ``tasks`` tasks (by default every executable task of the paper's scales), each with the rule's coalition
size and up to ``sizes`` robots fewer or more, in that order: every task at the rule's size first. Each
candidate is scored by rolling the rule out to the end of the episode from a copy of the state
(:meth:`~mrta.sim.MRTAEnv.from_observation`), and the candidate with the lowest sum of completion times of the
unfinished groups is taken (ties to the rule's own choice, which is always a candidate).

* ``samples=0`` (the default when the model has no noise): one rollout per candidate on the nominal copy,
  which is exact without noise: the rule's own schedule is among the scores, so the search is never worse
  than the rule (the cost-improvement property of rollout).
* ``samples=n``: Monte Carlo rollouts on ``n`` sampled copies per candidate, the running parts' remaining times
  and every later duration drawn from the model's noise law (never the episode's own draws); the same ``n``
  sample seeds serve every candidate of a decision (common random numbers), and the seeds come from the
  scheduler's own stream (``reset(instance, seed)``).

``budget`` caps the rollouts of one decision: the candidates are then the first ``budget // max(1, samples)`` of
that order (the rule's own choice first). With noise and no ``samples`` given, 16 samples: with the default budget,
4 candidates (the more candidates, the more the lowest of their noisy estimates is luck: the samples study in
``results/`` measures it). A decision costs up to ``budget`` simulated episode remainders, in compiled code
(:mod:`mrta.core.rollout`); the harness measures it.
"""

from __future__ import annotations

import numpy as np

from mrta.instance import Instance
from mrta.schedulers.base import Scheduler
from mrta.schedulers.priority import ShortestRemainingWork
from mrta.sim import Assign, MRTAEnv, Observation


class Rollout(Scheduler):
    """Rollout search: the SRPT rule's first tasks x coalition sizes, each scored by rollouts of the rule."""

    name = "rollout"
    rule_class = ShortestRemainingWork
    """The base rule: it proposes the candidates and completes each rollout."""
    env_class = MRTAEnv
    """What a copy of the state is (:meth:`~mrta.sim.MRTAEnv.from_observation`)."""

    def __init__(self, tasks: int = 32, sizes: int = 3, samples: int | None = None, budget: int = 64):
        for what, value, least in (("tasks", tasks, 1), ("sizes", sizes, 0), ("budget", budget, 1)):
            if isinstance(value, bool) or not isinstance(value, int) or value < least:
                raise ValueError(f"{what} must be an integer of at least {least}, got {value!r}")
        if samples is not None and (isinstance(samples, bool) or not isinstance(samples, int) or samples < 0):
            raise ValueError(f"samples must be a non-negative integer or None, got {samples!r}")
        self.tasks, self.sizes, self.samples, self.budget = tasks, sizes, samples, budget
        self.rule = self.rule_class()
        self.pilot = self.rule_class()
        self._rng = np.random.default_rng(0)
        self._nominal = None

    def reset(self, instance: Instance, seed: int | None = None) -> None:
        self.rule.reset(instance, seed)
        self.pilot.reset(instance, seed)
        self._rng = np.random.default_rng(seed)
        self._nominal = None

    def candidates(self, obs: Observation) -> list[Assign]:
        """The rule's own choice first, then its other first tasks and coalition sizes, within the budget."""
        ordered = self.rule.priority_order(obs)
        k = self.rule.sizes(obs, ordered)
        first = list(zip(ordered[: self.tasks].tolist(), k.tolist(), strict=False))
        # Breadth first: every task with the rule's size, then one robot fewer or more, and so on, so that a small
        # budget still spreads over the tasks.
        options = [
            Assign(task, size + d)
            for distance in range(self.sizes + 1)
            for task, size in first
            for d in ((0,) if distance == 0 else (-distance, distance))
            if 1 <= size + d <= obs.num_free
        ]
        return options[: max(1, self.budget // max(1, self._samples(obs)))]

    def _samples(self, obs: Observation) -> int:
        if self.samples is not None:
            return self.samples
        return 0 if obs.model.is_nominal else 16

    def act(self, obs: Observation) -> Assign:
        options, costs = self.scores(obs)
        return options[int(np.argmin(costs))]  # argmin keeps the first of equal costs: the rule's own

    def scores(self, obs: Observation) -> tuple[list[Assign], np.ndarray]:
        """The candidates and each one's estimated sum of the unfinished groups' completion times (lower is
        better; a single candidate is not rolled out and scores 0): what :meth:`act` takes the lowest of, and what
        a learner imitating the search may weigh its choices by."""
        options = self.candidates(obs)
        if len(options) == 1:
            return options, np.zeros(1)
        unfinished = ~obs.group_done
        samples = self._samples(obs)
        if samples == 0:
            costs = self.trials(self.exact_copy(obs), options, unfinished)
        else:
            seeds = self._rng.integers(2**63 - 1, size=samples)  # one set per decision: common random numbers
            sampled = [
                self.trials(self.env_class.from_observation(obs, rng=np.random.default_rng(s)), options, unfinished)
                for s in seeds
            ]
            costs = [np.mean([per_sample[i] for per_sample in sampled]) for i in range(len(options))]
        return options, np.asarray(costs, dtype=float)

    def exact_copy(self, obs: Observation) -> MRTAEnv:
        """The state's copy that one rollout per candidate (``samples=0``) runs on: the nominal copy, exact
        without noise."""
        return self.env_class.from_observation(obs, self._nominal_model(obs))

    def _nominal_model(self, obs: Observation):
        if self._nominal is None or self._nominal[0] is not obs.model:
            self._nominal = (obs.model, obs.model.nominal())
        return self._nominal[1]

    def trials(self, env: MRTAEnv, actions: list[Assign], unfinished: np.ndarray) -> list[float]:
        """For each action, the sum of the completion times of the ``unfinished`` groups when it is taken in
        ``env`` (a copy of the state) and the rule decides every later step, in compiled code."""
        pilot = self.pilot.compiled_rule()
        completions = env.rollouts(actions, pilot.rule, pilot.params)
        return [float(row[unfinished].sum()) for row in completions]

    def trial(self, env: MRTAEnv, action: Assign, unfinished: np.ndarray) -> float:
        """:meth:`trials` of one action."""
        return self.trials(env, [action], unfinished)[0]


class NominalRollout(Rollout):
    """Rollout search on the nominal copy whatever the model's noise: the noise-free search, a teacher for DAgger.

    The same search as :class:`Rollout` with ``samples=0``: every candidate is scored by one rollout of the rule
    on the state's nominal copy, exact when the model has no noise. Under noise it plans as if the rest of the
    episode went as expected (cheaper than Monte Carlo and, on noisy states, the label a learned policy is
    trained to imitate, :attr:`~mrta.training.config.TrainConfig.imitation_states`)."""

    name = "rollout_nominal"

    def __init__(self, tasks: int = 32, sizes: int = 3, budget: int = 64):
        super().__init__(tasks=tasks, sizes=sizes, samples=0, budget=budget)


class MonteCarloRollout(Rollout):
    """Monte Carlo rollout search: the SRPT rule's first 8 candidates, each scored by 64 sampled rollouts of the rule.

    :class:`Rollout` with ``samples=64`` and ``budget=512`` whatever the model: on the calibrated model the best of
    the sample study's settings at tens of milliseconds per decision (``results/search_samples.md``), the teacher
    of DAgger on noisy states. Without noise its 64 samples are 64 equal rollouts: use :class:`Rollout` there."""

    name = "rollout_mc"

    def __init__(self, tasks: int = 32, sizes: int = 3, samples: int = 64, budget: int = 512):
        super().__init__(tasks=tasks, sizes=sizes, samples=samples, budget=budget)


class DeepRollout(Rollout):
    """Rollout search two decisions deep: the best few candidates scored again by every continuation of their next
    decision, each rolled out by the rule, on the nominal copy.

    A first pass scores every candidate as :class:`NominalRollout` does. Then each of the ``deep`` candidates with
    the lowest scores is taken on a copy of the state, the copy runs to its next decision, and each of that
    decision's candidates is rolled out by the rule; the candidate's score becomes the lowest of these, or stays
    its first-pass score if lower (the rule's own next choice is among them, so without noise a score can only
    fall). Without noise it is exact, so the search is never worse than :class:`NominalRollout`'s choice's rollout;
    under noise it plans as if the rest of the episode went as expected. A decision costs up to
    ``(deep + 1) x budget`` rollouts."""

    name = "rollout_deep"

    def __init__(self, tasks: int = 32, sizes: int = 3, budget: int = 64, deep: int = 4):
        super().__init__(tasks=tasks, sizes=sizes, samples=0, budget=budget)
        if isinstance(deep, bool) or not isinstance(deep, int) or deep < 1:
            raise ValueError(f"deep must be an integer of at least 1, got {deep!r}")
        self.deep = deep

    def scores(self, obs: Observation) -> tuple[list[Assign], np.ndarray]:
        options, costs = super().scores(obs)
        if len(options) == 1:
            return options, costs
        unfinished = ~obs.group_done
        costs = costs.copy()
        for i in np.argsort(costs, kind="stable")[: self.deep].tolist():
            copy = self.exact_copy(obs)
            following, _, done, _, _ = copy.step(options[i])
            if not done:
                costs[i] = min(costs[i], min(self.trials(copy, self.candidates(following), unfinished)))
        return options, costs
