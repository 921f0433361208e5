"""The strong classical schedulers (our additions): their rules on hand-made cases, and rollout's guarantee."""

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mrta.evaluate import run_episode
from mrta.execution import ExecutionModel, USLDuration
from mrta.generate import GeneratorConfig, generate_instance, instance_set
from mrta.instance import Instance, TaskGroup
from mrta.nominal import NominalTables
from mrta.schedulers import (
    SCHEDULERS,
    DeepRollout,
    Lookahead,
    Rollout,
    ShortestCriticalPath,
    ShortestRemainingWork,
    describe,
    make_scheduler,
)
from mrta.schedulers.priority import coalition_sizes
from mrta.sim import Assign, MRTAEnv

# rate 1, no congestion unless asked, no noise, no travel, event-driven: times are workloads.
EXACT = ExecutionModel(duration=USLDuration(0.0, 0.0), noise_std=0.0, depot_transfer_time=0.0, decision_interval=0.0)


def first_observation(instance, model=EXACT):
    return MRTAEnv(instance, model).reset(seed=0)[0]


# Group 0: one long task (work 9000, path 9000). Group 1: a chain of three tasks of 2000 (work 6000... no:
# 3 x 3500 = 10500, path 10500). Group 2: four parallel tasks of 2000 (work 8000, path 2000).
THREE = Instance(
    1,
    (
        TaskGroup((9000.0,)),
        TaskGroup((3500.0, 3500.0, 3500.0), ((0, 1), (1, 2))),
        TaskGroup((2000.0, 2000.0, 2000.0, 2000.0)),
    ),
)


def test_srpt_starts_the_group_with_the_least_remaining_work():
    assert ShortestRemainingWork().act(first_observation(THREE)) == Assign(4, 1)  # group 2 (8000), lowest id


def test_cpath_starts_the_group_with_the_shortest_critical_path():
    obs = first_observation(replace(THREE, groups=THREE.groups[:2]))  # 9000 of work and path against 10500
    assert ShortestCriticalPath().act(obs) == Assign(0, 1)
    obs = first_observation(THREE)
    assert ShortestCriticalPath().act(obs).task in (4, 5, 6, 7)  # path 2000 goes first, though its work is 8000


def test_within_a_group_the_longest_tail_goes_first():
    # 0 -> 1 (tail of 0: 2000 + 5000), and an independent task 2 of 6000: task 0 has the longer tail.
    inst = Instance(1, (TaskGroup((2000.0, 5000.0, 6000.0), ((0, 1),)),))
    assert ShortestRemainingWork().act(first_observation(inst)) == Assign(0, 1)


def test_a_free_robot_on_the_spot_is_used_there():
    # After group 0's first task, the robot stands at group 0; group 1 has slightly less work, but a robot
    # from elsewhere would first travel 1000: locality keeps it at group 0 within 5 transfers' worth of work.
    inst = Instance(1, (TaskGroup((1000.0, 3000.0), ((0, 1),)), TaskGroup((2500.0,))))
    model = replace(EXACT, transfer_time=1000.0)
    env = MRTAEnv(inst, model)
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step(Assign(0, 1))
    assert ShortestRemainingWork().act(obs) == Assign(1, 1)
    assert ShortestRemainingWork(locality_weight=0.0).act(obs) == Assign(2, 1)


def test_spare_robots_join_where_they_add_most_speed_up():
    # beta = 0.1: speed-up of k robots k / (1 + 0.1 k (k - 1)): 1, 1.667, 1.875, 1.82; marginal 0.667 then
    # 0.208. With 5 robots and 2 tasks, one spare joins (0.667 >= 0.5), the next would add 0.208 < 0.5.
    inst = Instance(5, (TaskGroup((4000.0, 3000.0)),))
    model = replace(EXACT, duration=USLDuration(0.0, 0.1))
    tables = NominalTables.of(inst, model)
    assert coalition_sizes(np.array([0, 1]), 5, tables, 0.5).tolist() == [2, 2]
    assert coalition_sizes(np.array([0, 1]), 5, tables, 0.2).tolist() == [3, 2]
    assert coalition_sizes(np.array([0, 1]), 2, tables, 0.5).tolist() == [1, 1]
    assert ShortestRemainingWork().act(first_observation(inst, model)) == Assign(0, 2)


def test_decisions_of_one_epoch_follow_one_plan():
    inst = Instance(5, (TaskGroup((4000.0, 3000.0)),))
    model = replace(EXACT, duration=USLDuration(0.0, 0.1))
    env = MRTAEnv(inst, model)
    obs, _ = env.reset(seed=0)
    first = ShortestRemainingWork().act(obs)
    obs, *_ = env.step(first)
    assert (first, ShortestRemainingWork().act(obs)) == (Assign(0, 2), Assign(1, 2))


@pytest.mark.parametrize("method", ["srpt", "cpath", "lookahead"])
def test_strong_schedulers_see_only_the_nominal_model(method):
    inst = generate_instance(4, 3, 1)
    a = make_scheduler(method).act(first_observation(inst, ExecutionModel(congestion_spread=0.0)))
    b = make_scheduler(method).act(first_observation(inst, ExecutionModel(congestion_spread=1.0)))
    assert a == b


def test_every_method_has_a_description():
    for name in SCHEDULERS:
        assert len(describe(name)) > 20


def test_a_nominal_copy_continues_exactly_like_the_real_episode():
    inst = generate_instance(4, 4, 3)
    model = replace(ExecutionModel(), noise_std=0.0)
    env = MRTAEnv(inst, model)
    obs, _ = env.reset(seed=0)
    rule = ShortestRemainingWork()
    for _ in range(7):
        obs, *_ = env.step(rule.act(obs))
    copy = MRTAEnv.from_observation(obs)
    state, done = obs, False
    while not done:
        action = rule.act(state)
        state, _, done, _, _ = copy.step(action)
        obs, *_ = env.step(rule.act(obs))
    unfinished = np.isfinite(copy.group_completion)
    assert env.done and unfinished.any()
    np.testing.assert_allclose(copy.group_completion[unfinished], env.result().group_completion[unfinished])


# The property holds as far as MRTAEnv.from_observation copies the state exactly: without noise it does
# (tests/test_sim_copy.py), so a fresh random search finds no counterexample.
@pytest.mark.parametrize(
    "search",
    [Lookahead, lambda: Rollout(tasks=3, sizes=1), lambda: DeepRollout(tasks=3, sizes=1, deep=2)],
    ids=["lookahead", "rollout", "rollout_deep"],
)
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(1, 5), st.integers(1, 4), st.integers(0, 10**6), st.sampled_from([0.0, 750.0]))
def test_a_search_is_never_worse_than_its_rule_without_noise(search, robots, groups, seed, interval):
    # The cost-improvement property of rollout: on the model its trials use, the rule's own choice is
    # always among the candidates.
    instance = generate_instance(robots, groups, seed, GeneratorConfig(max_tasks=6))
    model = replace(ExecutionModel(), noise_std=0.0, decision_interval=interval)
    rule, _ = run_episode(instance, ShortestRemainingWork(), model, seed=0)
    searched, _ = run_episode(instance, search(), model, seed=0)
    assert searched.group_completion.sum() <= rule.group_completion.sum() + 1e-6


def test_rollout_is_not_worse_than_its_rule_where_the_old_copy_was_inexact():
    instance = generate_instance(5, 4, 603, GeneratorConfig(max_tasks=6))
    model = replace(ExecutionModel(), noise_std=0.0, decision_interval=0.0)
    rule, _ = run_episode(instance, ShortestRemainingWork(), model, seed=0)
    look, _ = run_episode(instance, Lookahead(), model, seed=0)
    # 49916 against 46579 when the copy guessed which robots were on running tasks
    assert look.group_completion.sum() <= rule.group_completion.sum() + 1e-6


def test_the_deep_search_scores_its_best_candidates_two_decisions_deep():
    instance = instance_set("test", 5, 5, 1)[0]
    model = ExecutionModel().nominal()
    env, rule = MRTAEnv(instance, model), ShortestRemainingWork()
    obs, _ = env.reset(seed=0)
    for _ in range(4):
        obs, *_ = env.step(rule.act(obs))
    one, deep = Rollout(samples=0), DeepRollout(deep=3)
    for search in (one, deep):
        search.reset(instance, 0)
    options, first = one.scores(obs)
    deep_options, second = deep.scores(obs)
    assert options == deep_options and np.all(second <= first)
    best = np.argsort(first, kind="stable")[:3]
    others = np.setdiff1d(np.arange(len(first)), best)
    np.testing.assert_array_equal(second[others], first[others])
    copy = MRTAEnv.from_observation(obs, model)
    following, *_ = copy.step(options[best[0]])
    expected = min(first[best[0]], min(one.trials(copy, one.candidates(following), ~obs.group_done)))
    assert second[best[0]] == expected


def test_the_strong_rules_beat_mininterfere_on_average():
    instances = [generate_instance(5, 5, (7, i)) for i in range(6)]
    mean = {
        m: np.mean([run_episode(i, make_scheduler(m), seed=s)[0].average_completion for s, i in enumerate(instances)])
        for m in ("mininterfere", "srpt", "cpath")
    }
    assert mean["srpt"] < 0.9 * mean["mininterfere"] and mean["cpath"] < 0.9 * mean["mininterfere"]


def test_every_description_is_a_whole_sentence():
    from mrta.schedulers import SCHEDULERS, describe

    for name in SCHEDULERS:
        text = describe(name)
        assert text.endswith(".") and "  " not in text, (name, text)
