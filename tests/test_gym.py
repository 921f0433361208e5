from __future__ import annotations

import math
import subprocess
import sys
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mrta.gym  # noqa: F401  (registers mrta/MRTA-v0)
from mrta.evaluate import evaluate
from mrta.execution import ExecutionModel
from mrta.generate import generate_instance
from mrta.gym import PADDING, MRTAGymEnv
from mrta.sim import EXECUTABLE, SetParallelism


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


def test_check_env_passes_without_a_warning_for_the_generator_and_a_fixed_instance():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # check_env warns on infinite bounds, dtypes, and determinism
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
        MRTAGymEnv(robots=2)  # one of the two (neither: the default scale)
    with pytest.raises(RuntimeError, match="reset"):
        MRTAGymEnv(robots=2, groups=2).step(np.array([0, 0]))


def flat_env(**kwargs):
    return MRTAGymEnv(robots=4, groups=3, actions="flat", **kwargs)


def test_the_flat_mask_is_exact_in_every_state_of_masked_random_episodes():
    env, rng = flat_env(), np.random.default_rng(0)
    checked = 0
    for episode in range(5):
        obs, info = env.reset(seed=episode)
        done = False
        while not done:
            mask = env.action_masks()
            assert np.array_equal(mask, info["action_mask"]) and mask.shape == (env.max_tasks * 4,)
            for action in range(len(mask)):  # unmasked exactly when the env takes it as it is
                assert mask[action] == (not env.encoding.decode(np.array([action]), env._obs)[2])
            checked += 1
            obs, _, done, _, info = env.step(np.int64(rng.choice(np.flatnonzero(mask))))
            assert not info["invalid_action"]
    assert checked > 50


def test_a_flat_action_is_task_times_robots_plus_p_minus_one():
    env = MRTAGymEnv(instance=generate_instance(4, 2, 5), actions="flat", model=ExecutionModel(noise_std=0.0))
    obs, _ = env.reset(seed=0)
    task = int(np.flatnonzero(obs["executable"])[0])
    obs, _, _, _, info = env.step(np.int64(task * 4 + 2))  # p = 3: three robots
    assert not info["invalid_action"] and obs["robots_on_task"][task] == 3
    assert gymnasium.make("mrta/MRTAFlat-v0", robots=4, groups=2).action_space == gymnasium.spaces.Discrete(2 * 15 * 4)


def test_check_env_passes_for_the_flat_normalized_env_and_its_observations_lie_in_0_1():
    check_env(flat_env(observation="normalized", seed=0), skip_render_check=True)
    env = flat_env(observation="normalized")
    obs, _ = env.reset(seed=2)
    for _ in range(6):
        for key in ("workload", "remaining_workload", "robots_on_task", "free_robots", "group_busy", "time"):
            assert obs[key].dtype == np.float32 and (obs[key] >= 0).all() and (obs[key] <= 1).all(), key
        assert env.observation_space.contains(obs)
        obs, *_ = env.step(np.int64(np.flatnonzero(env.action_masks())[0]))


def test_a_fixed_instance_gets_the_generators_padding_and_reset_honours_an_instance_option():
    generator_env = MRTAGymEnv(robots=4, groups=3)
    small = generate_instance(4, 2, 8)
    fixed = MRTAGymEnv(instance=generate_instance(4, 3, 9))
    assert fixed.observation_space == generator_env.observation_space
    obs, _ = generator_env.reset(seed=0, options={"instance": small})
    assert generator_env.core.instance is small and generator_env.observation_space.contains(obs)
    assert (obs["task_state"][small.num_tasks :] == PADDING).all() and obs["group_busy"][2] == 0
    again, _ = generator_env.reset(seed=0)
    assert generator_env.core.instance is not small  # an option holds for its episode only
    with pytest.raises(ValueError, match="unknown option.*'horizon'"):
        generator_env.reset(options={"horizon": 3})
    with pytest.raises(ValueError, match="options\\['instance'\\].*5 robots where the env has 4"):
        generator_env.reset(options={"instance": generate_instance(5, 2, 8)})
    with pytest.raises(ValueError, match="instance: .* more than max_tasks=3"):
        MRTAGymEnv(instance=small, max_tasks=3)


def test_render_modes_and_no_warning_when_a_vector_env_asks_for_rgb_array():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # make_vec_env passes render_mode="rgb_array"
        env = gymnasium.make("mrta/MRTAFlat-v0", robots=3, groups=2, render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.int64(np.flatnonzero(env.unwrapped.action_masks())[0]))
    image = env.render()
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3
    text = MRTAGymEnv(robots=3, groups=2, render_mode="ansi")
    text.reset(seed=0)
    assert text.render().startswith("t=0.0 free robots 3/3")
    with pytest.raises(ValueError, match="render_mode"):
        MRTAGymEnv(robots=3, groups=2, render_mode="human")


def test_a_gym_agent_is_scored_by_the_harness_like_the_scheduler_it_imitates():
    from mrta.gym import GymAgent
    from mrta.schedulers import Scheduler

    env = flat_env()

    def first_unmasked(observation, action_masks, deterministic=True):
        return np.flatnonzero(action_masks)[0], None

    class LowestTaskOneMore(Scheduler):
        def act(self, obs):
            task = int(obs.executable[0])
            return SetParallelism(task, int(obs.group_busy[obs.instance.task_group[task]]) + 1)

    agent = GymAgent(first_unmasked, env, name="first")
    instances = [generate_instance(4, 3, s) for s in range(3)]
    rows = evaluate({"agent": agent, "rule": LowestTaskOneMore()}, instances, workers=1)
    by = {m: [r.average_completion for r in rows if r.method == m] for m in ("agent", "rule")}
    assert by["agent"] == by["rule"] and agent.repaired == 0 and agent.decisions > 0
    with pytest.raises(ValueError, match="first: the instance does not fit"):
        evaluate({"agent": agent}, [generate_instance(5, 3, 0)], workers=1)


@pytest.mark.slow
@pytest.mark.parametrize(
    "imports, env_id",
    [
        ("import mrta.gym, gymnasium", "mrta/MRTAFlat-v0"),
        ("import gymnasium, mrta.gym", "mrta/MRTAFlat-v0"),
        ("import gymnasium", "mrta.gym:mrta/MRTAFlat-v0"),  # Gymnasium imports the package itself
    ],
)
def test_the_environments_are_registered_by_the_package(imports, env_id):
    made = f"print(gymnasium.make({env_id!r}, robots=3, groups=2).spec.id)"
    out = subprocess.run([sys.executable, "-c", f"{imports}; {made}"], capture_output=True, text=True)
    assert out.stdout.strip() == "mrta/MRTAFlat-v0", out.stderr
    # ... and import mrta alone, or its command line, does not load Gymnasium (the CLI's start does not wait)
    alone = "import sys, mrta, mrta.cli; print('gymnasium' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", alone], capture_output=True, text=True).stdout.strip() == "False"


@pytest.mark.parametrize(
    "kwargs, error, needle",
    [
        (dict(reward_scale=math.nan), ValueError, "reward_scale must be finite and positive"),
        (dict(reward_scale="big"), TypeError, "reward_scale must be a number"),
        (dict(reward_scale=-1.0), ValueError, "reward_scale"),
        (dict(groups=10**6), ValueError, "groups must be an integer from 1 to"),
        (dict(groups=10_000, robots=100), ValueError, "task-robot pairs"),
        (dict(robots=0), ValueError, "robots must be an integer"),
    ],
)
def test_the_gym_env_refuses_bad_arguments_by_name(kwargs, error, needle):
    with pytest.raises(error, match=needle):
        MRTAGymEnv(**{"robots": 2, "groups": 2, **kwargs})


def test_the_gym_limit_mask_names_a_task_out_of_range():
    env = MRTAGymEnv(robots=2, groups=2, seed=0)
    env.reset()
    with pytest.raises(ValueError, match=r"limit_mask: task 1000000 is outside"):
        env.limit_mask(10**6)
    with pytest.raises(TypeError, match="limit_mask: task must be an integer"):
        env.limit_mask(1.5)


def test_the_registered_env_makes_with_no_argument_at_the_default_scale():
    import gymnasium

    from mrta.gym import DEFAULT_SCALE

    env = gymnasium.make("mrta/MRTA-v0")
    assert (env.unwrapped.num_robots, env.unwrapped.num_groups) == DEFAULT_SCALE
    env.reset(seed=0)
