"""The event-driven simulator of the paper's MDP, with a Gymnasium-style interface.

Time advances from event to event; an event is one robot finishing its part of a
task. At each timestamp every event that shares it is applied first; then, while
a robot is free and a task is executable, the scheduler is asked for an action
(a *decision epoch*; several decisions may share one time).

A task is executable when all its predecessors are complete and it has not been
assigned. It is assigned once, to a coalition fixed at assignment: each robot
travels (0 within its current group, ``transfer_time`` from another group,
``depot_transfer_time`` from the depot), then works for its own noisy time. The
task completes when the last robot of its coalition finishes. Robots are
released per ``ExecutionModel.release``.

Two action levels: :class:`Assign` ``(task, k robots)`` and the paper's
:class:`SetParallelism` ``(task, p)``, where ``p`` caps the robots busy in the
task's group: it assigns ``min(free, p - busy_in_group)`` robots. Robots already at
the task's group are taken first, then the rest by transfer time, ties by id.

Reward (paper eq. 1): after each decision, ``-(integral of the number of
unfinished groups)`` over the simulated time until the next decision (or the end),
so the undiscounted return is minus the sum of the groups' completion times.

The rules themselves are compiled and written once, in :mod:`mrta.core` (the state as flat arrays, the
events, the classical rules, rollouts); :class:`MRTAEnv` is their Python interface: it checks actions, builds
observations and keeps the schedule log. :mod:`mrta.reference.sim` keeps the pure-Python simulator this one
replaced, against which the tests check every schedule.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mrta.core import build, events, rollout, rules
from mrta.core.events import CLOCK_RESOLUTION  # noqa: F401 (re-exported)
from mrta.core.state import (
    CLOCK,
    COUNT,
    DONE,  # noqa: F401 (re-exported: the task states)
    EXECUTABLE,  # noqa: F401
    LOG_FULL,
    OK,
    RUNNING,  # noqa: F401
    WAITING,  # noqa: F401
    State,
    with_log_capacity,
)
from mrta.core.tables import nominal_tables
from mrta.execution import ExecutionModel
from mrta.instance import Instance
from mrta.observation import (  # noqa: F401 (re-exported: what a scheduler sees and does)
    Action,
    Assign,
    EpisodeResult,
    Observation,
    SchedulePart,
    SetParallelism,
    check_action,
    checked_model,
    resolve_action,
)


def _check_rule(rule: int, rng: np.random.Generator | None) -> None:
    if rule not in (rules.RANDOM, rules.GCH, rules.MININTERFERE, rules.SRPT, rules.CPATH):
        raise ValueError(f"unknown compiled rule {rule!r}")
    if rule == rules.RANDOM and not isinstance(rng, np.random.Generator):
        raise ValueError("the random rule draws its choices from a numpy Generator: give rng")


class MRTAEnv:
    """The simulator as an environment: ``reset(seed) -> (obs, info)``, ``step(a) -> (obs, r, term, trunc, info)``.

    Every random draw of an episode (hidden congestion factors, then one uniform per
    task and coalition slot for the execution noise) comes from a generator seeded
    at :meth:`reset`, before any action: the same seed gives every scheduler the
    same draws (common random numbers).
    """

    def __init__(self, instance: Instance, model: ExecutionModel | None = None, record_schedule: bool = True):
        self.model = checked_model(instance, model)
        self.instance = instance
        self.record_schedule = record_schedule
        self._state: State | None = None

    # ----------------------------------------------------------------- episode
    def reset(self, seed: int | None = None) -> tuple[Observation, dict[str, Any]]:
        inst = self.instance
        rng = np.random.default_rng(seed)
        self._congestion = self.model.sample_congestion(rng, inst.num_tasks)
        self._uniforms = rng.random((inst.num_tasks, inst.num_robots))
        self._static = build.static(inst, self.model, self._congestion, self._uniforms)
        capacity = inst.num_tasks * min(inst.num_robots, 4) if self.record_schedule else 0
        self._state = build.initial_state(inst, capacity)
        self._schedule: list[SchedulePart] = []
        return self._observation(), {"time": self.time}

    def step(self, action: Action) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        self._require_reset("step()")
        check_action(action)
        if self.done:
            raise RuntimeError("the episode is over; call reset()")
        task, k = self._resolve(action)
        self._take(task, k)
        state = self._state
        reward = -float(state.clock[CLOCK.cost])
        state.clock[CLOCK.cost] = 0.0
        info: dict[str, Any] = {"time": self.time}
        done = self.done
        if done:
            info["average_completion"] = float(state.group_completion.mean())
            info["makespan"] = float(state.group_completion.max())
        return self._observation(), reward, done, False, info

    def _take(self, task: int, k: int) -> None:
        """One checked step of the core, the log grown first where it must hold ``k`` more parts."""
        state = self._state
        capacity = len(state.log_robot)
        if self.record_schedule and state.count[COUNT.log_length] + k > capacity:
            self._state = state = with_log_capacity(state, max(2 * capacity, int(state.count[COUNT.log_length]) + k))
        status = events.step(state, self._static, task, k)
        if status != OK:
            build.raise_step_error(status, self.instance, self.model, self._congestion, self._uniforms, task, k)

    def run(self, rule: int, rule_params: np.ndarray, rng: np.random.Generator | None = None) -> None:
        """Let compiled rule ``rule`` (:mod:`mrta.core.rules`) decide every step to the end of the episode: the
        schedule, completion times and decisions of the rule's Python scheduler stepping this environment
        (``rng``: the generator of a random rule's choices)."""
        self._require_reset("run()")
        _check_rule(rule, rng)
        tables = nominal_tables(self.instance, self.model.duration)
        while not self.done:
            status, task, k = rollout.run_rule(self._state, self._static, tables, rule, rule_params, rng)
            if status == LOG_FULL:
                self._take(task, k)  # grows the log, then takes the step the rule chose
            elif status != OK:
                build.raise_step_error(status, self.instance, self.model, self._congestion, self._uniforms, task, k)
        self._state.clock[CLOCK.cost] = 0.0

    def rollouts(self, actions: list[Assign], rule: int, rule_params: np.ndarray,
                 rng: np.random.Generator | None = None) -> np.ndarray:  # fmt: skip
        """For each action, the group completion times when a copy of this environment takes it and compiled rule
        ``rule`` decides every later step, shape ``(actions, groups)`` (``nan`` for groups finished before now).
        This environment does not change."""
        self._require_reset("rollouts()")
        _check_rule(rule, rng)
        tasks = np.array([a.task for a in actions], dtype=np.int64)
        robots = np.array([a.robots for a in actions], dtype=np.int64)
        tables = nominal_tables(self.instance, self.model.duration)
        status, out = rollout.score_candidates(self._state, self._static, tables, tasks, robots, rule, rule_params,
                                               rng)  # fmt: skip
        if status != OK:  # play the failing candidate step by step, which raises its error
            for action in actions:
                twin = self.copy()
                twin.step(action)
                twin.run(rule, rule_params, rng)
        return out

    def _require_reset(self, what: str) -> None:
        if self._state is None:
            raise RuntimeError(f"call reset() before {what}")

    @property
    def time(self) -> float:
        """The simulated time."""
        self._require_reset("time")
        return float(self._state.clock[CLOCK.time])

    @property
    def decisions(self) -> int:
        """Decisions taken in this episode (in a copy: since the copy was made)."""
        self._require_reset("decisions")
        return int(self._state.count[COUNT.decisions])

    @property
    def done(self) -> bool:
        self._require_reset("done")
        return bool(self._state.count[COUNT.unfinished] == 0)

    @property
    def schedule(self) -> list[SchedulePart]:
        """Every robot's part so far, in the order the parts were assigned (empty unless ``record_schedule``)."""
        self._require_reset("schedule")
        state, parts = self._state, self._schedule
        length = int(state.count[COUNT.log_length])
        if len(parts) < length:
            groups = self.instance.task_group
            rows = zip(state.log_robot[len(parts):length].tolist(), state.log_task[len(parts):length].tolist(),
                       state.log_start[len(parts):length].tolist(), state.log_work_start[len(parts):length].tolist(),
                       state.log_end[len(parts):length].tolist(), strict=True)  # fmt: skip
            parts.extend(SchedulePart(r, t, int(groups[t]), s, w, e) for r, t, s, w, e in rows)
        return list(parts)

    def result(self) -> EpisodeResult:
        self._require_reset("result()")
        if not self.done:
            raise RuntimeError("the episode is not over")
        return EpisodeResult(self._state.group_completion.copy(), self.schedule, self.decisions)

    def core_state(self) -> tuple[State, object]:
        """The compiled core's arrays of the current state and of the episode's constants (its draws included):
        the state itself, not a copy, for compiled code that searches from it (:mod:`mrta.exact.search`, the
        bounds of :mod:`mrta.bounds`); copy the state (:meth:`copy`) before stepping it elsewhere."""
        self._require_reset("core_state()")
        return self._state, self._static

    def copy(self) -> MRTAEnv:
        """An independent copy of this environment mid-episode, its future draws included (the instance, model
        and tables, which no step changes, are shared); the copy records no schedule."""
        self._require_reset("copy()")
        twin = MRTAEnv(self.instance, self.model, record_schedule=False)
        twin._congestion, twin._uniforms, twin._static = self._congestion, self._uniforms, self._static
        twin._state = events.copy_state(self._state, False)
        twin._schedule = []
        return twin

    @classmethod
    def from_observation(
        cls, obs: Observation, model: ExecutionModel | None = None, rng: np.random.Generator | None = None
    ) -> MRTAEnv:
        """An environment in the state ``obs`` shows, built from what a scheduler may know: the search's copy.

        Each engaged robot keeps its task, its location (the task's group) and its part's timing
        (``robot_work_start``, ``robot_expected_end``); groups finished before ``obs.time`` have a ``nan``
        completion time; the copy records no schedule and counts decisions from zero.

        * Without ``rng``, the *nominal* copy: ``model`` defaults to ``obs.model.nominal()``, every running part
          ends at its nominal end (now, if that has passed), every later duration is nominal. When ``obs.model``
          has no noise and no hidden congestion it is exact: the copy continues as the episode itself would
          (tested at every state of many episodes).
        * With ``rng`` (a numpy ``Generator``), a *sampled* copy for Monte Carlo search: ``model`` defaults to
          ``obs.model`` (its noise law and congestion law, none of the episode's own draws); each running part's
          work time is drawn from the noise law around its nominal time, conditioned on the part not having
          ended by now (:meth:`~mrta.execution.ExecutionModel.time_given_elapsed`; a running task's own hidden
          congestion factor is taken as 1); every later duration and congestion factor is a fresh draw from
          ``rng``. The same ``rng`` seeds across candidate actions give common random numbers.
        """
        sampled = rng is not None
        if model is None:
            model = obs.model if sampled else obs.model.nominal()
        env = cls(obs.instance, model, record_schedule=False)
        inst = obs.instance
        # The future draws are the sample's own (or, for the nominal copy, those of seed 0, as a reset would draw).
        draws = np.random.default_rng(int(rng.integers(2**63 - 1)) if sampled else 0)
        env._congestion = model.sample_congestion(draws, inst.num_tasks)
        env._uniforms = draws.random((inst.num_tasks, inst.num_robots))
        if not sampled:
            env._congestion = np.ones(inst.num_tasks)
        env._static = build.static(inst, model, env._congestion, env._uniforms)
        running = rng.random(inst.num_robots) if sampled else None
        env._state = build.state_from_observation(obs, model, running)
        env._schedule = []
        return env

    @property
    def group_completion(self) -> np.ndarray:
        """Completion time of each group so far (``nan`` while unfinished)."""
        self._require_reset("group_completion")
        return self._state.group_completion.copy()

    # ---------------------------------------------------------------- actions
    def _resolve(self, action: Action) -> tuple[int, int]:
        state = self._state
        return resolve_action(
            action, self.instance, state.task_state, int(state.count[COUNT.num_free]), state.group_busy
        )

    def _observation(self) -> Observation:
        state = self._state
        free = np.flatnonzero(state.free)
        return Observation(
            time=float(state.clock[CLOCK.time]),
            instance=self.instance,
            model=self.model,
            task_state=state.task_state.copy(),
            robots_on_task=state.robots_on_task.copy(),
            task_start=state.task_start.copy(),
            task_expected_end=state.task_expected_end.copy(),
            group_busy=state.group_busy.copy(),
            free_robots=free,
            free_robot_location=state.location[free],
            robot_task=state.robot_task.copy(),
            robot_work_start=state.robot_work_start.copy(),
            robot_expected_end=state.robot_end.copy(),
        )
