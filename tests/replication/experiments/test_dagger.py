"""The DAgger comparison: which methods run where, and the paired table against srpt and the search."""

import shutil
from dataclasses import replace

import pytest

from mrta.evaluate import evaluate
from mrta.execution import ExecutionModel
from mrta.generate import instance_set
from mrta.replication import runs
from mrta.replication.checkpoints import in_repository
from mrta.replication.experiments import dagger, imitation


def test_the_methods_are_srpt_the_search_where_asked_and_the_policies_found(tmp_path):
    assert dagger.union(["10x10"], ["5x5", "10x10"], []) == ["5x5", "10x10"]
    (tmp_path / "extended").mkdir()
    shutil.copy(in_repository(runs.run("extended/5x5").path), tmp_path / "extended/5x5.pt")
    assert list(dagger.methods("5x5", tmp_path, noisy=True, search=True)) == ["srpt", "rollout", "rollout_nominal",
                                                                              "extended"]  # fmt: skip
    assert list(dagger.methods("5x5", tmp_path, noisy=False, search=False)) == ["srpt", "extended"]
    assert dagger.scales(tmp_path) == []


def test_the_comparison_pairs_every_method_with_srpt_and_the_search(tmp_path):
    (tmp_path / "extended").mkdir()
    shutil.copy(in_repository(runs.run("extended/5x5").path), tmp_path / "extended/5x5.pt")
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


def test_the_regret_table_scores_srpt_and_each_policy_found(tmp_path):
    (tmp_path / "extended").mkdir()
    shutil.copy(in_repository(runs.run("extended/5x5").path), tmp_path / "extended/5x5.pt")
    rows = dagger.regret_test_sets(["5x5"], tmp_path, 1, workers=1)
    assert {r.method for r in rows} == {"srpt", "extended"} and {r.instance for r in rows} == {0}
    text = dagger.regret_markdown(imitation.regret_summary(rows), "pytest")
    assert "| SRPT (ours) " in text and "within 0.2%" in text and "Made by: `pytest`" in text


def _copy_run(name, root):
    """A shipped run's checkpoint with its log and config, under ``root``."""
    source = in_repository(runs.run(name).path)
    (root / source.parent.name).mkdir(exist_ok=True)
    for suffix in (".pt", ".csv", ".config.json"):
        shutil.copy(source.with_suffix(suffix), root / source.parent.name / f"{source.stem}{suffix}")


def test_the_sweep_adds_the_dagger_policy_to_the_episodes_it_is_given(tmp_path):
    instances = {g: instance_set("test", 20, g, size=2) for g in (3, 4)}
    previous = [r for g in (3, 4) for r in evaluate(["srpt", "cpath"], instances[g][: 2 if g == 3 else 1], workers=1)]
    previous = [replace(r, method="extended") if r.method == "cpath" else r for r in previous]  # a stand-in
    assert dagger.sweep(previous, tmp_path, workers=1) == previous  # no DAgger checkpoint: the rows as given
    (tmp_path / "dagger").mkdir()
    shutil.copy(in_repository(runs.run("dagger/5x5-ppo").path), tmp_path / "dagger/20x20-ppo.pt")  # a stand-in
    rows = dagger.sweep(previous, tmp_path, workers=1)
    added = [(r.groups, r.instance) for r in rows if r.method == "dagger"]
    assert added == [(3, 0), (3, 1), (4, 0)]  # each size's instances as many as given, on the same episodes
    table = dagger.comparison(rows, "calibrated noise", dagger.SWEEP_REFERENCES)
    by = {(r["scale"], r["method"]): r for r in table}
    assert "vs_extended" in by[("20x3", "dagger")] and "vs_srpt" in by[("20x4", "extended")]
    text = dagger.sweep_markdown(table, "pytest")
    assert "| 20x3 " in text and "DAgger policy (ours)" in text and "vs the extended policy" in text
    with pytest.raises(ValueError, match="noise seed 0"):
        dagger.sweep([replace(previous[0], seed=1)], tmp_path)


def test_the_training_curves_carry_the_teacher_only_where_the_search_runs(tmp_path):
    _copy_run("dagger/5x5", tmp_path)
    assert dagger.scales(tmp_path) == ["5x5"]
    curves, references = dagger.training_curves(["5x5"], tmp_path, 1, [], workers=1)
    assert list(curves) == ["dagger/5x5"] and set(references["dagger/5x5"]) == {"srpt"}
    _, references = dagger.training_curves(["5x5"], tmp_path, 1, ["5x5"], workers=1)
    assert set(references["dagger/5x5"]) == {"srpt", "rollout_nominal"}
