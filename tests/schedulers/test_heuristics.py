from collections import Counter
from dataclasses import replace

import numpy as np
import pytest

from mrta.evaluate import run_episode
from mrta.execution import ExecutionModel, USLDuration
from mrta.instance import Instance, TaskGroup
from mrta.schedulers import GreedyConstructive, MinInterfere, RandomScheduler, make_scheduler
from mrta.sim import Assign, MRTAEnv

EXACT = ExecutionModel(duration=USLDuration(0.0, 0.0), noise_std=0.0, depot_transfer_time=0.0, decision_interval=0.0)


def first_observation(instance, model=EXACT):
    return MRTAEnv(instance, model).reset(seed=0)[0]


def test_mininterfere_spreads_robots_evenly():
    # 7 robots, 3 independent tasks: shares 3, 2, 2, largest workload first.
    inst = Instance(7, (TaskGroup((1000.0, 3000.0, 2000.0)),))
    env = MRTAEnv(inst, EXACT)
    obs, _ = env.reset(seed=0)
    shares = {}
    scheduler = MinInterfere()
    while obs.executable.size and obs.num_free:
        action = scheduler.act(obs)
        shares[action.task] = action.robots
        obs, *_ = env.step(action)
    assert shares == {1: 3, 2: 2, 0: 2}


def test_mininterfere_starts_as_many_tasks_as_robots():
    inst = Instance(2, (TaskGroup((1000.0, 3000.0, 2000.0)),))
    result, _ = run_episode(inst, MinInterfere(), EXACT)
    first_parts = [p for p in result.schedule if p.transfer_start == 0.0]
    assert sorted(p.task for p in first_parts) == [1, 2] and len(first_parts) == 2


def test_random_gives_all_free_robots_to_an_executable_task():
    inst = Instance(4, (TaskGroup((1000.0, 3000.0), ((0, 1),)), TaskGroup((2000.0,))))
    obs = first_observation(inst)
    scheduler = RandomScheduler()
    scheduler.reset(inst, seed=0)
    picks = Counter()
    for _ in range(200):
        action = scheduler.act(obs)
        assert action.robots == 4 and action.task in (0, 2)
        picks[action.task] += 1
    assert picks[0] > 50 and picks[2] > 50


def test_random_is_seeded():
    inst = Instance(3, tuple(TaskGroup((1000.0 * (i + 1),)) for i in range(6)))
    obs = first_observation(inst)

    def picks(seed):
        s = RandomScheduler()
        s.reset(inst, seed)
        return [s.act(obs).task for _ in range(20)]

    assert picks(1) == picks(1) and picks(1) != picks(2)


def test_gch_prefers_the_smallest_increase_of_the_objective():
    # Group 0 has a long task running (expected end 10000); its short executable task fits inside it
    # (increase 0), while a fresh group's task would add its whole end time.
    inst = Instance(2, (TaskGroup((10000.0, 1000.0)), TaskGroup((500.0,))))
    env = MRTAEnv(inst, replace(EXACT, transfer_time=1000.0))
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step(Assign(0, 1))
    action = GreedyConstructive().act(obs)
    assert action == Assign(1, 1)


def test_gch_breaks_ties_by_earliest_end():
    # Two fresh groups: the increase is each task's end, so the shorter task wins.
    inst = Instance(2, (TaskGroup((3000.0,)), TaskGroup((2000.0,))))
    assert GreedyConstructive().act(first_observation(inst)) == Assign(1, 2)


def test_gch_counts_travel_time():
    # Group 0: task 0 (800). Group 1: task 1 (100) -> task 2 (1000). The robot does task 1 first and is at group 1
    # at t=100. Task 2: end 1100, increase 1100 - 100 = 1000. Task 0: end 100 + 1000 travel + 800 = 1900, all of
    # it an increase; without the travel it would be 900 and win.
    inst = Instance(1, (TaskGroup((800.0,)), TaskGroup((100.0, 1000.0), ((0, 1),))))
    env = MRTAEnv(inst, replace(EXACT, transfer_time=1000.0))
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step(Assign(1, 1))
    assert GreedyConstructive().act(obs) == Assign(2, 1)
    no_travel = replace(EXACT, transfer_time=0.0)
    env = MRTAEnv(inst, no_travel)
    env.reset(seed=0)
    obs, *_ = env.step(Assign(1, 1))
    assert GreedyConstructive().act(obs) == Assign(0, 1)


def test_registry():
    assert isinstance(make_scheduler("gch"), GreedyConstructive)
    with pytest.raises(ValueError, match="unknown method 'best'"):
        make_scheduler("best")


def test_gch_uses_the_nominal_model_only():
    # Hidden congestion must not change GCH's choices at the first decision.
    inst = Instance(3, (TaskGroup((3000.0, 2000.0)), TaskGroup((2500.0,))))
    a = GreedyConstructive().act(first_observation(inst, ExecutionModel(congestion_spread=0.0)))
    b = GreedyConstructive().act(first_observation(inst, ExecutionModel(congestion_spread=1.0)))
    assert a == b
    assert np.isfinite(first_observation(inst).remaining_workload).all()
