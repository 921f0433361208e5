"""The generalization table: every setting changes one thing, and each policy is paired with srpt."""

import json
from pathlib import Path

from mrta.replication import runs
from mrta.replication.checkpoints import in_repository
from mrta.replication.experiments import generalization

ROOT = Path(__file__).resolve().parents[3]


def test_every_setting_changes_one_thing_of_the_trained_one():
    calibration = json.loads((ROOT / "results" / "calibration.json").read_text())
    chosen = generalization.settings(calibration)
    (scale, trained), *others = chosen.values()
    assert scale == (20, 20) and len(chosen) == 11
    assert chosen["10 robots"][0] == (10, 20) and chosen["no noise"][1].noise_std == 0.0
    assert chosen["coalition release"][1].release == "coalition" and any("coalition-release" in k for k in chosen)


def test_the_table_pairs_each_policy_with_srpt():
    chosen = {name: generalization.settings()[name] for name in ("10 robots", "no noise")}
    rows = generalization.run(chosen, {"extended": in_repository(runs.run("extended/20x20").path)}, instances=1)
    table = generalization.table(rows)
    assert [r["setting"] for r in table] == ["10 robots", "no noise"] and table[0]["scale"] == "10x20"
    assert {"srpt_mean", "extended_mean", "extended_vs_srpt", "extended_vs_srpt_ci95"} <= set(table[0])
    assert "Extended policy (ours) (vs SRPT)" in generalization.markdown(table, "test")


def test_the_large_group_settings_play_24_groups_of_60_sparse_tasks_on_their_own_instances():
    name = "24 groups of 60 tasks, 10 robots"
    rows = generalization.run({name: generalization.settings()[name]}, {}, instances=2, large_instances=1)[name]
    (episode,) = rows  # large_instances, not instances
    assert (episode.robots, episode.groups, episode.decisions) == (10, 24, 24 * 60)
    (instance,) = generalization.instance_set("test", 10, 24, 1, generalization.LARGE_GROUPS)
    assert 1.5 < instance.edge_index.shape[1] / instance.num_tasks < 2.5  # as sparse as public project networks


def test_no_large_instances_leave_the_large_group_settings_out():
    chosen = {name: generalization.settings()[name] for name in ("10 robots", "24 groups of 60 tasks, 10 robots")}
    assert list(generalization.run(chosen, {}, instances=1, large_instances=0)) == ["10 robots"]
