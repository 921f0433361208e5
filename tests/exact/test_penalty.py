"""The penalized hindsight bound: the search with charges per action against brute force, on noisy tiny cases and
with weights chosen to break its node bound; the charges' mean zero under a scheduler that cannot see the future."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrta.evaluate import run_episode
from mrta.exact import branch_and_bound
from mrta.exact.brute import brute_force, sweep_case
from mrta.exact.penalty import PenaltyWeights, penalty_decisions, penalty_table, schedule_charges
from mrta.exact.solve import actions_of, incumbents, penalized_hindsight
from mrta.execution import ExecutionModel
from mrta.generate import GeneratorConfig, generate_instance
from mrta.schedulers import make_scheduler
from mrta.sim import MRTAEnv

NOISY_CASES = [i for i in range(60) if sweep_case(i)[1].noise_std > 0 and sweep_case(i)[0].num_tasks <= 10][:14]
WEIGHTS = [
    PenaltyWeights(1.0, 0.0),
    PenaltyWeights(0.5, 0.3, decisions=2),
    PenaltyWeights(3.0, 1.0),
    PenaltyWeights(-1.0, 0.5),
    PenaltyWeights(2.0, 0.0, decisions=4),
    PenaltyWeights(1.0, 1.0, decisions=0),
    PenaltyWeights(1.0, 0.0, alone=True),
    PenaltyWeights(2.0, 0.5, decisions=3, alone=True),
]


def _table(instance, model, seed, weights):
    env = MRTAEnv(instance, model, record_schedule=False)
    env.reset(seed=seed)
    return penalty_table(env.core_state()[1], weights)


@pytest.mark.slow
@pytest.mark.parametrize("case", NOISY_CASES)
def test_the_search_with_charges_is_exact_and_its_bounds_hold_against_brute_force(case):
    """Every weight (negative ones too: the search must be exact for any charges), every decision or only the first
    few charged, the search's optimum equals the brute force's over every action sequence, and a search stopped
    early bounds it from below."""
    instance, model, episode, _ = sweep_case(case)
    weights = WEIGHTS[case % len(WEIGHTS)]
    table = _table(instance, model, episode, weights)
    assert np.any(table != 0.0)
    charged = penalty_decisions(instance, weights)
    optimum, _ = brute_force(instance, model, episode, penalty=table, charged=charged, alone=weights.alone)
    full = branch_and_bound(instance, model, episode, nodes=10**8, penalty=weights)
    assert full.proven and full.objective == pytest.approx(optimum, rel=1e-9)
    charges = schedule_charges(instance, model, episode, full.actions, weights) / instance.num_groups
    assert play(instance, model, full.actions, episode) + charges == pytest.approx(full.objective, rel=1e-9)
    rules = incumbents(instance, model, rollout=False, seed=episode)
    worst = max(rules.values(), key=lambda r: r.average_completion)  # the longest way down
    for nodes in (1, max(1, full.nodes // 4)):
        stopped = branch_and_bound(instance, model, episode, (worst.average_completion, actions_of(worst)), nodes,
                                   penalty=weights)  # fmt: skip
        assert stopped.bound <= optimum * (1 + 1e-9)


def play(instance, model, actions, seed) -> float:
    from mrta.exact import play as replay

    return replay(instance, model, actions, seed).average_completion


def test_without_noise_the_charges_are_zero_and_the_search_is_the_plain_one():
    instance = generate_instance(2, 3, 5, GeneratorConfig(min_tasks=1, max_tasks=3))
    model = ExecutionModel().nominal()
    assert not np.any(_table(instance, model, 0, PenaltyWeights(2.0, 1.0)))
    plain = branch_and_bound(instance, model, 0)
    charged = branch_and_bound(instance, model, 0, penalty=PenaltyWeights())
    assert (plain.objective, plain.bound, plain.actions) == (charged.objective, charged.bound, charged.actions)


@pytest.mark.slow
def test_a_scheduler_that_cannot_see_the_future_is_charged_nothing_on_average_and_the_clairvoyant_is():
    """The argument of the bound: ``srpt``'s charges average zero over 200 episodes (within 3 standard errors); the
    hindsight search's, which picks the lucky draws, are higher than ``srpt``'s in the same episodes."""
    instance = generate_instance(3, 3, 11, GeneratorConfig(min_tasks=2, max_tasks=3))
    model, weights = ExecutionModel(), PenaltyWeights(1.0, 0.5)
    fair, lucky = [], []
    for seed in range(200):
        table = _table(instance, model, seed, weights)
        played = actions_of(run_episode(instance, make_scheduler("srpt"), model, seed=seed)[0])
        fair.append(sum(table[t, k - 1] for t, k in played))
        if seed < 40:
            best = branch_and_bound(instance, model, seed, nodes=20_000)
            lucky.append(sum(table[t, k - 1] for t, k in best.actions) - fair[-1])
    fair, lucky = np.array(fair), np.array(lucky)
    assert abs(fair.mean()) < 3 * fair.std(ddof=1) / math.sqrt(fair.size)
    assert lucky.mean() > 3 * lucky.std(ddof=1) / math.sqrt(lucky.size)


def test_penalized_hindsight_is_below_its_own_schedule_and_a_model_of_its_own_law_is_refused():
    instance = generate_instance(2, 3, 5, GeneratorConfig(min_tasks=1, max_tasks=3))
    found = penalized_hindsight(instance, ExecutionModel(), seed=3, weights=PenaltyWeights())
    assert found.bound <= found.value * (1 + 1e-12) and found.proven

    class OwnLaw(ExecutionModel):
        def robot_times(self, mean, uniforms):
            return np.full(len(uniforms), mean)

    with pytest.raises(ValueError, match="noise law of its own"):
        penalized_hindsight(instance, OwnLaw(), seed=3, weights=PenaltyWeights())


@pytest.mark.slow
def test_the_penalized_benchmark_replays_its_values_and_sets_both_bounds_below_the_best_method(tmp_path):
    from mrta.evaluate import episode_seed, evaluate
    from mrta.exact.protocol import HINDSIGHT_FORMAT, PENALIZED_FORMAT, hindsight_set, load
    from mrta.exact.solve import SolverSettings, play
    from mrta.generate import instance_set
    from mrta.replication.experiments.optimality import penalized_markdown, penalized_table

    quick, weights = SolverSettings(nodes=10**5, rollout=False, colgen_rounds=0), PenaltyWeights(0.5, decisions=3)
    quiet = {"count": 2, "seeds": 2, "progress": lambda line: None}
    data = load(hindsight_set("2x2", tmp_path, quick, weights=weights, **quiet), PENALIZED_FORMAT)
    plain = load(hindsight_set("2x2", tmp_path, quick, **quiet), HINDSIGHT_FORMAT)
    assert data["settings"]["penalty"] == {"end": 0.5, "work": 0.0, "decisions": 3, "alone": False}
    instances, model = instance_set("test", 2, 2, 2), ExecutionModel()
    for row in data["instances"]:  # the value is the schedule's average completion plus its charges
        instance, seed = instances[row["instance"]], episode_seed(row["seed"], row["instance"])
        charges = schedule_charges(instance, model, seed, row["actions"], weights) / instance.num_groups
        played = play(instance, model, row["actions"], seed).average_completion
        assert played + charges == pytest.approx(row["value"], rel=1e-12) and row["bound"] <= row["value"]
    rows = evaluate(["srpt", "mininterfere"], instances, model, seeds=[0, 1], workers=1)
    (line,) = penalized_table(rows, {"2x2": plain}, {"2x2": data})
    assert line["best_method"] in ("srpt", "mininterfere") and line["episodes"] == 4
    assert "plain_gap" in line and "penalized_gap" in line and "| 2x2 " in penalized_markdown([line], "cmd")
    with pytest.raises(ValueError, match="written under other settings"):
        hindsight_set("2x2", tmp_path, quick, weights=PenaltyWeights(1.0), **quiet)
