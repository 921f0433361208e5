"""The classical rules and the rollout search as they were before the compiled core: numpy per decision, over
:class:`~mrta.reference.sim.ReferenceEnv` for the rollouts. Kept for the tests that check the compiled rules
against them and for ``make bench``'s speed-ups; the schedulers of :mod:`mrta.schedulers` document each rule.

A reference checks, it does not share: this module and :mod:`mrta.reference.sim` import only the instance, the
execution model, the observation and the scheduler interface (:mod:`mrta.schedulers.base`), never the live
schedulers or the core, so that a bug there cannot pass on both sides of an equality test
(``tests/test_package.py`` says so). Nothing in the library uses this package.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from mrta.execution import ExecutionModel
from mrta.instance import Instance
from mrta.observation import Assign, Observation
from mrta.reference.sim import DONE, RUNNING, ReferenceEnv
from mrta.schedulers.base import Scheduler


def longest_paths(instance: Instance, durations: np.ndarray) -> np.ndarray:
    """For every task, the longest sum of ``durations`` along a path from it to a sink (itself included)."""
    out = np.array(durations, dtype=np.float64)
    for offset, group in zip(instance.group_offsets[:-1], instance.groups, strict=True):
        for t in reversed(group.topological_order):
            if group.successors[t]:
                out[offset + t] += max(out[offset + s] for s in group.successors[t])
    return out


@dataclass(frozen=True, eq=False)
class NominalTables:
    """Per-task nominal times of one instance under one model, indexed by global task id."""

    times: np.ndarray
    """``(num_tasks, num_robots)``: ``times[t, k - 1] = delta(d_t, k)``."""
    solo: np.ndarray
    """``delta(d_t, 1)``: the time of one robot alone, which is also its robot-time (work)."""
    tail: np.ndarray
    """Longest path of ``solo`` times from the task to a sink of its group, the task included
    (the upward rank of list scheduling)."""

    @classmethod
    def of(cls, instance: Instance, model: ExecutionModel) -> NominalTables:
        ks = np.arange(1, instance.num_robots + 1)
        times = np.array([[model.nominal_time(d, int(k)) for k in ks] for d in instance.workloads])
        solo = times[:, 0].copy()
        return cls(times=times, solo=solo, tail=longest_paths(instance, solo))

    @property
    def num_robots(self) -> int:
        return self.times.shape[1]


def remaining_work(obs: Observation, tables: NominalTables) -> np.ndarray:
    """Robot-time still ahead per task at one robot's pace: a running task's share of its workload still
    ahead (the paper's ``w1``) times ``delta(d, 1) / d``."""
    return obs.remaining_workload * (tables.solo / obs.instance.workloads)


def group_remaining_work(obs: Observation, tables: NominalTables) -> np.ndarray:
    """:func:`remaining_work` summed per group (the key of shortest-remaining-work-first)."""
    inst = obs.instance
    return np.bincount(inst.task_group, weights=remaining_work(obs, tables), minlength=inst.num_groups)


def group_critical_path(obs: Observation, tables: NominalTables) -> np.ndarray:
    """Per group, its remaining critical path: the longest tail among its unstarted tasks, and the nominal
    time still ahead of its running ones plus their successors' tails."""
    inst = obs.instance
    state = obs.task_state
    ahead = np.fmax(obs.task_expected_end - obs.time, 0.0)  # read for running tasks only (NaN before a start)
    successors_tail = tables.tail - tables.solo  # the longest tail among a task's successors
    path = np.where(state == RUNNING, ahead + successors_tail, tables.tail)
    path[state == DONE] = 0.0
    return np.maximum.reduceat(path, inst.group_offsets[:-1])  # every group has a task; every path is >= 0


def coalition_sizes(ordered: np.ndarray, free: int, tables: NominalTables, min_marginal_speedup: float) -> np.ndarray:
    """Robots for each task of ``ordered`` (priority order) when ``free`` robots are shared among them."""
    count = len(ordered)
    k = np.ones(count, dtype=np.int64)
    spare = free - count
    if spare <= 0:
        return k
    solo = tables.solo[ordered]
    times = tables.times[ordered]
    cap = tables.num_robots
    for _ in range(spare):
        grow = np.minimum(k, cap - 1)  # index of delta(d, k + 1)
        gain = solo / times[np.arange(count), grow] - solo / times[np.arange(count), k - 1]
        gain = np.round(gain, 9)  # equal speed-ups (same k, any workload) must tie exactly despite rounding
        gain[k >= cap] = -np.inf
        best = int(np.argmax(gain))  # the first in priority order among equal gains
        if gain[best] < min_marginal_speedup:
            break
        k[best] += 1
    return k


class PriorityListScheduler(Scheduler):
    """List scheduling by :meth:`group_key` (smaller first), then longest tail, then lower id; the spare robots
    shared by :func:`coalition_sizes`."""

    name = "priority"

    def __init__(self, min_marginal_speedup: float = 0.5, locality_weight: float = 5.0):
        if not 0.0 < min_marginal_speedup <= 1.0:
            raise ValueError("min_marginal_speedup must lie in (0, 1]")
        if locality_weight < 0:
            raise ValueError("locality_weight must be non-negative")
        self.min_marginal_speedup = min_marginal_speedup
        self.locality_weight = locality_weight
        self._tables: NominalTables | None = None
        self._for: tuple | None = None

    def reset(self, instance: Instance, seed: int | None = None) -> None:
        self._tables, self._for = None, None

    def tables(self, obs: Observation) -> NominalTables:
        """The nominal tables of the observation's instance and duration law, computed once per episode."""
        key = (obs.instance, obs.model.duration)
        if self._for is None or self._for[0] is not key[0] or self._for[1] is not key[1]:
            self._tables, self._for = NominalTables.of(obs.instance, obs.model), key
        return self._tables

    def group_key(self, obs: Observation, tables: NominalTables) -> np.ndarray:
        raise NotImplementedError

    def priority_order(self, obs: Observation) -> np.ndarray:
        return self.ordered_with_tables(obs, self.tables(obs))

    def ordered_with_tables(self, obs: Observation, tables: NominalTables) -> np.ndarray:
        tasks = obs.executable
        groups = obs.instance.task_group[tasks]
        here = np.zeros(obs.instance.num_groups + 1, dtype=bool)  # the last slot stands for the depot (-1)
        here[obs.free_robot_location] = True
        away = ~here[groups]
        score = self.group_key(obs, tables)[groups] + self.locality_weight * obs.model.transfer_time * away
        return tasks[np.lexsort((tasks, -tables.tail[tasks], score))]

    def act(self, obs: Observation) -> Assign:
        ordered = self.priority_order(obs)
        return Assign(int(ordered[0]), int(self.sizes(obs, ordered)[0]))

    def sizes(self, obs: Observation, ordered: np.ndarray) -> np.ndarray:
        return coalition_sizes(ordered, obs.num_free, self.tables(obs), self.min_marginal_speedup)


class ShortestRemainingWork(PriorityListScheduler):
    name = "srpt"

    def group_key(self, obs: Observation, tables: NominalTables) -> np.ndarray:
        return group_remaining_work(obs, tables)


class ShortestCriticalPath(PriorityListScheduler):
    name = "cpath"

    def group_key(self, obs: Observation, tables: NominalTables) -> np.ndarray:
        return group_critical_path(obs, tables)


class GreedyConstructive(Scheduler):
    """GCH (Bischoff et al.): all free robots to the task that raises the sum of group completions least."""

    name = "gch"

    def act(self, obs: Observation) -> Assign:
        inst, model = obs.instance, obs.model
        tasks = obs.executable
        free = obs.num_free
        groups = inst.task_group[tasks]
        # The longest trip of the free robots to each candidate's group.
        far = model.transfer_times(obs.free_robot_location[None, :], groups[:, None]).max(axis=1)
        expected_end = obs.time + far + model.nominal_time(inst.workloads[tasks], free)
        assigned_end = np.nan_to_num(obs.task_expected_end, nan=0.0)
        partial_completion = np.maximum.reduceat(assigned_end, inst.group_offsets[:-1])[groups]
        increase = np.maximum(0.0, expected_end - partial_completion)
        best = np.lexsort((tasks, expected_end, increase))[0]
        return Assign(int(tasks[best]), free)


class MinInterfere(Scheduler):
    """MinInterfere (Zhang and Parker): free robots spread evenly over the executable tasks, largest first."""

    name = "mininterfere"

    def act(self, obs: Observation) -> Assign:
        tasks = obs.executable
        task = int(tasks[int(obs.instance.workloads[tasks].argmax())])
        return Assign(task, -(-obs.num_free // len(tasks)))


class RandomScheduler(Scheduler):
    """Random: all free robots to a uniformly random executable task."""

    name = "random"

    def __init__(self) -> None:
        self._rng = np.random.default_rng(0)

    def reset(self, instance: Instance, seed: int | None = None) -> None:
        self._rng = np.random.default_rng(seed)

    def act(self, obs: Observation) -> Assign:
        executable = obs.executable
        return Assign(int(executable[self._rng.integers(len(executable))]), obs.num_free)


class Rollout(Scheduler):
    """The rollout search: srpt's first ``tasks`` tasks, each at srpt's size then up to ``sizes`` robots fewer or
    more (breadth first), within ``budget`` rollouts; each scored by srpt rolled out on a copy of the state (one
    nominal copy without noise, else ``samples`` sampled copies with common seeds), the lowest taken."""

    name = "rollout"

    def __init__(self, tasks: int = 32, sizes: int = 3, samples: int | None = None, budget: int = 64):
        self.tasks, self.sizes, self.samples, self.budget = tasks, sizes, samples, budget
        self.rule = ShortestRemainingWork()
        self.pilot = ShortestRemainingWork()
        self._rng = np.random.default_rng(0)

    def reset(self, instance: Instance, seed: int | None = None) -> None:
        self.rule.reset(instance, seed)
        self.pilot.reset(instance, seed)
        self._rng = np.random.default_rng(seed)

    def _samples(self, obs: Observation) -> int:
        if self.samples is not None:
            return self.samples
        return 0 if obs.model.noise_std == 0.0 and obs.model.congestion_spread == 0.0 else 16

    def candidates(self, obs: Observation) -> list[Assign]:
        ordered = self.rule.priority_order(obs)
        k = self.rule.sizes(obs, ordered)
        first = list(zip(ordered[: self.tasks].tolist(), k.tolist(), strict=False))
        options = [
            Assign(task, size + d)
            for distance in range(self.sizes + 1)
            for task, size in first
            for d in ((0,) if distance == 0 else (-distance, distance))
            if 1 <= size + d <= obs.num_free
        ]
        return options[: max(1, self.budget // max(1, self._samples(obs)))]

    def act(self, obs: Observation) -> Assign:
        options, costs = self.scores(obs)
        return options[int(np.argmin(costs))]  # the first of equal costs: srpt's own

    def scores(self, obs: Observation) -> tuple[list[Assign], np.ndarray]:
        """The candidates and each one's estimated sum of the unfinished groups' completions (one candidate: 0)."""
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
                self.trials(ReferenceEnv.from_observation(obs, rng=np.random.default_rng(s)), options, unfinished)
                for s in seeds
            ]
            costs = [np.mean([per_sample[i] for per_sample in sampled]) for i in range(len(options))]
        return options, np.asarray(costs, dtype=float)

    def exact_copy(self, obs: Observation) -> ReferenceEnv:
        """The copy one rollout per candidate runs on: the nominal copy, exact without noise."""
        return ReferenceEnv.from_observation(obs, obs.model.nominal())

    def trials(self, env: ReferenceEnv, actions: list[Assign], unfinished: np.ndarray) -> list[float]:
        """For each action, the sum of the completion times of the ``unfinished`` groups when it is taken in a copy
        of ``env`` and srpt decides every later step."""
        costs = []
        for action in actions:
            trial = copy.deepcopy(env)  # a fresh copy of the state, its random draws included
            state, _, done, _, _ = trial.step(action)
            while not done:
                state, _, done, _, _ = trial.step(self.pilot.act(state))
            costs.append(float(trial.group_completion[unfinished].sum()))
        return costs


class NominalRollout(Rollout):
    name = "rollout_nominal"

    def __init__(self, tasks: int = 32, sizes: int = 3, budget: int = 64):
        super().__init__(tasks=tasks, sizes=sizes, samples=0, budget=budget)


class Lookahead(Rollout):
    """srpt's first ``candidates`` tasks at srpt's sizes, each tried by rolling srpt out on the nominal copy; with
    as many free robots as executable tasks, srpt's own choice."""

    name = "lookahead"

    def __init__(self, candidates: int = 3):
        super().__init__(samples=0)
        self.candidates_count = candidates

    def act(self, obs: Observation) -> Assign:
        ordered = self.rule.priority_order(obs)
        k = self.rule.sizes(obs, ordered)
        if obs.num_free >= len(ordered) or self.candidates_count == 1:
            return Assign(int(ordered[0]), int(k[0]))
        options = [Assign(int(t), int(n)) for t, n in zip(ordered[: self.candidates_count], k, strict=False)]
        costs = self.trials(self.exact_copy(obs), options, ~obs.group_done)
        return options[int(np.argmin(costs))]
