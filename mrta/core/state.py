"""The simulator's state as flat arrays, and the tables an episode reads: what the compiled code works on.

:class:`Static` holds what no step changes (the DAGs, the episode's duration tables and noise draws, the model's
numbers); :class:`State` what every step changes. Both are named tuples of numpy arrays, so that compiled
functions take them as they are and cache on disk; a scalar of the state is one slot of a small array.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

# Task states, as stored in State.task_state (and Observation.task_state).
WAITING, EXECUTABLE, RUNNING, DONE = 0, 1, 2, 3


class ParamSlots(NamedTuple):
    """The slots of ``Static.params``, the model's numbers (vectorbt's enums: compiled code reads
    ``params[PARAM.noise_std]``, a constant folded at compile time)."""

    noise_std: int = 0
    min_time_fraction: int = 1
    transfer_time: int = 2
    depot_transfer_time: int = 3
    decision_interval: int = 4
    coalition_release: int = 5
    """1.0 under the coalition release rule, 0.0 under the per-robot one."""


class ClockSlots(NamedTuple):
    """The slots of ``State.clock``."""

    time: int = 0
    cost: int = 1
    """The reward's integral since the last decision (the number of unfinished groups over time)."""


class CountSlots(NamedTuple):
    """The slots of ``State.count``."""

    unfinished: int = 0
    """Unfinished groups."""
    seq: int = 1
    """The next event's sequence number (ties between equal event times go by it)."""
    decisions: int = 2
    num_free: int = 3
    num_executable: int = 4
    log_length: int = 5
    """Rows of the schedule log in use."""


PARAM, CLOCK, COUNT = ParamSlots(), ClockSlots(), CountSlots()

# What a compiled step returns: OK, or why it stopped before changing anything.
OK, BAD_MEAN, BAD_TIMES, BAD_NOMINAL, LOG_FULL = range(5)


class Static(NamedTuple):
    """What an episode reads and never changes. Tables are indexed ``[task, k - 1]``."""

    successors_ptr: np.ndarray
    """``successors[successors_ptr[t]:successors_ptr[t + 1]]`` are task ``t``'s successors (global ids)."""
    successors: np.ndarray
    task_group: np.ndarray
    group_offsets: np.ndarray
    workloads: np.ndarray
    mean: np.ndarray
    """The episode's mean per-robot time with ``k`` robots, its hidden congestion factors included (``nan``
    where the duration law gave no usable time: the step that needs it stops with ``BAD_MEAN``)."""
    nominal: np.ndarray
    """The scheduler-visible nominal time ``delta(d, k)`` (``nan`` where unusable)."""
    uniforms: np.ndarray
    """One uniform per task and coalition slot: the episode's noise draws."""
    noisy: np.ndarray
    """``noisy[t, k - 1, :k]``: each robot's time, tabulated for a model whose noise law is its own (an
    ``ExecutionModel`` subclass); empty, shape ``(0, 0, 0)``, for the built-in law, which is computed."""
    params: np.ndarray
    """The model's numbers, by the slots of :data:`PARAM`."""


class State(NamedTuple):
    """Everything a step changes."""

    clock: np.ndarray
    """By the slots of :data:`CLOCK`: the simulated time, and the integral of unfinished groups since the last
    decision."""
    count: np.ndarray
    """By the slots of :data:`COUNT`: unfinished groups, the next event's sequence number, decisions, free robots,
    executable tasks, schedule parts recorded."""
    task_state: np.ndarray
    pending_preds: np.ndarray
    robots_on_task: np.ndarray
    parts_left: np.ndarray
    task_start: np.ndarray
    task_expected_end: np.ndarray
    group_busy: np.ndarray
    group_tasks_left: np.ndarray
    group_completion: np.ndarray
    location: np.ndarray
    robot_task: np.ndarray
    robot_work_start: np.ndarray
    robot_end: np.ndarray
    """Each engaged robot's nominal end of its part (``nan`` when free or done with its part)."""
    free: np.ndarray
    event_end: np.ndarray
    """When each robot's pending part ends (``inf``: none); at most one part per robot is pending."""
    event_seq: np.ndarray
    """The order in which the pending parts were scheduled: simultaneous ends are applied in this order."""
    log_robot: np.ndarray
    """The schedule log, one row per robot part (capacity 0: no log): robot, task, transfer start (the
    assignment), work start, end."""
    log_task: np.ndarray
    log_start: np.ndarray
    log_work_start: np.ndarray
    log_end: np.ndarray


def empty_log() -> tuple[np.ndarray, ...]:
    """The five columns of a schedule log of capacity 0."""
    return (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), np.zeros(0), np.zeros(0))


def with_log_capacity(state: State, capacity: int) -> State:
    """``state`` with its log's columns grown to ``capacity`` rows (the rows recorded kept)."""
    length = int(state.count[COUNT.log_length])
    columns = []
    for column in (state.log_robot, state.log_task, state.log_start, state.log_work_start, state.log_end):
        grown = np.zeros(capacity, dtype=column.dtype)
        grown[:length] = column[:length]
        columns.append(grown)
    return state._replace(
        log_robot=columns[0], log_task=columns[1], log_start=columns[2], log_work_start=columns[3], log_end=columns[4]
    )
