import pytest
from conftest import episode_rows
from scipy import stats

from mrta.replication.experiments import training_seeds


def rows(values):
    return episode_rows(values, 20, 20)


def test_checkpoints_of_seed_zero_are_the_shipped_ones(tmp_path):
    assert training_seeds.checkpoint_of("policy", 0, tmp_path, "20x20") == tmp_path / "20x20.pt"
    assert training_seeds.checkpoint_of("extended", 0, tmp_path, "20x20") == tmp_path / "extended" / "20x20.pt"
    assert training_seeds.checkpoint_of("extended", 2, tmp_path, "20x20") == tmp_path / "seeds/extended/20x20-seed2.pt"
    assert training_seeds.checkpoint_of("policy", 1, tmp_path, "20x20") == tmp_path / "seeds/paper/20x20-seed1.pt"
    assert training_seeds.checkpoint_of("dagger", 0, tmp_path, "20x20") == tmp_path / "dagger/20x20-ppo.pt"
    assert training_seeds.checkpoint_of("dagger", 1, tmp_path, "20x20") == tmp_path / "seeds/dagger/20x20-seed1.pt"


def test_each_seed_is_paired_with_the_best_classical_and_seeds_are_summarized(tmp_path):
    episodes = rows(
        {
            "srpt": [100.0, 110.0, 120.0],
            "cpath": [105.0, 115.0, 125.0],
            "extended-seed0": [98.0, 108.0, 119.0],
            "extended-seed1": [99.0, 107.0, 117.0],
            "extended-seed2": [101.0, 112.0, 121.0],
            "policy-seed0": [120.0, 130.0, 140.0],
        }
    )
    table = training_seeds.table(episodes, tmp_path)
    assert [(r["policy"], r["seed"]) for r in table] == [
        ("policy", "0"),
        ("extended", "0"),
        ("extended", "1"),
        ("extended", "2"),
        ("extended", "all"),
    ]  # one seed of the paper policy: no spread row
    summary = table[-1]
    means = [325 / 3, 323 / 3, 334 / 3]
    assert summary["mean"] == pytest.approx(sum(means) / 3)
    assert summary["std"] == pytest.approx(stats.tstd(means))
    assert summary["ci95"] == pytest.approx(stats.t.ppf(0.975, 2) * stats.tstd(means) / 3**0.5)
    # Only seed 0's paired CI excludes zero (seed 1 gains more but varies more).
    assert summary["seeds_better"] == 1 and summary["best_classical"] == "srpt"
    assert table[2]["vs_best"] == pytest.approx(-7 / 3 / 110)
    text = training_seeds.markdown(table, "cmd")
    assert "1 of 3 seeds better" in text and "vs srpt (paired)" in text and "Made by: `cmd`" in text
