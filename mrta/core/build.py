"""The compiled core's arrays, built in Python: an episode's static tables, its first state, a state from an
observation (the search's copies), and the errors a step that could not be taken raises."""

from __future__ import annotations

import contextlib
import math
from typing import NamedTuple

import numpy as np
from numba import njit

from mrta.core.cache import memo
from mrta.core.laws import time_given_elapsed
from mrta.core.rules import Seen
from mrta.core.state import (
    BAD_MEAN,
    BAD_NOMINAL,
    BAD_TIMES,
    CLOCK,
    COUNT,
    DONE,
    EXECUTABLE,
    LOG_FULL,
    PARAM,
    State,
    Static,
    empty_log,
)
from mrta.core.tables import duration_table, nominal_tables
from mrta.execution import DEPOT, ExecutionModel
from mrta.instance import Instance

NOISE_TABLE_LIMIT = 2**25
"""The most entries of a tabulated custom noise law (tasks x robots x robots): 256 MB."""


class Graph(NamedTuple):
    """An instance's DAGs as the core reads them."""

    successors_ptr: np.ndarray
    successors: np.ndarray
    task_group: np.ndarray
    group_offsets: np.ndarray
    workloads: np.ndarray
    num_preds: np.ndarray
    group_size: np.ndarray


def graph(instance: Instance) -> Graph:
    """The instance's :class:`Graph`, computed once while the instance lives (:func:`mrta.core.cache.memo`)."""
    kept = memo(instance)
    if "graph" in kept:
        return kept["graph"]
    n = instance.num_tasks
    u, v = instance.edge_index
    order = np.argsort(u, kind="stable")  # successors of each task in the order the groups list them
    successors = v[order]
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(u, minlength=n), out=ptr[1:])
    built = Graph(
        successors_ptr=ptr,
        successors=successors.astype(np.int64),
        task_group=instance.task_group.astype(np.int64),
        group_offsets=instance.group_offsets.astype(np.int64),
        # A copy of its own: an instance that came through Ray holds read-only arrays, another compiled type.
        workloads=np.array(instance.workloads, dtype=np.float64),
        num_preds=np.bincount(v, minlength=n).astype(np.int64),
        group_size=np.diff(instance.group_offsets).astype(np.int64),
    )
    kept["graph"] = built
    return built


def custom_noise_law(model: ExecutionModel) -> bool:
    """Whether ``model`` draws its times by a law of its own (an ``ExecutionModel`` subclass overriding
    ``robot_times``), which the core then reads from a table instead of computing."""
    return type(model).robot_times is not ExecutionModel.robot_times


def clock_array(time: float = 0.0) -> np.ndarray:
    """A ``State.clock`` at ``time``, no cost accrued (:class:`~mrta.core.state.ClockSlots`)."""
    clock = np.zeros(len(CLOCK))
    clock[CLOCK.time] = time
    return clock


def count_array(unfinished: int = 0, seq: int = 0, num_free: int = 0, num_executable: int = 0) -> np.ndarray:
    """A ``State.count`` filled by slot name (:class:`~mrta.core.state.CountSlots`), no decisions or log yet."""
    count = np.zeros(len(COUNT), dtype=np.int64)
    count[COUNT.unfinished], count[COUNT.seq] = unfinished, seq
    count[COUNT.num_free], count[COUNT.num_executable] = num_free, num_executable
    return count


def params(model: ExecutionModel) -> np.ndarray:
    out = np.zeros(len(PARAM))
    out[PARAM.noise_std] = model.noise_std
    out[PARAM.min_time_fraction] = model.min_time_fraction
    out[PARAM.transfer_time] = model.transfer_time
    out[PARAM.depot_transfer_time] = model.depot_transfer_time
    out[PARAM.decision_interval] = model.decision_interval
    out[PARAM.coalition_release] = 1.0 if model.release == "coalition" else 0.0
    return out


def static(instance: Instance, model: ExecutionModel, congestion: np.ndarray, uniforms: np.ndarray) -> Static:
    """An episode's :class:`Static`: its hidden ``congestion`` factors and noise ``uniforms`` (``(tasks, robots)``)."""
    g = graph(instance)
    nominal = nominal_tables(instance, model.duration).times
    hidden = model.congestion_spread > 0.0 and not np.all(congestion == 1.0)
    mean = duration_table(instance, model.duration, congestion) if hidden else nominal
    noisy = noise_table(model, mean, uniforms) if custom_noise_law(model) else np.zeros((0, 0, 0))
    return Static(
        successors_ptr=g.successors_ptr,
        successors=g.successors,
        task_group=g.task_group,
        group_offsets=g.group_offsets,
        workloads=g.workloads,
        mean=mean,
        nominal=nominal,
        uniforms=uniforms,
        noisy=noisy,
        params=params(model),
    )


def noise_table(model: ExecutionModel, mean: np.ndarray, uniforms: np.ndarray) -> np.ndarray:
    """``noisy[t, k - 1, :k]``: a custom noise law's times for every task and coalition size (``nan`` where the
    law failed; the step that needs them raises its error)."""
    n, m = mean.shape
    if n * m * m > NOISE_TABLE_LIMIT:
        raise ValueError(
            f"a custom noise law is tabulated per task, coalition size and robot: {n} x {m} x {m} entries is above "
            f"the limit {NOISE_TABLE_LIMIT}"
        )
    table = np.full((n, m, m), np.nan)
    for t in range(n):
        for k in range(1, m + 1):
            if not 0.0 < mean[t, k - 1] < math.inf:
                continue
            try:
                table[t, k - 1, :k] = model.robot_times(float(mean[t, k - 1]), uniforms[t, :k])
            except Exception:  # noqa: BLE001 (raised again where the times are needed)
                continue
    return table


def initial_state(instance: Instance, log_capacity: int) -> State:
    """The state at time 0: every robot free at the depot, the sources executable."""
    g = graph(instance)
    n, m, groups = instance.num_tasks, instance.num_robots, instance.num_groups
    task_state = np.where(g.num_preds == 0, EXECUTABLE, 0).astype(np.int8)
    log = empty_log() if log_capacity == 0 else _log(log_capacity)
    return State(
        clock=clock_array(),
        count=count_array(groups, num_free=m, num_executable=int((task_state == EXECUTABLE).sum())),
        task_state=task_state,
        pending_preds=g.num_preds.copy(),
        robots_on_task=np.zeros(n, dtype=np.int64),
        parts_left=np.zeros(n, dtype=np.int64),
        task_start=np.full(n, np.nan),
        task_expected_end=np.full(n, np.nan),
        group_busy=np.zeros(groups, dtype=np.int64),
        group_tasks_left=g.group_size.copy(),
        group_completion=np.full(groups, np.nan),
        location=np.full(m, DEPOT, dtype=np.int64),
        robot_task=np.full(m, -1, dtype=np.int64),
        robot_work_start=np.full(m, np.nan),
        robot_end=np.full(m, np.nan),
        free=np.ones(m, dtype=np.bool_),
        event_end=np.full(m, np.inf),
        event_seq=np.zeros(m, dtype=np.int64),
        log_robot=log[0],
        log_task=log[1],
        log_start=log[2],
        log_work_start=log[3],
        log_end=log[4],
    )


def _log(capacity: int) -> tuple[np.ndarray, ...]:
    return (np.zeros(capacity, np.int64), np.zeros(capacity, np.int64), np.zeros(capacity), np.zeros(capacity),
            np.zeros(capacity))  # fmt: skip


@njit(cache=True)
def _sampled_ends(starts, nominal_ends, now, uniforms, noise_std, min_time_fraction):
    out = np.empty(starts.size)
    for i in range(starts.size):
        start = starts[i]
        out[i] = start + time_given_elapsed(nominal_ends[i] - start, now - start, uniforms[i], noise_std,
                                            min_time_fraction)  # fmt: skip
    return out


def state_from_observation(obs, model: ExecutionModel, running_uniforms: np.ndarray | None) -> State:
    """The state ``obs`` shows, as :meth:`mrta.sim.MRTAEnv.from_observation` describes it: each engaged robot's
    part ends at its nominal end, or, with ``running_uniforms`` (one per robot), at a time drawn from ``model``'s
    noise law given what has elapsed."""
    inst = obs.instance
    g = graph(inst)
    n, m = inst.num_tasks, inst.num_robots
    now = float(obs.time)
    task_state = obs.task_state.astype(np.int8)
    done = task_state == DONE
    u, v = inst.edge_index
    pending = g.num_preds - np.bincount(v, weights=done[u], minlength=n).astype(np.int64)
    location = np.full(m, DEPOT, dtype=np.int64)
    location[obs.free_robots] = obs.free_robot_location
    free = np.zeros(m, dtype=np.bool_)
    free[obs.free_robots] = True
    robot_task = obs.robot_task.astype(np.int64)
    engaged = np.flatnonzero(robot_task >= 0)
    location[engaged] = g.task_group[robot_task[engaged]]
    robot_work_start = np.full(m, np.nan)
    robot_work_start[engaged] = obs.robot_work_start[engaged]
    robot_end = np.full(m, np.nan)
    nominal_ends = obs.robot_expected_end[engaged]
    working = engaged[~np.isnan(nominal_ends)]  # the others' parts are over: they wait for their coalition
    robot_end[working] = obs.robot_expected_end[working]
    parts_left = np.bincount(robot_task[working], minlength=n).astype(np.int64)
    ends = robot_end[working]
    if running_uniforms is not None:
        starts = robot_work_start[working]
        if custom_noise_law(model) or type(model).time_given_elapsed is not ExecutionModel.time_given_elapsed:
            ends = np.array([start + model.time_given_elapsed(end - start, now - start, float(running_uniforms[r]))
                             for r, start, end in zip(working, starts, ends, strict=True)])  # fmt: skip
        else:
            ends = _sampled_ends(starts, ends, now, running_uniforms[working], model.noise_std, model.min_time_fraction)
    event_end = np.full(m, np.inf)
    event_end[working] = np.maximum(ends, now)
    event_seq = np.zeros(m, dtype=np.int64)
    event_seq[working] = np.arange(len(working))
    unfinished = int((~obs.group_done).sum())
    log = empty_log()
    return State(
        clock=clock_array(now),
        count=count_array(unfinished, len(working), int(free.sum()), int((task_state == EXECUTABLE).sum())),
        task_state=task_state,
        pending_preds=pending,
        robots_on_task=obs.robots_on_task.astype(np.int64),
        parts_left=parts_left,
        task_start=obs.task_start.copy(),
        task_expected_end=obs.task_expected_end.copy(),
        group_busy=obs.group_busy.astype(np.int64),
        group_tasks_left=np.add.reduceat(~done, inst.group_offsets[:-1]).astype(np.int64),
        group_completion=np.full(inst.num_groups, np.nan),
        location=location,
        robot_task=robot_task,
        robot_work_start=robot_work_start,
        robot_end=robot_end,
        free=free,
        event_end=event_end,
        event_seq=event_seq,
        log_robot=log[0],
        log_task=log[1],
        log_start=log[2],
        log_work_start=log[3],
        log_end=log[4],
    )


def raise_step_error(status: int, instance: Instance, model: ExecutionModel, congestion: np.ndarray,
                     uniforms: np.ndarray, task: int, k: int) -> None:  # fmt: skip
    """Raise the error of a step the core could not take: the duration law's, or the noise law's, own."""
    workload = float(instance.workloads[task])
    if status == BAD_MEAN:
        model.mean_time(workload, k, float(congestion[task]))  # raises the law's own error
    if status in (BAD_MEAN, BAD_TIMES):
        mean = model.mean_time(workload, k, float(congestion[task]))
        times = model.robot_times(mean, uniforms[task, :k]).tolist()
        raise ValueError(f"task {task}: the noise law gave the times {times}: each must be finite and positive")
    if status == BAD_NOMINAL:
        model.nominal_time(workload, k)
    if status == LOG_FULL:
        raise RuntimeError("the schedule log is full")  # the callers grow it first: a bug if reached
    raise RuntimeError(f"task {task} with {k} robots: the core stopped with status {status}")


def rule_static(instance: Instance, model: ExecutionModel) -> Static:
    """The :class:`Static` the rules read when they decide on an observation: the instance's arrays and the
    model's numbers (its duration tables the nominal ones; no noise draws), kept per instance and model
    (:func:`mrta.core.cache.memo`)."""
    per_model = memo(instance).setdefault("rule_static", {})
    try:
        return per_model[model]
    except (KeyError, TypeError):  # not yet made, or a model with an unhashable law
        g, nominal = graph(instance), nominal_tables(instance, model.duration).times
        made = Static(g.successors_ptr, g.successors, g.task_group, g.group_offsets, g.workloads, nominal, nominal,
                      np.zeros((0, 0)), np.zeros((0, 0, 0)), params(model))  # fmt: skip
        with contextlib.suppress(TypeError):
            per_model[model] = made
        return made


def seen(obs) -> Seen:
    """The observable state an observation shows, as the compiled rules read it."""
    m = obs.instance.num_robots
    free = np.zeros(m, dtype=np.bool_)
    free[obs.free_robots] = True
    location = np.full(m, DEPOT, dtype=np.int64)
    location[obs.free_robots] = obs.free_robot_location
    count = count_array(num_free=len(obs.free_robots), num_executable=len(obs.executable))
    return Seen(clock_array(float(obs.time)), count, obs.task_state, obs.task_start, obs.task_expected_end, free,
                location)  # fmt: skip
