import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mrta.gym  # noqa: F401  (registers mrta/MRTA-v0)
from mrta.execution import ExecutionModel
from mrta.generate import generate_instance
from mrta.gym import PADDING, MRTAGymEnv
from mrta.sim import EXECUTABLE


def masked_random_episode(env, rng):
    obs, info = env.reset(seed=3)
    done, steps, total = False, 0, 0.0
    while not done:
        tasks = np.flatnonzero(info["action_mask"][: env.unwrapped.max_tasks])
        task = int(rng.choice(tasks))
        p = int(rng.choice(np.flatnonzero(env.unwrapped.limit_mask(task))))
        obs, reward, done, truncated, info = env.step(np.array([task, p]))
        assert not info["invalid_action"] and not truncated
        steps, total = steps + 1, total + reward
    return steps, total, info


def test_check_env_passes_for_the_generator_and_a_fixed_instance():
    check_env(MRTAGymEnv(robots=3, groups=2, seed=0), skip_render_check=True)
    check_env(MRTAGymEnv(instance=generate_instance(4, 3, 1)), skip_render_check=True)


def test_make_runs_a_masked_random_episode_whose_return_is_the_objective():
    env = gymnasium.make("mrta/MRTA-v0", robots=5, groups=4, seed=0)
    steps, total, info = masked_random_episode(env, np.random.default_rng(0))
    core = env.unwrapped.core
    assert steps == core.instance.num_tasks
    # undiscounted return = minus the sum of group completion times
    assert total == pytest.approx(-info["average_completion"] * core.instance.num_groups)
    env.close()


def test_observation_is_padded_as_documented():
    env = MRTAGymEnv(robots=4, groups=3)
    obs, info = env.reset(seed=1)
    core = env.core
    n = core.instance.num_tasks
    assert obs["task_state"].shape == (3 * 15,) and (obs["task_state"][n:] == PADDING).all()
    assert (obs["task_group"][n:] == 3).all() and obs["task_group"][:n].tolist() == core.instance.task_group.tolist()
    edges = core.instance.edge_index.T
    assert obs["num_edges"] == len(edges) and obs["edges"][: len(edges)].tolist() == edges.tolist()
    assert obs["executable"].sum() == (obs["task_state"] == EXECUTABLE).sum() and obs["free_robots"] == 4
    assert env.observation_space.contains(obs)


def test_infeasible_actions_are_mapped_to_a_feasible_one_and_flagged():
    env = MRTAGymEnv(instance=generate_instance(3, 2, 2), model=ExecutionModel(noise_std=0.0))
    obs, _ = env.reset(seed=0)
    waiting = int(np.flatnonzero(obs["task_state"] == 0)[0])
    first_executable = int(np.flatnonzero(obs["executable"])[0])
    obs, _, _, _, info = env.step(np.array([waiting, 0]))
    assert info["invalid_action"]
    assert obs["robots_on_task"][first_executable] == 1  # the lowest executable task, with one robot
    obs, _, _, _, info = env.step(np.array([int(np.flatnonzero(obs["executable"])[0]), 2]))
    assert not info["invalid_action"]


def test_seeding_follows_gymnasium():
    a, b = MRTAGymEnv(robots=3, groups=3), MRTAGymEnv(robots=3, groups=3)
    first, _ = a.reset(seed=7)
    again, _ = b.reset(seed=7)
    assert all(np.array_equal(first[k], again[k]) for k in first)
    other, _ = a.reset(seed=8)
    assert not np.array_equal(first["workload"], other["workload"])
    with pytest.raises(ValueError, match="robots and groups"):
        MRTAGymEnv()
    with pytest.raises(RuntimeError, match="reset"):
        MRTAGymEnv(robots=2, groups=2).step(np.array([0, 0]))
