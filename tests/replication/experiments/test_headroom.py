"""The clairvoyant rollout: never worse than srpt, the harness's episodes."""

import pytest

from mrta.evaluate import evaluate, run_episode
from mrta.execution import ExecutionModel
from mrta.generate import instance_set
from mrta.replication.experiments import headroom
from mrta.replication.methods import CLAIRVOYANT
from mrta.schedulers import ClairvoyantRollout, make_scheduler
from mrta.sim import MRTAEnv

NOISY = ExecutionModel()


@pytest.mark.parametrize("seed", [0, 1])
def test_the_clairvoyant_rollout_is_never_worse_than_srpt(seed):
    for instance in instance_set("test", 3, 3, size=3):
        clairvoyant, _ = run_episode(instance, ClairvoyantRollout(), NOISY, seed, record_schedule=False)
        rule, _ = run_episode(instance, make_scheduler("srpt"), NOISY, seed, record_schedule=False)
        assert clairvoyant.average_completion <= rule.average_completion + 1e-9


def test_without_noise_it_is_the_exact_rollout():
    nominal = NOISY.nominal()
    for instance in instance_set("test", 3, 3, size=2):
        clairvoyant, _ = run_episode(instance, ClairvoyantRollout(), nominal, 0, record_schedule=False)
        search, _ = run_episode(instance, make_scheduler("rollout"), nominal, 0, record_schedule=False)
        assert clairvoyant.average_completion == pytest.approx(search.average_completion, rel=1e-9)


def test_its_rows_pair_with_the_harness_rows():
    instances = instance_set("test", 3, 3, size=3)
    rule = evaluate(["srpt"], instances, NOISY, workers=1)
    rows = headroom.evaluate_clairvoyant(instances, NOISY, workers=1)
    assert [(r.method, r.instance, r.seed) for r in rows] == [(headroom.CLAIRVOYANT, i, 0) for i in range(3)]
    for ours, theirs in zip(rows, rule, strict=True):
        assert ours.average_completion <= theirs.average_completion + 1e-9
        assert (ours.robots, ours.groups, ours.instance, ours.seed) == (theirs.robots, theirs.groups,
                                                                         theirs.instance, theirs.seed)  # fmt: skip


def test_it_refuses_to_decide_outside_an_attached_episode():
    instance = instance_set("test", 3, 3, size=1)[0]
    env, oracle = MRTAEnv(instance, NOISY), ClairvoyantRollout()
    oracle.reset(instance, 0)
    obs, _ = env.reset(seed=0)
    with pytest.raises(RuntimeError, match="attached"):
        oracle.act(obs)


def test_the_oracles_rows_carry_the_replications_label():
    assert ClairvoyantRollout.name == CLAIRVOYANT
