"""The compiled core against the pure-Python reference it replaced: the same schedules, completion times, copies,
rollout scores and errors, over random instances and every model variant and classical rule."""

import copy
from dataclasses import dataclass

import numpy as np
import pytest
from conftest import RandomParallelism
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mrta.evaluate import run_episode
from mrta.execution import ExecutionModel, USLDuration
from mrta.generate import GeneratorConfig, generate_instance, instance_set
from mrta.reference import rules as reference
from mrta.reference.sim import ReferenceEnv, run_reference_episode
from mrta.schedulers import Lookahead, Rollout, make_scheduler
from mrta.schedulers.clairvoyant import ClairvoyantRollout
from mrta.sim import MRTAEnv

RULES = {
    "srpt": reference.ShortestRemainingWork,
    "cpath": reference.ShortestCriticalPath,
    "mininterfere": reference.MinInterfere,
    "gch": reference.GreedyConstructive,
    "random": reference.RandomScheduler,
}
RELATIVE = 1e-12
"""The largest relative difference between a compiled time and the reference's (they agree to the last bit here;
the bound leaves room for another platform's rounding)."""

models = st.builds(
    ExecutionModel,
    duration=st.builds(USLDuration, alpha=st.sampled_from([0.0, 0.2]), beta=st.sampled_from([0.0, 0.05])),
    noise_std=st.sampled_from([0.0, 300.0, 3000.0]),
    transfer_time=st.sampled_from([0.0, 1000.0]),
    depot_transfer_time=st.sampled_from([0.0, 700.0, 1500.0]),
    release=st.sampled_from(["robot", "coalition"]),
    congestion_spread=st.sampled_from([0.0, 0.5]),
    decision_interval=st.sampled_from([0.0, 750.0]),
)
instances = st.builds(
    lambda robots, groups, seed, p: generate_instance(
        robots, groups, seed, GeneratorConfig(max_tasks=8, edge_probability=p)
    ),
    st.integers(1, 6),
    st.integers(1, 5),
    st.integers(0, 10**6),
    st.sampled_from([0.0, 0.3, 0.8]),
)


def stepped_episode(instance, scheduler, model, seed):
    """The episode on the compiled simulator, its scheduler deciding in Python at every step."""
    env = MRTAEnv(instance, model)
    scheduler.reset(instance, seed)
    obs, _ = env.reset(seed=seed)
    done = False
    while not done:
        obs, _, done, _, _ = env.step(scheduler.act(obs))
    return env.result()


def assert_same(result, expected):
    np.testing.assert_allclose(result.group_completion, expected.group_completion, rtol=RELATIVE, atol=0)
    assert result.decisions == expected.decisions
    assert len(result.schedule) == len(expected.schedule)
    for part, want in zip(result.schedule, expected.schedule, strict=True):
        assert (part.robot, part.task, part.group) == (want.robot, want.task, want.group)
        np.testing.assert_allclose(part[3:], want[3:], rtol=RELATIVE, atol=0)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances, models, st.sampled_from(sorted(RULES)), st.integers(0, 10**6))
def test_every_rule_gives_the_reference_schedule(instance, model, rule, seed):
    expected = run_reference_episode(instance, RULES[rule](), model, seed)
    compiled, _ = run_episode(instance, make_scheduler(rule), model, seed)  # the whole episode in compiled code
    assert_same(compiled, expected)
    assert_same(stepped_episode(instance, make_scheduler(rule), model, seed), expected)  # one step at a time


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances, models, st.integers(0, 10**6))
def test_the_papers_parallelism_action_gives_the_reference_schedule(instance, model, seed):
    assert_same(stepped_episode(instance, RandomParallelism(), model, seed),
                run_reference_episode(instance, RandomParallelism(), model, seed))  # fmt: skip


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances, models, st.integers(0, 10**6), st.integers(0, 10**6))
def test_copies_of_a_state_continue_as_the_references(instance, model, seed, sample):
    """The nominal and the sampled copy of every state of an episode, continued by srpt, end as the reference's."""
    env, rule = MRTAEnv(instance, model, record_schedule=False), make_scheduler("srpt")
    obs, _ = env.reset(seed=seed)
    done = False
    while not done:
        for rng in (None, sample):
            ours = MRTAEnv.from_observation(obs, rng=None if rng is None else np.random.default_rng(rng))
            theirs = ReferenceEnv.from_observation(obs, rng=None if rng is None else np.random.default_rng(rng))
            ours.run(*make_scheduler("srpt").compiled_rule()[:2])
            copy_obs, finished = theirs._observation(), theirs.done
            while not finished:
                copy_obs, _, finished, _, _ = theirs.step(reference.ShortestRemainingWork().act(copy_obs))
            np.testing.assert_allclose(ours.group_completion, theirs.group_completion, rtol=RELATIVE, atol=0)
        obs, _, done, _, _ = env.step(rule.act(obs))


class ReferenceClairvoyant(reference.Rollout):
    """The clairvoyant rollout on the reference simulator: forks of the episode's own environment."""

    def __init__(self):
        super().__init__(samples=0)

    def attach(self, env):
        self._env = env

    def exact_copy(self, obs):
        forked = copy.deepcopy(self._env, memo={id(self._env.instance): self._env.instance})
        forked.record_schedule = False
        return forked


SEARCHES = {
    "rollout": (Rollout, reference.Rollout),
    "rollout, 4 samples": (lambda: Rollout(samples=4), lambda: reference.Rollout(samples=4)),
    "lookahead": (Lookahead, reference.Lookahead),
    "clairvoyant": (ClairvoyantRollout, ReferenceClairvoyant),
}


VARIANTS = [ExecutionModel(), ExecutionModel().nominal(),
            ExecutionModel(release="coalition", decision_interval=0.0, congestion_spread=0.5)]  # fmt: skip


@pytest.mark.parametrize("search", sorted(SEARCHES))
@pytest.mark.parametrize("model", VARIANTS)
def test_the_searches_make_the_references_decisions(search, model):
    ours, theirs = SEARCHES[search]
    for i, instance in enumerate(instance_set("test", 3, 3, 2)):
        expected = run_reference_episode(instance, theirs(), model, (0, i), (0, i, 1))
        result, _ = run_episode(instance, ours(), model, (0, i), (0, i, 1))
        assert_same(result, expected)


def test_the_rollout_scores_are_the_references():
    instance = instance_set("test", 5, 5, 1)[0]
    for model in (ExecutionModel(), ExecutionModel().nominal()):
        env, rule = MRTAEnv(instance, model), make_scheduler("srpt")
        ours, theirs = Rollout(samples=3), reference.Rollout(samples=3)
        ours.reset(instance, 0)
        theirs.reset(instance, 0)
        obs, _ = env.reset(seed=1)
        for _ in range(6):
            options, costs = ours.scores(obs)
            expected_options, expected = theirs.scores(obs)
            assert options == expected_options
            np.testing.assert_allclose(costs, expected, rtol=RELATIVE, atol=0)
            obs, *_ = env.step(rule.act(obs))


@dataclass(frozen=True)
class Stepped:
    """A duration law of its own (not the USL): a coalition past three robots gains nothing, and tasks with a
    workload above ``broken`` give no usable time."""

    broken: float = np.inf

    def mean_time(self, workload, k, congestion=1.0):  # GCH asks for the times of many tasks at once
        time = workload / np.minimum(k, 3) * (1.0 + 0.1 * congestion * (k - 1))
        return np.where(np.asarray(workload) > self.broken, np.nan, time)[()]


class Uniform(ExecutionModel):
    """A noise law of its own: uniform on ``mean +- noise_std``."""

    def robot_times(self, mean, uniforms):
        return mean + self.noise_std * (2.0 * np.asarray(uniforms) - 1.0)


@pytest.mark.parametrize("rule", sorted(RULES))
def test_a_custom_duration_law_and_noise_law_give_the_reference_schedule(rule):
    for model in (ExecutionModel(duration=Stepped()), Uniform(duration=Stepped(), noise_std=100.0),
                  Uniform(noise_std=300.0, congestion_spread=0.3)):  # fmt: skip
        for seed, instance in enumerate(instance_set("test", 4, 3, 2)):
            expected = run_reference_episode(instance, RULES[rule](), model, seed)
            assert_same(run_episode(instance, make_scheduler(rule), model, seed)[0], expected)
            assert_same(stepped_episode(instance, make_scheduler(rule), model, seed), expected)


def test_an_unusable_duration_raises_the_references_error():
    instance = instance_set("test", 3, 3, 1)[0]
    model = ExecutionModel(duration=Stepped(broken=float(np.median(instance.workloads))))
    with pytest.raises(ValueError) as expected:
        run_reference_episode(instance, reference.MinInterfere(), model, 0)
    for play in (lambda: run_episode(instance, make_scheduler("mininterfere"), model, 0),
                 lambda: stepped_episode(instance, make_scheduler("mininterfere"), model, 0)):  # fmt: skip
        with pytest.raises(ValueError) as raised:
            play()
        assert str(raised.value) == str(expected.value)


def test_a_noise_law_giving_unusable_times_raises_the_references_error():
    model = Uniform(noise_std=1e9)  # times below zero
    instance = instance_set("test", 3, 3, 1)[0]
    with pytest.raises(ValueError) as expected:
        run_reference_episode(instance, reference.GreedyConstructive(), model, 0)
    with pytest.raises(ValueError) as raised:
        run_episode(instance, make_scheduler("gch"), model, 0)
    assert str(raised.value) == str(expected.value) and "noise law" in str(raised.value)


def test_a_long_episode_grows_its_schedule_log():
    instance, model = instance_set("test", 20, 5, 1)[0], ExecutionModel()
    expected = run_reference_episode(instance, reference.GreedyConstructive(), model, 3)
    assert len(expected.schedule) > instance.num_tasks * 4  # past the log's first capacity
    assert_same(run_episode(instance, make_scheduler("gch"), model, 3)[0], expected)
    assert_same(stepped_episode(instance, make_scheduler("gch"), model, 3), expected)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances, models, st.integers(0, 10**6))
def test_the_group_keys_are_the_references_at_every_state(instance, model, seed):
    """The keys the learned policy's decision features read too: the same to the last bit."""
    from mrta import nominal

    env, rule = MRTAEnv(instance, model, record_schedule=False), RandomParallelism()
    rule.reset(instance, seed)
    obs, _ = env.reset(seed=seed)
    tables, expected_tables = nominal.NominalTables.of(instance, model), reference.NominalTables.of(instance, model)
    np.testing.assert_array_equal(tables.times, expected_tables.times)
    np.testing.assert_array_equal(tables.tail, expected_tables.tail)
    done = False
    while not done:
        for ours, theirs in ((nominal.group_remaining_work, reference.group_remaining_work),
                             (nominal.group_critical_path, reference.group_critical_path)):  # fmt: skip
            np.testing.assert_array_equal(ours(obs, tables), theirs(obs, expected_tables))
        np.testing.assert_array_equal(
            nominal.remaining_work(obs, tables), reference.remaining_work(obs, expected_tables)
        )
        obs, _, done, _, _ = env.step(rule.act(obs))
