"""Invariants of every episode, over many generated instances, models and schedulers."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
from conftest import RandomParallelism
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mrta.evaluate import run_episode
from mrta.execution import DEPOT, ExecutionModel, USLDuration
from mrta.generate import GeneratorConfig, generate_instance
from mrta.schedulers import SCHEDULERS, make_scheduler
from mrta.sim import MRTAEnv

FACTORIES = {**SCHEDULERS, "random-p": RandomParallelism}

models = st.builds(
    ExecutionModel,
    duration=st.builds(USLDuration, alpha=st.sampled_from([0.0, 0.2]), beta=st.sampled_from([0.0, 0.05])),
    noise_std=st.sampled_from([0.0, 300.0, 3000.0]),
    transfer_time=st.sampled_from([0.0, 1000.0]),
    depot_transfer_time=st.sampled_from([0.0, 700.0]),
    release=st.sampled_from(["robot", "coalition"]),
    congestion_spread=st.sampled_from([0.0, 0.5]),
    decision_interval=st.sampled_from([0.0, 0.0, 750.0]),
)
cases = st.tuples(
    st.integers(1, 6),  # robots
    st.integers(1, 5),  # groups
    st.integers(0, 10**6),  # instance seed
    st.sampled_from([0.0, 0.3, 0.8]),  # edge probability
    models,
    st.sampled_from(sorted(FACTORIES)),
    st.integers(0, 10**6),  # noise seed
)


def episode(case):
    robots, groups, inst_seed, p, model, method, seed = case
    instance = generate_instance(robots, groups, inst_seed, GeneratorConfig(max_tasks=8, edge_probability=p))
    result, _ = run_episode(instance, FACTORIES[method](), model, seed=seed)
    return instance, model, result


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cases)
def test_schedule_invariants(case):
    instance, model, result = episode(case)
    parts = result.schedule
    by_task = defaultdict(list)
    for part in parts:
        by_task[part.task].append(part)

    # Every task runs exactly once, with one coalition assigned at one time.
    assert sorted(by_task) == list(range(instance.num_tasks))
    assert result.decisions == instance.num_tasks
    for task, ps in by_task.items():
        assert len({p.transfer_start for p in ps}) == 1
        assert len({p.robot for p in ps}) == len(ps)
        assert all(p.group == instance.task_group[task] for p in ps)
    task_end = {t: max(p.end for p in ps) for t, ps in by_task.items()}
    task_start = {t: ps[0].transfer_start for t, ps in by_task.items()}

    # No task starts before all its predecessors complete.
    for u, v in instance.edge_index.T:
        assert task_start[int(v)] >= task_end[int(u)]

    # A group completes when its last task does (a task ends when its last robot ends).
    for g in range(instance.num_groups):
        lo, hi = instance.group_offsets[g], instance.group_offsets[g + 1]
        assert result.group_completion[g] == max(task_end[t] for t in range(lo, hi))

    # No robot works on two tasks at once; transfers are respected; release semantics hold.
    by_robot = defaultdict(list)
    for part in parts:
        by_robot[part.robot].append(part)
    for ps in by_robot.values():
        ps.sort(key=lambda p: p.transfer_start)
        location = DEPOT
        previous = None
        for part in ps:
            assert np.isclose(part.work_start - part.transfer_start, model.transfer(location, part.group))
            assert part.end > part.work_start
            if previous is not None:
                free_at = previous.end if model.release == "robot" else task_end[previous.task]
                assert part.transfer_start >= free_at
            location, previous = part.group, part


@settings(max_examples=60, deadline=None)
@given(cases)
def test_return_is_minus_the_sum_of_completion_times(case):
    robots, groups, inst_seed, p, model, method, seed = case
    instance = generate_instance(robots, groups, inst_seed, GeneratorConfig(max_tasks=8, edge_probability=p))
    env = MRTAEnv(instance, model)
    scheduler = FACTORIES[method]()
    scheduler.reset(instance, seed)
    obs, _ = env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        obs, reward, done, _, info = env.step(scheduler.act(obs))
        assert reward <= 0.0
        total += reward
    completion = env.result().group_completion
    assert np.isclose(total, -completion.sum(), rtol=1e-12)
    assert info["average_completion"] == completion.mean() and info["makespan"] == completion.max()


@settings(max_examples=40, deadline=None)
@given(cases)
def test_same_seed_same_schedule(case):
    assert episode(case)[2].schedule == episode(case)[2].schedule


@settings(max_examples=60, deadline=None)
@given(cases)
def test_without_noise_every_robot_takes_delta(case):
    robots, groups, inst_seed, p, model, method, seed = case
    model = ExecutionModel(model.duration, noise_std=0.0, release=model.release)
    instance, _, result = episode((robots, groups, inst_seed, p, model, method, seed))
    sizes = defaultdict(int)
    for part in result.schedule:
        sizes[part.task] += 1
    for part in result.schedule:
        expected = model.nominal_time(instance.workloads[part.task], sizes[part.task])
        assert np.isclose(part.end - part.work_start, expected, rtol=1e-12)


def test_different_noise_seeds_give_different_schedules():
    instance = generate_instance(5, 5, 0)
    for method in SCHEDULERS:
        a, _ = run_episode(instance, make_scheduler(method), ExecutionModel(noise_std=300.0), seed=1)
        b, _ = run_episode(instance, make_scheduler(method), ExecutionModel(noise_std=300.0), seed=2)
        assert a.schedule != b.schedule
        assert a.average_completion != b.average_completion


# --------------------------------------------------------------------------- 2. wrong results
intervals = st.sampled_from([0.0, 1e-6, 1e-3, 1.0, 333.3, 972.5, 1000.0, 1e6, 1e11, 1e12])


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(1, 4), st.integers(1, 3), st.integers(0, 10**6), intervals, st.sampled_from([0.0, 500.0]))
def test_time_never_moves_back_and_precedence_holds(robots, groups, seed, interval, noise):
    instance = generate_instance(robots, groups, seed, GeneratorConfig(max_tasks=6))
    model = ExecutionModel(noise_std=noise, decision_interval=interval)
    env = MRTAEnv(instance, model)
    obs, _ = env.reset(seed=seed)
    scheduler = make_scheduler("mininterfere")
    done, now = False, 0.0
    while not done:
        obs, _, done, _, _ = env.step(scheduler.act(obs))
        assert obs.time >= now
        now = obs.time
    end = {p.task: p.end for p in env.schedule}
    for part in env.schedule:
        for pred in instance.edge_index[0][instance.edge_index[1] == part.task]:
            assert part.transfer_start >= end[int(pred)]
