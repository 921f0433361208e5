"""The branch and bound as a scheduler (the exact teacher): the search from a state mid-episode, and the episodes it
plays, against brute force on tiny noise-free cases."""

from __future__ import annotations

import math

import pytest

from mrta.evaluate import run_episode
from mrta.exact import branch_and_bound
from mrta.exact.brute import brute_force, sweep_case
from mrta.exact.replan import ExactReplanning
from mrta.exact.search import search_from
from mrta.execution import ExecutionModel
from mrta.generate import generate_instance
from mrta.schedulers import make_scheduler
from mrta.sim import MRTAEnv

NOISE_FREE_CASES = [i for i in range(40) if sweep_case(i)[1].noise_std == 0 and sweep_case(i)[0].num_tasks <= 9][:10]


def _played(instance, model, scheduler, seed=0):
    """The episode ``scheduler`` plays, and each decision's search value (``nan`` where it did not search)."""
    scheduler.reset(instance, seed)
    env = MRTAEnv(instance, model, record_schedule=False)
    obs, _ = env.reset(seed=seed)
    values = []
    while not env.done:
        action = scheduler.act(obs)
        values.append(math.nan if scheduler.last is None else scheduler.last.objective)
        obs, _, _, _, _ = env.step(action)
    return float(env.group_completion.mean()), values


@pytest.mark.parametrize("case", NOISE_FREE_CASES)
def test_replanning_with_every_search_ended_plays_the_optimum_and_each_search_sees_it(case):
    """With every decision's search ended, the episode is the brute force's optimum, and the search from every state
    on the way values the rest of the episode at it: the search from mid-episode states is exact (the groups the
    copy saw finish are not counted, on both sides)."""
    instance, model, seed, _ = sweep_case(case)
    optimum, _ = brute_force(instance, model, seed)
    teacher = ExactReplanning(nodes=10**7)
    played, values = _played(instance, model, teacher, seed)
    assert teacher.proven == teacher.decided
    assert played == pytest.approx(optimum, rel=1e-9)
    env = MRTAEnv(instance, model, record_schedule=False)
    env.reset(seed=seed)
    whole = search_from(env, nodes=10**7)
    assert whole.objective == pytest.approx(branch_and_bound(instance, model, seed, nodes=10**7).objective, rel=1e-12)
    assert values[0] != values[0] or values[0] == pytest.approx(optimum, rel=1e-9)


def test_a_stopped_search_is_never_worse_than_the_rollout_search_nor_than_its_first_plan():
    """A search stopped by its budget keeps its incumbents (the rollout search's episode, the last plan's rest), so
    the episode is no worse than the rollout search's, nor than what its first decision planned (seed 7: searches
    that did not carry the plan's rest played 0.14% above it)."""
    model = ExecutionModel().nominal()
    for seed in (0, 7):
        instance = generate_instance(3, 3, (9_137, seed))
        rollout = run_episode(instance, make_scheduler("rollout_nominal"), model)[0].average_completion
        teacher = ExactReplanning(nodes=2000)
        played, values = _played(instance, model, teacher)
        first = next(v for v in values if v == v)
        assert played <= rollout * (1 + 1e-12)
        assert played <= first * (1 + 1e-12)


def test_the_budget_is_checked():
    for nodes in (0, -3, 2.5, True):
        with pytest.raises(ValueError, match="nodes"):
            ExactReplanning(nodes)
