"""The penalty of the penalized hindsight bound: an information relaxation with a penalty, after Brown, Smith and
Sun (Operations Research, 2010).

The plain hindsight bound (:func:`mrta.exact.solve.hindsight`) searches an episode with all its draws known. It
holds for every scheduler in that episode, but it is far below what a scheduler that cannot see the future
reaches: the search picks the tasks and the coalition sizes whose draws happen to be short. The penalty charges
it for that luck, by an amount whose mean is zero for every scheduler that cannot see the future.

**The penalty.** Task ``i``'s noise draws are ``uniforms[i, :]``, one per coalition slot
(:attr:`mrta.core.state.Static.uniforms`). The simulator reads them only when task ``i`` starts, for its own
robots' times, and they are independent of every other draw. Started with ``k`` robots, the task's parts take
``T_s = robot_time(mean[i, k - 1], uniforms[i, s])`` for ``s < k`` (:func:`mrta.core.laws.robot_time`). Let

* ``D = max_s T_s``, the last part's work, and ``W = sum_s T_s``, the robot-time worked;
* ``E[D]`` and ``E[W]`` their means over task ``i``'s draws alone, everything else as it is in the episode
  (the other draws, the hidden congestion factors): ``E[D] = integral of Q(v) k v^(k-1) dv`` over ``[0, 1]``,
  since the largest of ``k`` uniforms has density ``k v^(k-1)`` and the time law ``Q(v)`` rises with ``v``, and
  ``E[W] = k * integral of Q(v) dv``.

Starting task ``i`` with ``k`` robots is charged ``p[i, k - 1] = end * (E[D] - D) + work * (E[W] - W)``: more
where the draws are luckier than their mean, less (negative) where they are worse. Optionally only the first
``decisions`` decisions of an episode are charged, or (``alone``) only a task that is its group's only activity
as it starts: any rule decided by what a scheduler has seen keeps each charge's mean zero.

**Why the bound holds.** Take any scheduler ``pi`` that does not know the future. When it starts task ``i`` with
``k`` robots, what it has seen (the episode so far) is independent of ``uniforms[i]``, and so is its choice;
hence the charge's mean given what it has seen is zero, and so is the mean of the episode's sum of charges:
``E[C(pi)] = E[C(pi) + P(pi)]``. In each episode, ``C(pi) + P(pi)`` is at least the least ``C(a) + P(a)`` over
every action sequence ``a``, which the search bounds knowing the draws. So the mean over episodes of the
penalized search's bound is a lower bound on every such scheduler's expected sum of completions, for any
weights. It holds in expectation, not in each episode (the plain bound does): it is reported as a mean over
episodes with its 95% CI. With no noise every charge is zero and the bound is the plain one.

**What it is not.** The bound of Brown, Smith and Sun with a value function ``V`` charges at each decision
``V(next state) - E[V(next state)]``; it needs each next state resampled given the present, running parts
included. Here the information is revealed task by task and ``V`` is linear in each task's own times, with the
weights ``end`` and ``work``: a special case, whose means are exact integrals rather than inner samples.

**Why the search stays exact.** Every task starts once, with one size, so the penalties add one term per action.
A node's bound adds to the charges so far, for each unstarted task, its least charge ``b`` over the sizes, to a
bound on the completions; of two such bounds the higher. One is the plain node bound
(:func:`mrta.bounds.node.lower_bound`). The other gives each unstarted task the duration ``a - b``, with ``a`` the
least over the sizes of its last part's work plus its charge, and takes each group's longest path
(:func:`mrta.bounds.node.path_bound`). It holds because a group ends no earlier than any of its paths' first start
plus the path's work, so that the group's completion plus its tasks' charges is at least the path's first start
plus ``a`` on the path and ``b`` off it. The brute force checks the search with its penalties
(:mod:`mrta.exact.brute`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from mrta.bounds.node import lower_bound, path_bound
from mrta.core.events import robot_times
from mrta.core.laws import robot_time
from mrta.core.state import COUNT, EXECUTABLE, PARAM, RUNNING

QUADRATURE_TOLERANCE = 1e-10
"""Relative: the means ``E[D]`` and ``E[W]`` are integrated to this precision (SciPy's ``quad``), far inside the
bound's statistical error over episodes."""


@dataclass(frozen=True)
class PenaltyWeights:
    """The weights of the penalty (module docstring): what a unit of luck in a task's times is charged."""

    end: float = 1.0
    """Per unit of the task's last part's work below its mean (the task ends sooner: its successors, its group)."""
    work: float = 0.0
    """Per unit of robot-time worked below its mean (the robots are free sooner)."""
    decisions: int | None = None
    """Only the episode's first this many decisions are charged (``None``: every one). Any rule that a scheduler's
    history decides keeps every charge's mean zero; fewer charges leave the search's node bound closer to the
    plain one, so that more episodes are proven."""
    alone: bool = False
    """Charge a task only when it is its group's only activity as it starts (no other task of the group running
    or executable), where its luck moves the group's completion one for one; elsewhere the search could earn a
    negative charge for an unlucky task whose delay costs nothing."""

    def __post_init__(self) -> None:
        for name in ("end", "work"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"penalty weight {name} must be a finite number, got {value!r}")
        if self.decisions is not None and (isinstance(self.decisions, bool) or not isinstance(self.decisions, int)
                                           or self.decisions < 0):  # fmt: skip
            raise ValueError(f"penalty decisions must be a whole number, at least 0, got {self.decisions!r}")


def _means(mean: float, k: int, noise_std: float, fraction: float) -> tuple[float, float]:
    """``E[D]`` and ``E[W]`` of ``k`` robots whose times have the law of mean ``mean``."""
    from scipy.integrate import quad

    def law(v: float) -> float:
        return robot_time(mean, v, noise_std, fraction)

    last, _ = quad(lambda v: law(v) * k * v ** (k - 1), 0.0, 1.0, epsabs=0.0, epsrel=QUADRATURE_TOLERANCE, limit=200)
    one, _ = quad(law, 0.0, 1.0, epsabs=0.0, epsrel=QUADRATURE_TOLERANCE, limit=200)
    return last, k * one


def _episode_times(static) -> tuple[np.ndarray, np.ndarray]:
    """Each task's last part's work and robot-time at each size in the episode of ``static``, as the simulator
    times them (:func:`mrta.core.events.robot_times`); ``nan`` where the size has no usable time."""
    tasks, robots = static.mean.shape
    last, work = np.full((tasks, robots), np.nan), np.full((tasks, robots), np.nan)
    times = np.empty(robots)
    for task in range(tasks):
        for k in range(1, robots + 1):
            mean = float(static.mean[task, k - 1])
            if 0.0 < mean < math.inf:
                robot_times(static, task, k, mean, times)
                last[task, k - 1], work[task, k - 1] = max(times[:k].tolist()), sum(times[:k].tolist())
    return last, work


def penalty_table(static, weights: PenaltyWeights) -> np.ndarray:
    """``p[task, k - 1]``: the charge for starting ``task`` with ``k`` robots in the episode of ``static``
    (:class:`mrta.core.state.Static`), under ``weights``; zero where the size has no usable time, and everywhere
    without noise. Only the built-in noise law has these means (``ValueError`` for a model's own)."""
    if static.noisy.shape[0] > 0:
        raise ValueError("the penalized bound integrates the built-in noise law; this model has a noise law of its own")
    noise_std, fraction = float(static.params[PARAM.noise_std]), float(static.params[PARAM.min_time_fraction])
    tasks, robots = static.mean.shape
    table = np.zeros((tasks, robots))
    if noise_std == 0.0 or (weights.end == 0.0 and weights.work == 0.0):
        return table
    last, work = _episode_times(static)
    for task in range(tasks):
        for k in range(1, robots + 1):
            if last[task, k - 1] == last[task, k - 1]:  # a usable size (not nan)
                expected_last, expected_work = _means(float(static.mean[task, k - 1]), k, noise_std, fraction)
                luck_last, luck_work = expected_last - last[task, k - 1], expected_work - work[task, k - 1]
                table[task, k - 1] = weights.end * luck_last + weights.work * luck_work
    return table


@njit(cache=True)
def node_bound(s, static, tb, penalties) -> float:
    """A lower bound on the sum of completions of every episode continuing from ``s``, plus its charges still to
    come: the node bound (:func:`mrta.bounds.node.lower_bound`) and, with penalties, the longest paths with each
    unstarted task's least time plus charge (:func:`mrta.bounds.node.path_bound`), whichever is higher, and each
    unstarted task's least charge. ``penalties``: the per-action table, each task's least charge, the paths'
    durations (:func:`mrta.exact.penalty.path_durations`), whether any charge is not zero, how many decisions
    are charged (the first ones; each decision starts one task) and whether only tasks alone in their group. Where
    fewer decisions are left to charge than tasks to start, only the most negative least charges of that many
    tasks, and no path bound."""
    _, least, durations, charging, charged, _ = penalties
    bound = lower_bound(s, static, tb)
    left = charged - s.count[COUNT.decisions]
    if not charging or left <= 0:
        return bound
    unstarted = 0
    for u in range(s.task_state.size):
        if s.task_state[u] < RUNNING:
            unstarted += 1
    if left >= unstarted:
        bound = max(bound, path_bound(s, static, tb, durations))
        for u in range(s.task_state.size):
            if s.task_state[u] < RUNNING:
                bound += least[u]
        return bound
    worst = np.zeros(left)  # the ``left`` most negative least charges of the unstarted tasks, ascending
    for u in range(s.task_state.size):
        if s.task_state[u] < RUNNING and least[u] < worst[left - 1]:
            j = left - 1
            while j > 0 and worst[j - 1] > least[u]:
                worst[j] = worst[j - 1]
                j -= 1
            worst[j] = least[u]
    return bound + worst.sum()


@njit(cache=True)
def charge(s, static, table, charged: int, alone: bool, task: int, k: int) -> float:
    """What starting ``task`` with ``k`` robots in ``s`` is charged: ``table[task, k - 1]`` among the first
    ``charged`` decisions (and, if ``alone``, where the task is its group's only activity), else nothing. The
    objective's definition, which the search and the brute force share."""
    if s.count[COUNT.decisions] >= charged:
        return 0.0
    if alone:
        g = static.task_group[task]
        for u in range(static.group_offsets[g], static.group_offsets[g + 1]):
            if u != task and (s.task_state[u] == RUNNING or s.task_state[u] == EXECUTABLE):
                return 0.0
    return table[task, k - 1]


def schedule_charges(instance, model, seed, actions, weights: PenaltyWeights) -> float:
    """The sum of the charges of the schedule ``actions`` in episode ``seed`` under ``weights``."""
    from mrta.sim import Assign, MRTAEnv

    env = MRTAEnv(instance, model, record_schedule=False)
    env.reset(seed=seed)
    _, static = env.core_state()
    table, charged = penalty_table(static, weights), penalty_decisions(instance, weights)
    total = 0.0
    for task, k in actions:
        total += charge(env.core_state()[0], static, table, charged, weights.alone, int(task), int(k))
        env.step(Assign(int(task), int(k)))
    return total


def penalty_decisions(instance, weights: PenaltyWeights | None) -> int:
    """How many of the episode's first decisions are charged: every one (one per task) unless ``weights`` says
    fewer; none without weights."""
    if weights is None:
        return 0
    return instance.num_tasks if weights.decisions is None else min(weights.decisions, instance.num_tasks)


def path_durations(static, table: np.ndarray) -> np.ndarray:
    """Each task's ``a - b`` (module docstring): the least over the sizes of its last part's work plus its charge
    ``table[task, k - 1]``, less its least charge."""
    last, _ = _episode_times(static)
    durations = np.where(np.isnan(last), np.inf, last + table).min(axis=1)
    return durations - table.min(axis=1)


__all__ = ["PenaltyWeights", "QUADRATURE_TOLERANCE", "charge", "node_bound", "path_durations", "penalty_decisions",
           "penalty_table", "schedule_charges"]  # fmt: skip
