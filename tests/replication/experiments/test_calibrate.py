import math

import pytest

from mrta.replication import paper
from mrta.replication.experiments.calibrate import (
    CalibrationResult,
    Profile,
    calibrate,
    evaluate_profile,
    fit_loss,
    grid_search,
)


def test_loss_is_zero_on_the_paper_and_symmetric_in_log():
    assert fit_loss(paper.TABLE1_AVERAGE_COMPLETION) == 0.0
    double = {m: [2 * v for v in paper.TABLE1_AVERAGE_COMPLETION[m]] for m in paper.BASELINES}
    half = {m: [v / 2 for v in paper.TABLE1_AVERAGE_COMPLETION[m]] for m in paper.BASELINES}
    assert fit_loss(double) == pytest.approx(math.log(2)) == pytest.approx(fit_loss(half))


def test_profile_builds_its_model():
    model = Profile(
        release="coalition",
        alpha=0.2,
        beta=0.01,
        noise_std=300.0,
        rate=0.9,
        decision_interval=500.0,
        depot_transfer_time=100.0,
    ).model()
    assert model.release == "coalition" and model.decision_interval == 500.0 and model.noise_std == 300.0
    assert model.nominal_time(900.0, 1) == pytest.approx(1000.0)


def test_evaluation_is_deterministic_and_reports_every_cell():
    a = evaluate_profile(Profile(noise_std=500.0), instances_per_scale=2)
    b = evaluate_profile(Profile(noise_std=500.0), instances_per_scale=2)
    assert a == b
    assert set(a.means) == set(paper.BASELINES) and all(len(v) == 4 for v in a.means.values())
    errors = a.relative_errors()
    assert errors["gch"][0] == pytest.approx(a.means["gch"][0] / paper.TABLE1_AVERAGE_COMPLETION["gch"][0] - 1)


def test_grid_is_sorted_and_the_fit_round_trips():
    grid = {"release": ["robot"], "decision_interval": [0.0, 1000.0], "noise_std": [500.0]}
    points = grid_search(grid, instances_per_scale=1, workers=1)
    assert len(points) == 2 and points[0].loss <= points[1].loss
    result = calibrate(grid, grid_instances=1, refine_instances=1, max_evaluations=8, workers=1)
    assert result.best.loss <= points[0].loss + 1e-12  # the refinement starts from the grid's best
    assert result.best.loss == min(p.loss for p in result.refined)
    assert CalibrationResult.from_json(result.to_json()) == result
