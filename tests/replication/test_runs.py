"""The registry of shipped runs: one place for every checkpoint, its recipe and its order."""

import json
from dataclasses import replace
from pathlib import Path

import pytest

from mrta.replication import runs
from mrta.replication.checkpoints import policy_checkpoints, relocated, smoke, train_runs
from mrta.replication.experiments import ablation, training_seeds
from mrta.training.checkpoint import config_path, log_path, read_checkpoint
from mrta.training.config import TrainConfig, with_defaults

ROOT = Path(__file__).resolve().parents[2]


def test_every_shipped_run_has_its_checkpoint_and_every_run_its_recipe():
    committed = {p.relative_to(ROOT / runs.CHECKPOINTS).with_suffix("").as_posix()
                 for p in (ROOT / runs.CHECKPOINTS).rglob("*.pt")}  # fmt: skip
    shipped = {name for name, run in runs.RUNS.items() if run.status == "shipped"}
    assert committed == shipped | {runs.CLIENT}  # the reference client is an SB3 run, not a TrainConfig one
    for run in runs.RUNS.values():  # the recipe is what the checkpoint was trained with (a longer run may stop early)
        assert log_path(ROOT / run.path).exists(), run.name  # a probe keeps its log and config, not its weights
        if run.status == "shipped":
            stored = read_checkpoint(ROOT / run.path)[1]
        else:
            stored = TrainConfig.from_dict(with_defaults(json.loads(config_path(ROOT / run.path).read_text())))
        assert replace(stored, iterations=run.config.iterations) == run.config, run.name


def test_a_group_trains_its_shipped_runs_and_a_probe_only_when_named():
    probe = next(r for r in runs.RUNS.values() if r.status == "probe")
    assert probe.name not in {r.name for r in runs.selected([probe.group])}
    assert runs.selected([probe.name])[-1] == probe


def test_seed_runs_repeat_the_shipped_recipe_with_another_seed():
    paper, start, follow = (runs.run(n) for n in ("seeds/paper/20x20-seed1", "seeds/extended/10x10-seed2",
                                                  "seeds/extended/20x20-seed2"))  # fmt: skip
    assert paper.config == replace(runs.run("20x20").config, seed=1)
    assert start.config == replace(runs.run("extended/10x10").config, seed=2)
    assert follow.after == start.name and follow.config.seed == 2
    assert replace(follow.config, init_from="") == replace(runs.run("extended/20x20").config, seed=2, init_from="")


def test_selected_runs_come_after_the_runs_they_continue():
    names = [r.name for r in runs.selected(["extended/20x20", "seeds"])]
    assert names[:2] == ["extended/10x10", "extended/20x20"]
    for run in runs.selected(["seeds"]):
        if run.after:
            assert names.index(run.after) < names.index(run.name)
    dagger = [r.name for r in runs.selected(["dagger"])]  # the curriculum 5x5, 20x20, then 10x10 and 15x15
    assert dagger.index("dagger/5x5-ppo") < dagger.index("dagger/20x20-ppo") < dagger.index("dagger/10x10-ppo")
    assert runs.run("dagger/15x15-ppo").after == "dagger/20x20-ppo"
    assert runs.run("extended-20x20") is runs.run("extended/20x20")
    with pytest.raises(KeyError, match="unknown; the runs are"):
        runs.run("7x7")


def test_relocated_runs_continue_their_relocated_start(tmp_path):
    config, path = relocated(runs.run("extended/15x15"), tmp_path)
    assert path == tmp_path / "extended/15x15.pt" and config.init_from == str(tmp_path / "extended/10x10.pt")
    assert smoke(config).iterations == 3


def test_the_tables_find_their_checkpoints_in_the_registry(tmp_path):
    assert ablation.checkpoint_of(ablation.VARIANTS[2], tmp_path, "20x20") == tmp_path / "ablation/features/20x20.pt"
    assert training_seeds.checkpoint_of("extended", 2, tmp_path, "20x20") == tmp_path / "seeds/extended/20x20-seed2.pt"
    assert training_seeds.checkpoint_of("policy", 0, tmp_path, "20x20") == tmp_path / "20x20.pt"
    # the 5x5 DAgger policy; its PPO at 10x10; the 20x20 one, its PPO at 10x10, it taught again at 10x10 (rows at
    # 10x10 only); the DAgger policy at the ablation's scale
    dagger_5x5, from_5x5, dagger_20x20, from_20x20, relabelled, dagger = ablation.VARIANTS[-6:]
    assert ablation.checkpoint_of(dagger_5x5, tmp_path, "20x20") == tmp_path / "dagger/5x5-ppo.pt"
    assert ablation.checkpoint_of(from_5x5, tmp_path, "10x10") == tmp_path / "dagger/10x10-ppo-from-5x5.pt"
    assert ablation.checkpoint_of(dagger_20x20, tmp_path, "10x10") == tmp_path / "dagger/20x20-ppo.pt"
    assert ablation.checkpoint_of(from_20x20, tmp_path, "10x10") == tmp_path / "dagger/10x10-ppo-from-20x20.pt"
    assert ablation.checkpoint_of(relabelled, tmp_path, "10x10") == tmp_path / "dagger/10x10-from-20x20.pt"
    assert not from_20x20.applies("20x20") and not relabelled.applies("15x15")
    assert ablation.checkpoint_of(dagger, tmp_path, "20x20") == tmp_path / "dagger/20x20-ppo.pt"
    assert ablation.checkpoint_of(dagger, tmp_path, "10x10") == tmp_path / "dagger/10x10-ppo.pt"
    with pytest.raises(FileNotFoundError, match="dagger/20x20-ppo.pt"):
        policy_checkpoints("dagger", [(20, 20)], tmp_path)
    (tmp_path / "dagger/20x20-ppo.pt").parent.mkdir()
    (tmp_path / "dagger/20x20-ppo.pt").touch()
    assert policy_checkpoints("dagger", [(20, 20)], tmp_path) == {(20, 20): tmp_path / "dagger/20x20-ppo.pt"}


def test_the_quick_path_never_trains_into_the_shipped_checkpoints():
    with pytest.raises(ValueError, match="never go into the shipped checkpoints"):
        train_runs(["paper"], runs.CHECKPOINTS, quick=True)
