"""The simulator's rules, compiled and written once: assignment, events, decision epochs, copies of a state.

The semantics are :mod:`mrta.sim`'s (its module docstring states them); :class:`~mrta.sim.MRTAEnv` checks an
action, then calls :func:`step`. Every function works on a :class:`~mrta.core.state.State` in place and reads a
:class:`~mrta.core.state.Static`; the arithmetic is the reference's (:mod:`mrta.reference.sim`), operation for
operation, so that times agree to the last bit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from mrta.core.laws import nearest_free, robot_time, travel
from mrta.core.state import (
    BAD_MEAN,
    BAD_NOMINAL,
    BAD_TIMES,
    CLOCK,
    COUNT,
    DONE,
    EXECUTABLE,
    LOG_FULL,
    OK,
    PARAM,
    RUNNING,
    State,
)

CLOCK_RESOLUTION = 1e-12
"""Relative resolution of the simulated clock: two times closer than this fraction of the clock are one."""


@njit(cache=True, inline="always")
def transfer(static, origin: int, group: int) -> float:
    """Travel time from ``origin`` (a group, or the depot) to a task of ``group`` (:func:`mrta.core.laws.travel`)."""
    return travel(origin, group, static.params[PARAM.transfer_time], static.params[PARAM.depot_transfer_time])


@njit(cache=True, inline="always")
def copy_state(s, keep_log: bool):
    """An independent copy of ``s`` (its log only if ``keep_log``; else a copy that logs nothing)."""
    if keep_log:
        log = (s.log_robot.copy(), s.log_task.copy(), s.log_start.copy(), s.log_work_start.copy(), s.log_end.copy())
    else:
        log = (s.log_robot[:0].copy(), s.log_task[:0].copy(), s.log_start[:0].copy(), s.log_work_start[:0].copy(),
               s.log_end[:0].copy())  # fmt: skip
    count = s.count.copy()
    if not keep_log:
        count[COUNT.log_length] = 0
    return State(
        s.clock.copy(), count, s.task_state.copy(), s.pending_preds.copy(), s.robots_on_task.copy(),
        s.parts_left.copy(), s.task_start.copy(), s.task_expected_end.copy(), s.group_busy.copy(),
        s.group_tasks_left.copy(), s.group_completion.copy(), s.location.copy(), s.robot_task.copy(),
        s.robot_work_start.copy(), s.robot_end.copy(), s.free.copy(), s.event_end.copy(), s.event_seq.copy(),
        log[0], log[1], log[2], log[3], log[4],
    )  # fmt: skip


@njit(cache=True, inline="always")
def robot_times(static, task: int, k: int, mean: float, out: np.ndarray) -> None:
    """Each of the ``k`` robots' times on ``task`` with mean ``mean``, into ``out[:k]``: the built-in noise law
    (:func:`mrta.core.laws.robot_time`), or a custom law's table read."""
    if static.noisy.shape[0] > 0:
        out[:k] = static.noisy[task, k - 1, :k]
        return
    noise_std, fraction = static.params[PARAM.noise_std], static.params[PARAM.min_time_fraction]
    for slot in range(k):
        out[slot] = robot_time(mean, static.uniforms[task, slot], noise_std, fraction)


@njit(cache=True, inline="always")
def check_assignment(s, static, task: int, k: int, times: np.ndarray) -> int:
    """``OK`` if ``Assign(task, k)`` can be carried out with usable durations (each robot's time then in
    ``times[:k]``), else why not; the state does not change."""
    mean = static.mean[task, k - 1]
    if not 0.0 < mean < math.inf:
        return BAD_MEAN
    robot_times(static, task, k, mean, times)
    for slot in range(k):
        if not 0.0 < times[slot] < math.inf:
            return BAD_TIMES
    nominal = static.nominal[task, k - 1]
    if not 0.0 < nominal < math.inf:
        return BAD_NOMINAL
    if s.log_robot.shape[0] > 0 and s.count[COUNT.log_length] + k > s.log_robot.shape[0]:
        return LOG_FULL
    return OK


@njit(cache=True, inline="always")
def take_nearest_free(s, static, group: int) -> int:
    """The free robot nearest to ``group`` (:func:`mrta.core.laws.nearest_free`), now no longer free."""
    best = nearest_free(
        s.location, s.free, group, static.params[PARAM.transfer_time], static.params[PARAM.depot_transfer_time]
    )
    s.free[best] = False
    return best


@njit(cache=True, inline="always")
def assign(s, static, task: int, k: int, times: np.ndarray) -> None:
    """Start ``task`` with ``k`` free robots (checked by :func:`check_assignment`, which gave their ``times``):
    robots at the task's group first, then the rest by transfer time, ties by id."""
    now = s.clock[CLOCK.time]
    group = static.task_group[task]
    nominal = static.nominal[task, k - 1]
    longest_transfer = 0.0
    logging = s.log_robot.shape[0] > 0
    for slot in range(k):
        robot = take_nearest_free(s, static, group)
        work = times[slot]
        away = transfer(static, s.location[robot], group)
        longest_transfer = max(longest_transfer, away)
        end = now + away + work
        s.event_end[robot] = end
        s.event_seq[robot] = s.count[COUNT.seq]
        s.count[COUNT.seq] += 1
        s.location[robot] = group
        s.robot_task[robot] = task
        s.robot_work_start[robot] = now + away
        s.robot_end[robot] = now + away + nominal
        if logging:
            row = s.count[COUNT.log_length]
            s.log_robot[row] = robot
            s.log_task[row] = task
            s.log_start[row] = now
            s.log_work_start[row] = now + away
            s.log_end[row] = end
            s.count[COUNT.log_length] += 1
    s.count[COUNT.num_free] -= k
    s.task_state[task] = RUNNING
    s.count[COUNT.num_executable] -= 1
    s.robots_on_task[task] = k
    s.parts_left[task] = k
    s.group_busy[group] += k
    s.task_start[task] = now
    s.task_expected_end[task] = now + longest_transfer + nominal


@njit(cache=True, inline="always")
def release(s, robot: int, task: int, group: int) -> None:
    s.free[robot] = True
    s.count[COUNT.num_free] += 1
    s.robot_task[robot] = -1
    s.robot_work_start[robot] = math.nan
    s.robots_on_task[task] -= 1
    s.group_busy[group] -= 1


@njit(cache=True, inline="always")
def finish_part(s, static, robot: int, task: int) -> None:
    """Robot ``robot``'s part of ``task`` ends now."""
    group = static.task_group[task]
    s.parts_left[task] -= 1
    s.robot_end[robot] = math.nan
    s.event_end[robot] = math.inf
    coalition_release = static.params[PARAM.coalition_release] != 0.0
    if not coalition_release:
        release(s, robot, task, group)
    if s.parts_left[task] > 0:
        return
    if coalition_release:
        for other in range(s.robot_task.size):
            if s.robot_task[other] == task:
                release(s, other, task, group)
    s.task_state[task] = DONE
    s.task_expected_end[task] = s.clock[CLOCK.time]
    for i in range(static.successors_ptr[task], static.successors_ptr[task + 1]):
        succ = static.successors[i]
        s.pending_preds[succ] -= 1
        if s.pending_preds[succ] == 0:
            s.task_state[succ] = EXECUTABLE
            s.count[COUNT.num_executable] += 1
    s.group_tasks_left[group] -= 1
    if s.group_tasks_left[group] == 0:
        s.group_completion[group] = s.clock[CLOCK.time]
        s.count[COUNT.unfinished] -= 1


@njit(cache=True, inline="always")
def next_tick(now: float, interval: float) -> float:
    """The first decision tick at or after ``now`` (a time within the clock's resolution of a tick is that tick)."""
    periods = now / interval
    if abs(now - round(periods) * interval) <= CLOCK_RESOLUTION * now:
        return now
    return max(now, math.ceil(periods) * interval)


@njit(cache=True, inline="always")
def move_clock(s, t: float) -> None:
    s.clock[CLOCK.cost] += (t - s.clock[CLOCK.time]) * s.count[COUNT.unfinished]
    s.clock[CLOCK.time] = t


@njit(cache=True, inline="always")
def advance_to_decision(s, static) -> None:
    """Apply events until a robot is free while a task is executable (at a decision tick, when the decision
    interval is positive), or the episode ends. Simultaneous part ends are applied in the order they were
    scheduled."""
    interval = static.params[PARAM.decision_interval]
    while s.count[COUNT.unfinished] > 0:
        t = np.min(s.event_end)
        if s.count[COUNT.num_free] > 0 and s.count[COUNT.num_executable] > 0:
            if interval == 0.0:
                return
            tick = next_tick(s.clock[CLOCK.time], interval)
            if t > tick:  # no event before the tick (none at all: t is inf)
                move_clock(s, tick)
                return
        if t == math.inf:  # nothing pending and nothing to decide: only a corrupt state gets here
            return
        move_clock(s, t)
        while True:  # the parts ending at t, in the order they were scheduled
            robot = -1
            for r in range(s.event_end.size):
                if s.event_end[r] == t and (robot < 0 or s.event_seq[r] < s.event_seq[robot]):
                    robot = r
            if robot < 0:
                break
            finish_part(s, static, robot, s.robot_task[robot])


@njit(cache=True, inline="always")
def step(s, static, task: int, k: int) -> int:
    """Carry out the checked ``Assign(task, k)``, then advance to the next decision epoch; the status of
    :func:`check_assignment` (nothing changes unless ``OK``)."""
    times = np.empty(k)
    status = check_assignment(s, static, task, k, times)
    if status != OK:
        return status
    assign(s, static, task, k, times)
    s.count[COUNT.decisions] += 1
    advance_to_decision(s, static)
    return OK
