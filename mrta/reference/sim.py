"""The pure-Python simulator that :class:`mrta.sim.MRTAEnv` replaced: the reference the compiled core is tested
against, and the baseline of ``make bench``'s speed-ups. It is kept as it was (heap of events, lists of robots,
numpy per step); nothing in the library uses it.

Its rules are :mod:`mrta.sim`'s (the module docstring there states them), and so are its observations, actions
and results.
"""

from __future__ import annotations

import heapq
import math
from typing import Any

import numpy as np

from mrta.execution import DEPOT, ExecutionModel
from mrta.instance import Instance
from mrta.observation import (
    Action,
    EpisodeResult,
    Observation,
    SchedulePart,
    check_action,
    checked_model,
    resolve_action,
)

WAITING, EXECUTABLE, RUNNING, DONE = 0, 1, 2, 3
"""The task states, written here as the reference had them (a test checks them against the core's)."""
CLOCK_RESOLUTION = 1e-12
"""Relative resolution of the clock: two times closer than this fraction of the clock are one (checked likewise)."""


class ReferenceEnv:
    """:class:`mrta.sim.MRTAEnv`'s interface and rules, its draws included, one Python step at a time."""

    def __init__(self, instance: Instance, model: ExecutionModel | None = None, record_schedule: bool = True):
        self.model = checked_model(instance, model)
        self.instance = instance
        self.record_schedule = record_schedule
        self._successors = [
            [int(off) + s for s in succ]
            for off, g in zip(instance.group_offsets[:-1], instance.groups, strict=True)
            for succ in g.successors
        ]
        self._num_preds = np.array([len(p) for g in instance.groups for p in g.predecessors], dtype=np.int64)
        self._task_group = instance.task_group.tolist()
        self._workloads = instance.workloads.tolist()
        self._group_size = [g.num_tasks for g in instance.groups]
        self._started = False

    # ----------------------------------------------------------------- episode
    def reset(self, seed: int | None = None) -> tuple[Observation, dict[str, Any]]:
        inst, model = self.instance, self.model
        rng = np.random.default_rng(seed)
        n, m = inst.num_tasks, inst.num_robots
        self._congestion = model.sample_congestion(rng, n)
        self._uniforms = rng.random((n, m))

        self.time = 0.0
        self._state = np.where(self._num_preds == 0, EXECUTABLE, WAITING).astype(np.int8)
        self._pending_preds = self._num_preds.copy()
        self._robots_on_task = np.zeros(n, dtype=np.int64)
        self._parts_left = [0] * n
        self._coalition: list[list[int]] = [[] for _ in range(n)]
        self._task_start = np.full(n, np.nan)
        self._task_expected_end = np.full(n, np.nan)
        self._group_busy = np.zeros(inst.num_groups, dtype=np.int64)
        self._group_tasks_left = list(self._group_size)
        self._group_completion = np.full(inst.num_groups, np.nan)
        self._unfinished_groups = inst.num_groups
        self._location = [DEPOT] * m
        self._robot_task = [-1] * m
        self._robot_work_start = [math.nan] * m
        self._robot_end = [math.nan] * m
        self._free = list(range(m))
        self._events: list[tuple[float, int, int, int]] = []
        self._seq = 0
        self._cost_since_decision = 0.0
        self.decisions = 0
        self.schedule: list[SchedulePart] = []
        self._started = True
        return self._observation(), {"time": self.time}

    def step(self, action: Action) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        self._require_reset("step()")
        check_action(action)
        if self._unfinished_groups == 0:
            raise RuntimeError("the episode is over; call reset()")
        task, k = self._resolve(action)
        self._assign(task, k)
        self.decisions += 1
        self._advance_to_decision()
        reward = -self._cost_since_decision
        self._cost_since_decision = 0.0
        info: dict[str, Any] = {"time": self.time}
        done = self._unfinished_groups == 0
        if done:
            info["average_completion"] = float(self._group_completion.mean())
            info["makespan"] = float(self._group_completion.max())
        return self._observation(), reward, done, False, info

    def _require_reset(self, what: str) -> None:
        if not self._started:
            raise RuntimeError(f"call reset() before {what}")

    @property
    def done(self) -> bool:
        self._require_reset("done")
        return self._unfinished_groups == 0

    def result(self) -> EpisodeResult:
        self._require_reset("result()")
        if not self.done:
            raise RuntimeError("the episode is not over")
        return EpisodeResult(self._group_completion.copy(), list(self.schedule), self.decisions)

    @classmethod
    def from_observation(
        cls, obs: Observation, model: ExecutionModel | None = None, rng: np.random.Generator | None = None
    ) -> ReferenceEnv:
        """:meth:`mrta.sim.MRTAEnv.from_observation`, as it was."""
        sampled = rng is not None
        if model is None:
            model = obs.model if sampled else obs.model.nominal()
        env = cls(obs.instance, model, record_schedule=False)
        # Fresh bookkeeping; the future draws are the sample's own (or irrelevant, for the nominal copy).
        env.reset(seed=int(rng.integers(2**63 - 1)) if sampled else 0)
        inst = obs.instance
        if not sampled:
            env._congestion = np.ones(inst.num_tasks)
        env.time = now = float(obs.time)
        env._state = obs.task_state.astype(np.int8)
        done = env._state == DONE
        for u, v in inst.edge_index.T:
            env._pending_preds[v] -= int(done[u])
        env._robots_on_task = obs.robots_on_task.astype(np.int64)
        env._task_start = obs.task_start.copy()
        env._task_expected_end = obs.task_expected_end.copy()
        env._group_busy = obs.group_busy.astype(np.int64)
        env._group_tasks_left = np.add.reduceat(~done, inst.group_offsets[:-1]).tolist()
        env._unfinished_groups = int((~obs.group_done).sum())
        env._free = obs.free_robots.tolist()
        for robot, where in zip(env._free, obs.free_robot_location.tolist(), strict=True):
            env._location[robot] = where
        env._parts_left = [0] * inst.num_tasks
        uniforms = rng.random(inst.num_robots) if sampled else None
        for robot in np.flatnonzero(obs.robot_task >= 0).tolist():
            task = int(obs.robot_task[robot])
            env._location[robot] = env._task_group[task]
            env._coalition[task].append(robot)
            env._robot_task[robot] = task
            env._robot_work_start[robot] = start = float(obs.robot_work_start[robot])
            nominal_end = float(obs.robot_expected_end[robot])
            if math.isnan(nominal_end):  # its part is over; it waits for its coalition
                continue
            env._robot_end[robot] = nominal_end
            env._parts_left[task] += 1
            end = nominal_end
            if sampled:
                work = model.time_given_elapsed(nominal_end - start, now - start, float(uniforms[robot]))
                end = start + work
            heapq.heappush(env._events, (max(end, now), env._seq, robot, task))
            env._seq += 1
        return env

    @property
    def group_completion(self) -> np.ndarray:
        self._require_reset("group_completion")
        return self._group_completion.copy()

    # ---------------------------------------------------------------- actions
    def _resolve(self, action: Action) -> tuple[int, int]:
        return resolve_action(action, self.instance, self._state, len(self._free), self._group_busy)

    def _assign(self, task: int, k: int) -> None:
        model, now, group = self.model, self.time, self._task_group[task]
        transfer = model.transfer
        self._free.sort(key=lambda r: (transfer(self._location[r], group), r))
        chosen, self._free = self._free[:k], self._free[k:]
        workload = self._workloads[task]
        mean = model.mean_time(workload, k, float(self._congestion[task]))
        times = model.robot_times(mean, self._uniforms[task, :k]).tolist()
        if not all(0.0 < x < math.inf for x in times):  # only a custom noise law can get here
            raise ValueError(f"task {task}: the noise law gave the times {times}: each must be finite and positive")
        longest_transfer = 0.0
        nominal = model.nominal_time(workload, k)
        for robot, work in zip(chosen, times, strict=True):
            travel = transfer(self._location[robot], group)
            longest_transfer = max(longest_transfer, travel)
            end = now + travel + work
            heapq.heappush(self._events, (end, self._seq, robot, task))
            self._seq += 1
            self._location[robot] = group
            self._robot_task[robot] = task
            self._robot_work_start[robot] = now + travel
            self._robot_end[robot] = now + travel + nominal
            if self.record_schedule:
                self.schedule.append(SchedulePart(robot, task, group, now, now + travel, end))
        self._state[task] = RUNNING
        self._robots_on_task[task] = k
        self._parts_left[task] = k
        self._coalition[task] = chosen
        self._group_busy[group] += k
        self._task_start[task] = now
        self._task_expected_end[task] = now + longest_transfer + nominal

    # ----------------------------------------------------------------- events
    def _advance_to_decision(self) -> None:
        """Apply events until a robot is free while a task is executable (at a decision tick,
        when ``decision_interval > 0``), or the episode ends."""
        interval = self.model.decision_interval
        while self._unfinished_groups:
            if self._free and self._any_executable():
                if interval == 0.0:
                    return
                tick = self._next_tick(interval)
                if not self._events or self._events[0][0] > tick:
                    self._move_clock(tick)
                    return
            t = self._events[0][0]
            self._move_clock(t)
            while self._events and self._events[0][0] == t:
                _, _, robot, task = heapq.heappop(self._events)
                self._finish_part(robot, task)

    def _next_tick(self, interval: float) -> float:
        """The first decision tick at or after now. A time within the clock's resolution of a tick
        (:data:`CLOCK_RESOLUTION` of the time itself, which absorbs the rounding of sums of durations)
        counts as that tick, so the clock neither skips a period nor moves back; otherwise the next
        multiple of ``interval``, never earlier than now. The tolerance is relative to the clock, not
        to the interval: a huge interval does not make times far from any tick count as one."""
        now = self.time
        periods = now / interval
        if abs(now - round(periods) * interval) <= CLOCK_RESOLUTION * now:
            return now
        return max(now, math.ceil(periods) * interval)

    def _move_clock(self, t: float) -> None:
        self._cost_since_decision += (t - self.time) * self._unfinished_groups
        self.time = t

    def _any_executable(self) -> bool:
        return bool((self._state == EXECUTABLE).any())

    def _finish_part(self, robot: int, task: int) -> None:
        group = self._task_group[task]
        self._parts_left[task] -= 1
        self._robot_end[robot] = math.nan
        coalition_release = self.model.release == "coalition"
        if not coalition_release:
            self._release([robot], task, group)
        if self._parts_left[task] > 0:
            return
        if coalition_release:
            self._release(self._coalition[task], task, group)
        self._state[task] = DONE
        self._task_expected_end[task] = self.time
        for succ in self._successors[task]:
            self._pending_preds[succ] -= 1
            if self._pending_preds[succ] == 0:
                self._state[succ] = EXECUTABLE
        self._group_tasks_left[group] -= 1
        if self._group_tasks_left[group] == 0:
            self._group_completion[group] = self.time
            self._unfinished_groups -= 1

    def _release(self, robots: list[int], task: int, group: int) -> None:
        for robot in robots:
            self._free.append(robot)
            self._robot_task[robot] = -1
            self._robot_work_start[robot] = math.nan
        self._robots_on_task[task] -= len(robots)
        self._group_busy[group] -= len(robots)

    def _observation(self) -> Observation:
        free = sorted(self._free)
        return Observation(
            time=self.time,
            instance=self.instance,
            model=self.model,
            task_state=self._state.copy(),
            robots_on_task=self._robots_on_task.copy(),
            task_start=self._task_start.copy(),
            task_expected_end=self._task_expected_end.copy(),
            group_busy=self._group_busy.copy(),
            free_robots=np.array(free, dtype=np.int64),
            free_robot_location=np.array([self._location[r] for r in free], dtype=np.int64),
            robot_task=np.array(self._robot_task, dtype=np.int64),
            robot_work_start=np.array(self._robot_work_start),
            robot_expected_end=np.array(self._robot_end),
        )


def run_reference_episode(instance: Instance, scheduler, model: ExecutionModel | None = None, seed=0,
                          scheduler_seed=None, record_schedule: bool = True) -> EpisodeResult:  # fmt: skip
    """One episode of ``scheduler`` on the reference simulator, as :func:`mrta.evaluate.run_episode` plays it (an
    oracle, which has ``attach``, is handed the environment after its reset)."""
    env = ReferenceEnv(instance, model, record_schedule=record_schedule)
    scheduler.reset(instance, scheduler_seed if scheduler_seed is not None else seed)
    obs, _ = env.reset(seed=seed)
    if hasattr(scheduler, "attach"):
        scheduler.attach(env)
    done = False
    while not done:
        obs, _, done, _, _ = env.step(scheduler.act(obs))
    return env.result()
