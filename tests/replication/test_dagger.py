"""The DAgger comparison: which methods run where, and the paired table against srpt and the search."""

import shutil

import pytest

from mrta.execution import ExecutionModel
from mrta.replication import dagger, runs


def test_the_methods_are_srpt_the_search_where_asked_and_the_policies_found(tmp_path):
    assert dagger.union(["10x10"], ["5x5", "10x10"], []) == ["5x5", "10x10"]
    (tmp_path / "extended").mkdir()
    shutil.copy(runs.in_repository(runs.run("extended/5x5").path), tmp_path / "extended/5x5.pt")
    assert list(dagger.methods("5x5", tmp_path, noisy=True, search=True)) == ["srpt", "rollout", "rollout_nominal",
                                                                              "extended"]  # fmt: skip
    assert list(dagger.methods("5x5", tmp_path, noisy=False, search=False)) == ["srpt", "extended"]
    assert dagger.scales(tmp_path) == []


def test_the_comparison_pairs_every_method_with_srpt_and_the_search(tmp_path):
    (tmp_path / "extended").mkdir()
    shutil.copy(runs.in_repository(runs.run("extended/5x5").path), tmp_path / "extended/5x5.pt")
    rows = dagger.run_test_sets(["5x5"], tmp_path, 2, ExecutionModel().nominal(), ["5x5"], workers=1)
    table = dagger.comparison(rows, "no noise")
    by = {r["method"]: r for r in table}
    assert set(by) == {"srpt", "rollout", "extended"}
    assert "vs_srpt" not in by["srpt"] and "vs_rollout" not in by["rollout"]
    assert by["rollout"]["vs_srpt"] <= 0  # without noise the rollout never loses to its base rule
    assert by["extended"]["time_vs_rollout"] == pytest.approx(
        by["extended"]["decision_ms"] / by["rollout"]["decision_ms"]
    )
    text = dagger.comparison_markdown(table, "pytest")
    assert "| no noise " in text and "Rollout search (ours)" in text and "Made by: `pytest`" in text
