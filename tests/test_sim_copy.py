"""MRTAEnv.from_observation, the search's copy of a state: exact without noise, a conditioned sample with it."""

import copy
from dataclasses import replace

import numpy as np
import pytest

from mrta.execution import ExecutionModel
from mrta.generate import GeneratorConfig, generate_instance, instance_set
from mrta.schedulers import GreedyConstructive, MinInterfere, ShortestRemainingWork, make_scheduler
from mrta.sim import RUNNING, MRTAEnv

NOISE_FREE = replace(ExecutionModel(), noise_std=0.0)
MODELS = {
    "calibrated without noise": NOISE_FREE,
    "event-driven": replace(NOISE_FREE, decision_interval=0.0),
    "coalition release": replace(NOISE_FREE, release="coalition"),
    "coalition release, event-driven": replace(NOISE_FREE, release="coalition", decision_interval=0.0),
}


def continue_with(env, obs, rule):
    done = env.done
    while not done:
        obs, _, done, _, _ = env.step(rule.act(obs))
    return env.group_completion


@pytest.mark.parametrize("name", MODELS)
def test_the_nominal_copy_continues_exactly_as_the_episode_at_every_state(name):
    model, states = MODELS[name], 0
    for seed in range(10):
        instance = generate_instance(4 + seed % 3, 3 + seed % 2, seed, GeneratorConfig(max_tasks=8))
        rule = [ShortestRemainingWork(), GreedyConstructive(), MinInterfere()][seed % 3]  # varied coalitions
        env = MRTAEnv(instance, model, record_schedule=False)
        obs, _ = env.reset(seed=seed)
        while not env.done:
            unfinished = ~obs.group_done
            real = continue_with(copy.deepcopy(env), obs, ShortestRemainingWork())
            search = continue_with(MRTAEnv.from_observation(obs), obs, ShortestRemainingWork())
            assert np.array_equal(search[unfinished], real[unfinished]), (seed, env.decisions)
            states += 1
            obs, *_ = env.step(rule.act(obs))
    assert states > 150


def pending_ends(env):
    """When the copy's pending parts end, ascending."""
    ends = env._state.event_end
    return sorted(ends[np.isfinite(ends)].tolist())


def test_the_sampled_copy_draws_running_parts_beyond_what_has_elapsed():
    model = ExecutionModel(noise_std=3000.0)
    instance = generate_instance(6, 4, 1)
    env = MRTAEnv(instance, model, record_schedule=False)
    obs, _ = env.reset(seed=0)
    rule = ShortestRemainingWork()
    for _ in range(8):
        obs, *_ = env.step(rule.act(obs))
    running = np.flatnonzero((obs.robot_task >= 0) & np.isfinite(obs.robot_expected_end))
    assert len(running) and (obs.task_state[obs.robot_task[running]] == RUNNING).all()
    ends = []
    for seed in range(200):
        sample = MRTAEnv.from_observation(obs, rng=np.random.default_rng(seed))
        ends.append(pending_ends(sample))
        assert min(ends[-1]) >= obs.time
    ends = np.array(ends)
    assert ends.std(axis=0).max() > 100  # the noise law, not the nominal end
    same = [pending_ends(MRTAEnv.from_observation(obs, rng=np.random.default_rng(5))) for _ in range(2)]
    assert same[0] == same[1]  # a seed fixes the sample: common random numbers across candidates


def test_a_conditioned_time_is_never_below_what_has_elapsed():
    model = ExecutionModel(noise_std=1000.0)
    for elapsed in (-50.0, 0.0, 2000.0, 9000.0):
        times = [model.time_given_elapsed(3000.0, elapsed, u) for u in np.linspace(0, 1, 101)]
        assert min(times) >= max(elapsed, 0.05 * 3000.0) and np.all(np.diff(times) >= 0)
    assert ExecutionModel(noise_std=0.0).time_given_elapsed(3000.0, 5000.0, 0.5) == 3000.0


def test_a_copy_continues_as_the_episode_itself_and_leaves_it_untouched():
    instance = instance_set("test", 3, 3, size=1)[0]
    env, rule = MRTAEnv(instance, ExecutionModel(), record_schedule=False), make_scheduler("srpt")
    rule.reset(instance, 0)
    obs, _ = env.reset(seed=7)
    for _ in range(3):
        obs, *_ = env.step(rule.act(obs))
    time, fork = env.time, env.copy()
    assert fork.instance is env.instance and fork.model is env.model
    done, forked_obs = False, obs
    while not done:
        forked_obs, _, done, _, _ = fork.step(rule.act(forked_obs))
    assert env.time == time and not env.done  # the original has not moved
    while not env.done:
        obs, *_ = env.step(rule.act(obs))
    np.testing.assert_array_equal(fork.group_completion, env.group_completion)  # the same future draws
