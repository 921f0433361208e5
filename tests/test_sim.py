"""The simulator: hand-computed episodes under both release semantics, and invariants."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from conftest import Scripted

from mrta.evaluate import run_episode
from mrta.execution import ExecutionModel, USLDuration
from mrta.generate import generate_instance
from mrta.gym import MRTAGymEnv
from mrta.instance import Instance, InstanceError, TaskGroup
from mrta.schedulers import make_scheduler
from mrta.sim import DONE, EXECUTABLE, RUNNING, WAITING, Assign, MRTAEnv, SchedulePart, SetParallelism
from mrta.training.config import TrainConfig
from mrta.training.loop import train

# Group 0: A(2000) -> B(2000), A -> E(1000); group 1: C(2000). Global ids: A=0, B=1, E=2, C=3.
TINY = Instance(2, (TaskGroup((2000.0, 2000.0, 1000.0), ((0, 1), (0, 2))), TaskGroup((2000.0,))))
A, B, E, C = 0, 1, 2, 3
# Deterministic, linear speed-up, event-driven: times can be computed by hand.
EXACT = dict(
    duration=USLDuration(0.0, 0.0), noise_std=0.0, transfer_time=1000.0, depot_transfer_time=0.0, decision_interval=0.0
)


def play(instance, model, actions, seed=0):
    env = MRTAEnv(instance, model)
    scheduler = Scripted(actions)
    scheduler.reset(instance)
    obs, _ = env.reset(seed=seed)
    rewards, times = [], []
    done = False
    while not done:
        times.append(obs.time)
        obs, reward, done, truncated, _ = env.step(scheduler.act(obs))
        assert not truncated
        rewards.append(reward)
    return env, scheduler, rewards, times


def test_hand_computed_robot_release():
    # t=0: A->robot 0 (ends 2000), C->robot 1 (ends 2000). t=2000: B gets both; robot 0 works 1000 from 2000,
    # robot 1 travels 1000 first. t=3000: robot 0 is free (robot release) and takes E, ending 4000; B ends 4000.
    env, _, rewards, times = play(
        TINY, ExecutionModel(release="robot", **EXACT), [Assign(A, 1), Assign(C, 1), Assign(B, 2), Assign(E, 1)]
    )
    result = env.result()
    assert result.group_completion.tolist() == [4000.0, 2000.0]
    assert result.average_completion == 3000.0
    assert result.makespan == 4000.0
    assert times == [0.0, 0.0, 2000.0, 3000.0]
    assert rewards == [0.0, -4000.0, -1000.0, -1000.0]
    assert sorted(result.schedule) == sorted(
        [
            SchedulePart(0, A, 0, 0.0, 0.0, 2000.0),
            SchedulePart(1, C, 1, 0.0, 0.0, 2000.0),
            SchedulePart(0, B, 0, 2000.0, 2000.0, 3000.0),
            SchedulePart(1, B, 0, 2000.0, 3000.0, 4000.0),
            SchedulePart(0, E, 0, 3000.0, 3000.0, 4000.0),
        ]
    )


def test_hand_computed_coalition_release():
    # Same actions, but robot 0 is held until B completes at 4000; E then runs 4000..5000.
    env, _, rewards, times = play(
        TINY, ExecutionModel(release="coalition", **EXACT), [Assign(A, 1), Assign(C, 1), Assign(B, 2), Assign(E, 1)]
    )
    result = env.result()
    assert result.group_completion.tolist() == [5000.0, 2000.0]
    assert result.average_completion == 3500.0
    assert times == [0.0, 0.0, 2000.0, 4000.0]
    assert rewards == [0.0, -4000.0, -2000.0, -1000.0]
    assert SchedulePart(0, E, 0, 4000.0, 4000.0, 5000.0) in result.schedule


@pytest.mark.parametrize("release", ["robot", "coalition"])
def test_hand_computed_three_tasks_under_mininterfere(release):
    # Group 0: A(1000); group 1: B(1000) -> C(2000); two robots. t=0: A -> robot 0, B -> robot 1 (tie on workload,
    # lower id first). t=1000: both free; C gets both: robot 1 is there (works 1000..2000), robot 0 travels 1000
    # then works 2000..3000. Nothing waits on the early robot, so both semantics give the same times.
    from mrta.schedulers import MinInterfere

    inst = Instance(2, (TaskGroup((1000.0,)), TaskGroup((1000.0, 2000.0), ((0, 1),))))
    model = ExecutionModel(release=release, **EXACT)
    result, _ = run_episode(inst, MinInterfere(), model, seed=0)
    assert result.group_completion.tolist() == [1000.0, 3000.0]
    assert result.average_completion == 2000.0 and result.makespan == 3000.0
    assert sorted(result.schedule) == sorted(
        [
            SchedulePart(0, 0, 0, 0.0, 0.0, 1000.0),
            SchedulePart(1, 1, 1, 0.0, 0.0, 1000.0),
            SchedulePart(1, 2, 1, 1000.0, 1000.0, 2000.0),
            SchedulePart(0, 2, 1, 1000.0, 2000.0, 3000.0),
        ]
    )


def test_depot_transfer_and_congestion():
    # One robot pair on a single 4000 task, USL alpha=0.5: each robot takes 4000/2 * 1.5 = 3000, after 500 travel.
    inst = Instance(2, (TaskGroup((4000.0,)),))
    model = ExecutionModel(**{**EXACT, "duration": USLDuration(0.5, 0.0), "depot_transfer_time": 500.0})
    env, _, rewards, _ = play(inst, model, [Assign(0, 2)])
    assert env.result().group_completion.tolist() == [3500.0]
    assert rewards == [-3500.0]


def test_observation_contents():
    env, scripted, _, _ = play(
        TINY, ExecutionModel(release="robot", **EXACT), [Assign(A, 1), Assign(C, 1), Assign(B, 2), Assign(E, 1)]
    )
    first, second, third, fourth = scripted.seen
    assert first.executable.tolist() == [A, C] and first.num_free == 2
    assert first.task_state.tolist() == [EXECUTABLE, WAITING, WAITING, EXECUTABLE]
    assert second.task_state[A] == RUNNING and second.robots_on_task[A] == 1
    assert second.free_robots.tolist() == [1] and second.free_robot_location.tolist() == [-1]
    assert third.executable.tolist() == [B, E]
    assert third.group_done.tolist() == [False, True]
    assert third.free_robot_location.tolist() == [0, 1]
    # At t=3000, B (2 robots, expected end 2000 + 1000 travel + 1000) is half done; robot 0 has left it.
    assert fourth.time == 3000.0
    assert fourth.robots_on_task[B] == 1 and fourth.group_busy.tolist() == [1, 0]
    np.testing.assert_allclose(fourth.remaining_workload, [0.0, 1000.0, 1000.0, 0.0])
    np.testing.assert_allclose(fourth.task_features()[B], [1000.0, 2000.0, 1.0])
    assert fourth.task_state[C] == DONE


def test_parallelism_action_maps_to_a_coalition():
    # At t=2000 both robots are free, robot 0 at group 0, robot 1 at group 1.
    model = ExecutionModel(release="robot", **EXACT)
    env = MRTAEnv(TINY, model)
    env.reset(seed=0)
    env.step(Assign(A, 1))
    obs, *_ = env.step(Assign(C, 1))
    assert obs.time == 2000.0
    assert obs.robots_for_limit(B, 1) == 1 and obs.robots_for_limit(B, 5) == 2
    obs, *_ = env.step(SetParallelism(B, 1))
    assert env.schedule[-1] == SchedulePart(0, B, 0, 2000.0, 2000.0, 4000.0)  # the robot already there
    assert obs.limit_mask(0).tolist() == [False, True]  # p=1 would add nobody to group 0
    with pytest.raises(ValueError, match="assigns no robot"):
        env.step(SetParallelism(E, 1))
    env.step(SetParallelism(E, 2))
    assert env.schedule[-1].robot == 1 and env.schedule[-1].work_start == 3000.0


@pytest.mark.parametrize(
    "action, message",
    [
        (Assign(B, 1), "not executable"),
        (Assign(A, 3), "2 are free"),
        (SetParallelism(A, 3), "outside 1..2"),
        (Assign(99, 1), "not executable"),
    ],
)
def test_infeasible_actions_are_refused(action, message):
    env = MRTAEnv(TINY)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(action)


def test_step_outside_an_episode_is_refused():
    env = MRTAEnv(TINY)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(Assign(A, 1))
    env.reset(seed=0)
    for action in [Assign(A, 1), Assign(C, 1), Assign(B, 2), Assign(E, 1)]:
        env.step(action)
    with pytest.raises(RuntimeError, match="over"):
        env.step(Assign(A, 1))


def test_simultaneous_events_are_applied_before_deciding():
    # Two independent 1000-tasks end at the same time; the next decision must see both robots free.
    inst = Instance(2, (TaskGroup((1000.0, 1000.0, 1000.0), ((0, 2), (1, 2))),))
    env, scripted, _, _ = play(inst, ExecutionModel(**EXACT), [Assign(0, 1), Assign(1, 1), Assign(2, 2)])
    assert scripted.seen[2].time == 1000.0 and scripted.seen[2].num_free == 2
    assert env.result().group_completion.tolist() == [1500.0]


def test_periodic_decisions_wait_for_the_next_tick():
    # decision_interval=1500: robot 0 frees at 2000 (A done) but is only asked at 3000; C's robot frees at 2000 too.
    model = ExecutionModel(**{**EXACT, "decision_interval": 1500.0, "release": "robot"})
    env, scripted, rewards, times = play(TINY, model, [Assign(A, 1), Assign(C, 1), Assign(B, 2), Assign(E, 1)])
    assert times == [0.0, 0.0, 3000.0, 4500.0]
    # B: robot 0 works 3000..4000, robot 1 travels to 4000 and works to 5000; robot 0 waits for the 4500 tick.
    assert env.result().group_completion.tolist() == [5500.0, 2000.0]
    assert sum(rewards) == -(5500.0 + 2000.0)
    assert scripted.seen[2].num_free == 2


def test_events_on_a_tick_are_applied_before_deciding():
    # Both 1000-tasks end exactly on the 1000 tick: the decision there sees both robots free.
    inst = Instance(2, (TaskGroup((1000.0, 1000.0, 1000.0), ((0, 2), (1, 2))),))
    model = ExecutionModel(**{**EXACT, "decision_interval": 1000.0})
    _, scripted, _, times = play(inst, model, [Assign(0, 1), Assign(1, 1), Assign(2, 2)])
    assert times == [0.0, 0.0, 1000.0] and scripted.seen[2].num_free == 2


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("tiny") / "tiny.pt"
    train(TrainConfig(robots=2, groups=2, iterations=1, rollouts=2, validation_instances=1), out, progress=False)
    return out


def test_a_huge_decision_interval_waits_for_its_tick():
    instance = generate_instance(5, 5, 0)
    results = {}
    for interval in (1e11, 1e12):
        model = ExecutionModel(decision_interval=interval)
        results[interval] = run_episode(instance, make_scheduler("mininterfere"), model, seed=0)[0].average_completion
    assert results[1e11] > 1e11 and results[1e12] > 1e12  # each later decision waits for a tick


def test_an_event_just_after_a_tick_cannot_start_its_successor_early():
    instance = Instance(1, (TaskGroup((1000.0000001, 1000.0), ((0, 1),)),))
    model = ExecutionModel(duration=USLDuration(rate=1.0), noise_std=0, depot_transfer_time=0, decision_interval=1000)
    result, _ = run_episode(instance, make_scheduler("mininterfere"), model, seed=0)
    first, second = result.schedule
    assert second.transfer_start >= first.end and second.transfer_start == 2000.0


def test_the_python_api_refuses_misuse_clearly():
    instance = generate_instance(2, 2, 0)
    env = MRTAEnv(instance)
    with pytest.raises(RuntimeError, match="reset"):
        env.result()
    with pytest.raises(RuntimeError, match="reset"):
        _ = env.done
    env.reset(seed=0)
    for action in [(0, 1), None, "Assign(0, 1)"]:
        with pytest.raises(TypeError, match="an action is an Assign or a SetParallelism"):
            env.step(action)
    with pytest.raises(TypeError, match="needs an Instance"):
        MRTAEnv(None)
    with pytest.raises(TypeError, match="ExecutionModel"):
        MRTAEnv(instance, model={"noise_std": 0})
    with pytest.raises(InstanceError, match="group 0 is a list, not a TaskGroup"):
        Instance(2, ([1, 2],))
    with pytest.raises(InstanceError, match=r"edge \(0, 1, 2\) is not a pair"):
        TaskGroup((1.0, 2.0), ((0, 1, 2),))
    with pytest.raises(InstanceError, match="workload '5' is not a number"):
        TaskGroup(("5",))
    with pytest.raises(ValueError, match="alpha must be finite"):
        USLDuration(alpha=math.nan)
    assert Assign(np.int64(1), np.int32(2)) == Assign(1, 2)  # numpy integers are integers


@pytest.mark.parametrize(
    "make, error, message",
    [
        (lambda: Assign(0, 0), ValueError, "Assign.robots must be at least 1"),
        (lambda: SetParallelism(0, 0), ValueError, "SetParallelism.limit must be at least 1"),
        (lambda: Assign(-1, 1), ValueError, "Assign.task must be at least 0"),
        (lambda: Assign(0, 1.7), TypeError, "Assign.robots must be an integer, got float"),
        (lambda: Assign(0.9, 1), TypeError, "Assign.task must be an integer, got float"),
        (lambda: Assign("0", 1), TypeError, "Assign.task must be an integer, got str"),
        (lambda: SetParallelism(0, True), TypeError, "SetParallelism.limit must be an integer, got bool"),
    ],
)
def test_malformed_actions_are_refused_at_construction(make, error, message):
    with pytest.raises(error, match=message):
        make()


# --------------------------------------------------------------------------- 2. the simulator and the bounds
def test_a_huge_interval_still_decides_only_at_ticks():
    instance = generate_instance(5, 5, 0)
    for interval in (1e11, 1e12):
        result, _ = run_episode(instance, make_scheduler("mininterfere"), ExecutionModel(decision_interval=interval))
        starts = {p.transfer_start for p in result.schedule}
        assert all(s % interval == 0 for s in starts) and max(starts) >= interval


def test_tiny_workloads_give_finite_observations():
    instance = Instance(2, (TaskGroup((1e-300, 1e-300), ((0, 1),)), TaskGroup((5000.0,))))
    env = MRTAEnv(instance, ExecutionModel(noise_std=0.0, depot_transfer_time=0.0, decision_interval=0.0))
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step(SetParallelism(2, 1))  # the long task first: the tiny ones run while it does
    obs, *_ = env.step(SetParallelism(0, 2))
    assert np.isfinite(obs.remaining_workload).all()
    gym = MRTAGymEnv(instance=instance, model=ExecutionModel(noise_std=0.0))
    observation, _ = gym.reset(seed=0)
    while True:
        mask = gym.action_masks()
        task = int(np.flatnonzero(mask[: gym.max_tasks])[0])
        observation, _, done, _, _ = gym.step(np.array([task, 0]))
        assert gym.observation_space.contains(observation)
        if done:
            break


def test_running_tasks_with_a_span_of_zero_are_over():
    env = MRTAEnv(Instance(1, (TaskGroup((1e-300,)),)), ExecutionModel(noise_std=0.0, depot_transfer_time=0.0))
    obs, _ = env.reset(seed=0)
    env.step(SetParallelism(0, 1))
    assert env._state.task_state[0] != RUNNING or np.isfinite(env._observation().remaining_workload).all()
