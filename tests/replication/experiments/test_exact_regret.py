"""The decision losses by the exact teacher: they add up to the episode's distance to the optimum."""

from __future__ import annotations

import math

import pytest

from mrta.evaluate import run_episode
from mrta.exact.brute import brute_force, sweep_case
from mrta.exact.replan import ExactReplanning
from mrta.replication.experiments import exact_regret
from mrta.schedulers import make_scheduler

CASES = [i for i in range(40) if sweep_case(i)[1].noise_std == 0 and sweep_case(i)[0].num_tasks <= 8][:4]


@pytest.mark.parametrize("case", CASES)
def test_the_losses_compound_to_the_distance_to_the_optimum_and_the_teacher_loses_nothing(case):
    instance, model, _, _ = sweep_case(case)
    optimum, _ = brute_force(instance, model, exact_regret.episode_seed(0, 0))
    for method in ("srpt", "gch"):
        rows = exact_regret.episode_losses(method, method, instance, 0, model, nodes=10**7)
        played = run_episode(instance, make_scheduler(method), model, exact_regret.episode_seed(0, 0),
                             exact_regret.scheduler_seed(0, 0))[0].average_completion  # fmt: skip
        assert all(r.proven for r in rows) and min(r.loss for r in rows) >= -1e-12
        assert exact_regret._summed(rows) == pytest.approx(played / optimum - 1.0, abs=1e-9)
    (summary,) = exact_regret.loss_summary(rows)
    taught = exact_regret.episode_losses("exact", lambda: ExactReplanning(10**7), instance, 0, model, nodes=10**7)
    assert max(abs(r.loss) for r in taught) <= 1e-9
    assert summary["proven"] == 1.0 and summary["loss_pct"] == pytest.approx(100 * (played / optimum - 1.0))
    thirds = math.prod(1 + summary[p] / 100 for p in exact_regret.PARTS) - 1  # each third compounded apart
    assert 100 * thirds == pytest.approx(summary["loss_pct"])


def test_a_noisy_model_is_refused():
    instance, model, _, _ = next(sweep_case(i) for i in range(40) if sweep_case(i)[1].noise_std > 0)
    with pytest.raises(ValueError, match="without noise"):
        exact_regret.decision_losses({"srpt": "srpt"}, [instance], model)
