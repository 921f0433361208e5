from __future__ import annotations

import pytest
import torch

from mrta.evaluate import run_episode
from mrta.execution import ExecutionModel
from mrta.generate import generate_instance
from mrta.nn.policy import PolicyConfig, SchedulingPolicy
from mrta.nn.scheduler import PolicyScheduler
from mrta.nn.search import PolicySearch

TINY = PolicyConfig(embed_channels=8, hidden_channels=8)


def tiny_policy(seed: int = 0) -> SchedulingPolicy:
    """Random weights from a fixed seed, not from whatever torch's global generator holds after the tests a worker
    ran before: the greedy policy and the search may break a near tie apart, so the weights must be the same."""
    torch.manual_seed(seed)
    return SchedulingPolicy(TINY)


@pytest.mark.parametrize("seed", range(4))
def test_without_noise_the_search_is_never_worse_than_the_greedy_policy(seed):
    """Fortified: the greedy continuation is a candidate and the best plan is kept, so the search's schedule is at
    most the greedy policy's, whatever the (here random) weights."""
    instance = generate_instance(3, 3, seed)
    model = ExecutionModel().nominal()
    policy = tiny_policy()
    greedy, _ = run_episode(instance, PolicyScheduler(policy), model, seed=0)
    for search in (PolicySearch(policy, width=3), PolicySearch(policy, width=1, samples=4)):
        found, _ = run_episode(instance, search, model, seed=0)
        assert found.average_completion <= greedy.average_completion + 1e-9


def test_one_candidate_and_no_samples_is_the_greedy_policy():
    instance = generate_instance(3, 3, 1)
    policy = tiny_policy()
    for model in (ExecutionModel().nominal(), ExecutionModel()):
        greedy, _ = run_episode(instance, PolicyScheduler(policy), model, seed=3)
        alone, _ = run_episode(instance, PolicySearch(policy, width=1), model, seed=3)
        assert alone.schedule == greedy.schedule


def test_under_noise_the_search_plays_legal_episodes_the_same_for_the_same_seed():
    instance = generate_instance(3, 3, 2)
    policy = tiny_policy()
    runs = [run_episode(instance, PolicySearch(policy, width=2, samples=2), ExecutionModel(), seed=5)[0]
            for _ in range(2)]  # fmt: skip
    assert runs[0].schedule == runs[1].schedule and runs[0].decisions == instance.num_tasks


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="width must be an integer of at least 1"):
        PolicySearch(SchedulingPolicy(TINY), width=0)
    with pytest.raises(ValueError, match="samples must be an integer of at least 0"):
        PolicySearch(SchedulingPolicy(TINY), samples=-1)
