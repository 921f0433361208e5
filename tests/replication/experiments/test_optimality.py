"""The gaps to the exact benchmark: each method against the best known schedule and the bounds, read from the
benchmark's files, never solved again."""

from mrta.evaluate import EpisodeRecord
from mrta.replication.experiments import optimality


def record(method, instance, value, seed=0):
    return EpisodeRecord(method, 3, 3, instance, seed, value, value, 10, 0.1)


def benchmark():
    rows = [{"instance": 0, "tasks": 20, "status": "optimal", "objective": 100.0, "bound": 100.0, "incumbent": 110.0,
             "seconds": 2.0},
            {"instance": 1, "tasks": 30, "status": "feasible", "objective": 200.0, "bound": 180.0, "incumbent": 200.0,
             "seconds": 60.0}]  # fmt: skip
    return {"scale": "3x3", "settings": {"nodes": 1000}, "instances": rows}


def test_each_method_is_measured_against_the_best_known_and_the_benchmark_summarized():
    episodes = [record("srpt", 0, 110.0), record("srpt", 1, 220.0), record("rollout", 0, 100.0)]
    (row,) = optimality.optimality_table(episodes, {"3x3": benchmark()})
    assert (row["instances"], row["optimal"], row["optimal_share"], row["tasks_mean"]) == (2, 1, 0.5, 25.0)
    assert abs(row["bound_gap"] - 0.05) < 1e-12  # (0 + 0.1) / 2
    assert abs(row["best_vs_incumbent"] - (100 / 110 - 1) / 2) < 1e-12
    assert abs(row["srpt_gap"] - 0.1) < 1e-12 and abs(row["srpt_gap_ci95"]) < 1e-12
    assert "rollout_gap" not in row  # not run on every instance: no column rather than a biased one
    text = optimality.optimality_markdown([row], "make reproduce")
    assert "1 (50%)" in text and "+10.0% ± 0.0" in text and "nodes per instance" in text and "| 1,000 " in text


def test_a_method_better_than_the_search_becomes_the_best_known():
    episodes = [record("srpt", 0, 110.0), record("srpt", 1, 190.0)]  # instance 1: srpt beats the search's 200
    (row,) = optimality.optimality_table(episodes, {"3x3": benchmark()})
    assert row["best_from_methods"] == 1
    assert abs(row["srpt_gap"] - 0.05) < 1e-12  # (0.1 + 0) / 2
    assert abs(row["bound_gap"] - 10 / 190 / 2) < 1e-12
    assert abs(row["best_vs_incumbent"] - (100 / 110 - 1 + 190 / 200 - 1) / 2) < 1e-12


def test_the_hindsight_table_pairs_each_episode_with_its_own_bound():
    data = {"scale": "3x3", "instances": [
        {"instance": 0, "seed": 0, "value": 100.0, "bound": 100.0, "proven": True, "seconds": 1.0},
        {"instance": 0, "seed": 1, "value": 130.0, "bound": 120.0, "proven": False, "seconds": 9.0}]}  # fmt: skip
    episodes = [record("srpt", 0, 110.0, 0), record("srpt", 0, 132.0, 1)]
    (row,) = optimality.hindsight_table(episodes, {"3x3": data})
    assert (row["episodes"], row["instances"], row["proven"]) == (2, 1, 1)
    assert abs(row["srpt_gap"] - 0.1) < 1e-12
    assert "1 of 2" in optimality.hindsight_markdown([row], "x")


def test_a_method_below_a_proven_bound_is_refused_not_tabled():
    import pytest

    refused = r"srpt scores 99 in episode \(instance, seed\) = \(0, 0\), below its bound 100"
    with pytest.raises(ValueError, match=refused):
        optimality.optimality_table([record("srpt", 0, 99.0), record("srpt", 1, 220.0)], {"3x3": benchmark()})
    data = {"scale": "3x3", "instances": [
        {"instance": 0, "seed": 1, "value": 130.0, "bound": 120.0, "proven": False, "seconds": 9.0}]}  # fmt: skip
    with pytest.raises(ValueError, match="below its bound 120"):
        optimality.hindsight_table([record("srpt", 0, 119.0, 1)], {"3x3": data})


def test_a_quick_run_takes_the_first_instances_and_policies_borrow_the_smallest_trained_scale():
    assert [r["instance"] for r in optimality.limited(benchmark(), 1)["instances"]] == [0]
    assert optimality.checkpoint_scale("3x3") == "5x5" and optimality.checkpoint_scale("10x10") == "10x10"
    made = optimality.methods_at("3x3", {}, ["srpt", "rollout_clairvoyant"])
    assert made["srpt"] == "srpt" and made["rollout_clairvoyant"].__name__ == "ClairvoyantRollout"


def test_the_shipped_files_are_read_through_the_manifest_and_a_missing_scale_is_said(tmp_path, capsys):
    import json

    from mrta.exact import protocol
    from mrta.replication import artifacts

    (tmp_path / "exact").mkdir()
    data = {"format": protocol.FORMAT, "version": protocol.VERSION, **benchmark()}
    (tmp_path / "exact" / "3x3.json").write_text(json.dumps(data))
    read = artifacts.NotebookFiles(tmp_path, "10_optimality").read
    found = optimality.shipped(read, ["3x3", "4x4"], protocol.FORMAT, instances=1)
    assert list(found) == ["3x3"] and [r["instance"] for r in found["3x3"]["instances"]] == [0]
    assert "4x4.json: not there" in capsys.readouterr().out
