"""The simulator: hand-computed episodes under both release semantics, and invariants."""

import numpy as np
import pytest
from conftest import Scripted

from mrta.evaluate import run_episode
from mrta.execution import ExecutionModel, USLDuration
from mrta.instance import Instance, TaskGroup
from mrta.sim import DONE, EXECUTABLE, RUNNING, WAITING, Assign, MRTAEnv, SchedulePart, SetParallelism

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
