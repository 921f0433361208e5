"""The rollout search (ours): its candidates and its common random numbers with noise (its guarantee without noise
is tested beside the lookahead's, in test_strong.py)."""

import pytest

from mrta.evaluate import evaluate
from mrta.execution import ExecutionModel
from mrta.generate import generate_instance
from mrta.schedulers import NominalRollout, Rollout, ShortestRemainingWork, make_scheduler
from mrta.sim import MRTAEnv


def observation_with_choices(robots=4, groups=3, seed=2):
    env = MRTAEnv(generate_instance(robots, groups, seed), ExecutionModel().nominal())
    return env.reset(seed=0)[0]


def test_the_rules_own_choice_comes_first_and_the_budget_caps_the_candidates():
    obs = observation_with_choices()
    rule = ShortestRemainingWork().act(obs)
    options = Rollout(tasks=3, sizes=1).candidates(obs)
    assert options[0] == rule and len(options) == len(set(options)) > 3
    assert all(1 <= a.robots <= obs.num_free and a.task in obs.executable for a in options)
    assert len(Rollout(tasks=3, sizes=1, budget=2).candidates(obs)) == 2
    assert len(Rollout(tasks=3, sizes=1, samples=4, budget=8).candidates(obs)) == 2  # 2 candidates x 4 samples
    with pytest.raises(ValueError, match="tasks must be an integer of at least 1"):
        Rollout(tasks=0)
    with pytest.raises(ValueError, match="samples must be"):
        Rollout(samples=-1)
    assert isinstance(make_scheduler("rollout"), Rollout)


def test_with_noise_the_samples_come_from_the_schedulers_seed():
    instances = [generate_instance(3, 2, s) for s in range(2)]
    method = {"mc": lambda: Rollout(tasks=2, sizes=1, samples=2)}
    first, again = (evaluate(method, instances, workers=1) for _ in range(2))
    assert [r.average_completion for r in first] == [r.average_completion for r in again]


def test_the_nominal_rollout_plans_on_the_nominal_copy_under_noise():
    """The DAgger teacher: under noise it chooses as Rollout(samples=0) does, whatever its seed."""
    instance = generate_instance(4, 3, 5)
    env = MRTAEnv(instance, ExecutionModel())
    obs, _ = env.reset(seed=3)
    for _ in range(4):
        teacher, nominal = make_scheduler("rollout_nominal"), Rollout(samples=0)
        teacher.reset(instance, 1)
        nominal.reset(instance, 2)
        action = teacher.act(obs)
        assert action == nominal.act(obs)
        obs, _, done, _, _ = env.step(action)
    assert isinstance(teacher, NominalRollout) and teacher.samples == 0
