import pytest
from conftest import episode_rows

from mrta.replication.experiments import ablation


def rows(values):
    return episode_rows(values, 5, 5)


def test_each_variant_is_paired_with_the_paper_policy_and_the_best_classical(tmp_path):
    episodes = rows(
        {
            "srpt": [100.0, 110.0, 120.0],
            "cpath": [101.0, 111.0, 125.0],
            "policy": [110.0, 121.0, 133.0],
            "extended": [99.0, 108.0, 118.0],
        }
    )
    (tmp_path / "extended").mkdir()
    (tmp_path / "extended" / "5x5.csv").write_text("iteration,time/seconds\n1,1800\n2,1800\n")
    table = ablation.table(episodes, tmp_path)
    assert [r["variant"] for r in table] == ["policy", "extended"]
    paper, extended = table
    assert "vs_paper" not in paper and paper["vs_best_classical"] == pytest.approx(11.333 / 110, rel=1e-3)
    assert extended["vs_best_classical"] == pytest.approx(-5 / 3 / 110) and extended["best_classical"] == "srpt"
    assert (extended["iterations"], extended["hours"], extended["iterations_text"]) == (2, 1.0, "2")
    text = ablation.markdown(table, "cmd")
    assert "vs srpt" in text and "(worse)" in text and "Made by: `cmd`" in text


def test_a_row_kept_to_some_scales_is_not_evaluated_elsewhere(tmp_path, monkeypatch):
    asked = {}
    monkeypatch.setattr(ablation, "beside_classical", lambda paths, scale, *_: asked.setdefault(scale, dict(paths)))
    ablation.run((10, 10), tmp_path, 1)
    ablation.run((20, 20), tmp_path, 1)
    # the 20x20 DAgger policy used untrained at 10x10 is a row there; at 20x20 it is the shipped policy's own row
    assert asked[(10, 10)]["dagger-20x20"] == tmp_path / "dagger/20x20-ppo.pt"
    assert "dagger-20x20" not in asked[(20, 20)] and asked[(20, 20)]["dagger"] == tmp_path / "dagger/20x20-ppo.pt"
