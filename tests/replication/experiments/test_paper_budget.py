"""The paper policy at the paper's budget: the log's diagnosis, the weight growth, the test-set table, and which
checkpoint Table I's "Ours" uses."""

import shutil

import numpy as np
import pandas as pd
import pytest

from mrta.replication import runs
from mrta.replication.checkpoints import describe, in_repository, policy_checkpoints, table1_runs
from mrta.replication.experiments import paper_budget
from mrta.training.checkpoint import log_path, read_log


def synthetic_log(iterations=400, blow_up=250, best=120):
    it = np.arange(1, iterations + 1)
    grad = np.where(it < blow_up, 0.5, 1e6)
    grad[-5:] = np.inf  # overflowed updates, skipped
    validation = np.where(it % 20 == 0, 50000.0 + np.abs(it - best), np.nan)
    return pd.DataFrame({"iteration": it, "train/grad_norm": grad, "train/entropy": np.where(it < blow_up, 0.1, 1.9),
                         "validation/average_completion": validation})  # fmt: skip


def test_the_diagnosis_finds_the_best_weights_and_where_the_gradient_blows_up():
    found = paper_budget.diagnosis(synthetic_log())
    assert found["iterations"] == 400 and found["best_iteration"] == 120 and found["best_validation"] == 50000
    assert 250 <= found["blow_up_iteration"] <= 300  # a running median lags by up to half its window
    assert found["skipped_updates"] == 5 and found["final_entropy"] == pytest.approx(1.9)
    assert found["entropy_at_best"] == pytest.approx(0.1)
    assert paper_budget.diagnosis(synthetic_log(blow_up=10**6))["blow_up_iteration"] is None


def test_the_budget_table_pairs_both_checkpoints_with_the_references():
    checkpoints = paper_budget.checkpoints("5x5")
    assert {k: v.name for k, v in checkpoints.items()} == {"policy-500": "5x5.pt", "policy-budget": "5x5.pt"}
    rows = paper_budget.run_test_sets(["5x5"], runs.CHECKPOINTS, instances=2, workers=1)
    assert {r.method for r in rows} == {"srpt", "mininterfere", "policy-500", "policy-budget"}
    table = paper_budget.budget_table(rows, {"5x5": read_log(checkpoints["policy-budget"])})
    (row,) = table
    mean = {r.method: np.mean([x.average_completion for x in rows if x.method == r.method]) for r in rows}
    assert row["policy-budget_vs_srpt"] == pytest.approx(mean["policy-budget"] / mean["srpt"] - 1)
    assert row["iterations"] == 12000 and row["best_iteration"] > 500
    growth = {"5x5": paper_budget.weight_growth(*checkpoints.values())}
    assert all(after > before for _, before, after in growth["5x5"])
    text = paper_budget.budget_markdown(table, growth, "pytest")
    assert "| 5x5 " in text and "Made by: `pytest`" in text and "gradient norm" in text


def test_table1_uses_the_paper_budget_where_it_was_trained(tmp_path):
    for name in ("5x5", "10x10"):
        shutil.copy(in_repository(runs.run(name).path), tmp_path / f"{name}.pt")
        shutil.copy(log_path(in_repository(runs.run(name).path)), tmp_path / f"{name}.csv")
    assert table1_runs([(5, 5), (10, 10)], tmp_path) == {(5, 5): "5x5", (10, 10): "10x10"}
    (tmp_path / "paper-budget").mkdir()
    source = in_repository(runs.run("paper-budget/10x10").path)
    shutil.copy(source, tmp_path / "paper-budget/10x10.pt")
    shutil.copy(log_path(source), tmp_path / "paper-budget/10x10.csv")
    assert table1_runs([(5, 5), (10, 10)], tmp_path) == {(5, 5): "5x5", (10, 10): "paper-budget/10x10"}
    assert policy_checkpoints("table1", [(10, 10)], tmp_path) == {(10, 10): tmp_path / "paper-budget/10x10.pt"}
    text = describe("paper-budget/10x10", tmp_path)
    assert text.startswith("`paper-budget/10x10` (") and "of 12000 iterations; the weights of iteration" in text
    assert describe("5x5", tmp_path).startswith("`5x5` (500 of 500 iterations")
