from dataclasses import replace

import pytest

from mrta.training.checkpoint import read_checkpoint
from mrta.training.config import TrainConfig
from mrta.training.plan import PlanConflict, PlannedRun, config_differences, iterations_done, train_plan

TINY = dict(robots=2, groups=2, rollouts=2, validate_every=2, validation_instances=1)


def test_a_plan_trains_each_run_after_the_one_it_continues_and_resumes_where_it_stopped(tmp_path):
    first = TrainConfig(iterations=2, **TINY)
    second = TrainConfig(iterations=2, init_from=str(tmp_path / "first.pt"), **TINY)
    plan = [PlannedRun("first", first, tmp_path / "first.pt"),
            PlannedRun("second", second, tmp_path / "second.pt", after="first")]  # fmt: skip
    said = []
    assert train_plan(plan, backend="local", log=said.append) == {"first": 2, "second": 2}
    assert said == [f"train first: {tmp_path / 'first.pt'}", f"train second: {tmp_path / 'second.pt'}"]
    said.clear()
    longer = [replace(plan[0], config=replace(first, iterations=3)), plan[1]]  # only iterations may grow
    assert train_plan(longer, backend="local", log=said.append) == {"first": 3, "second": 2}
    assert said == [f"{tmp_path / 'second.pt'}: complete at 2 iterations, nothing to do",
                    f"train first: {tmp_path / 'first.pt'}"]  # fmt: skip
    assert read_checkpoint(tmp_path / "first.pt")[0]["iteration"] == 3


def test_a_checkpoint_made_with_other_settings_is_refused_before_anything_trains(tmp_path):
    config = TrainConfig(iterations=1, **TINY)
    train_plan([PlannedRun("a", config, tmp_path / "a.pt")], backend="local", log=lambda _: None)
    before = (tmp_path / "a.pt").read_bytes()
    other = replace(config, rollouts=3, iterations=2)
    new = PlannedRun("b", config, tmp_path / "b.pt")
    with pytest.raises(PlanConflict, match=r"a.pt: rollouts 3 \(checkpoint: 2\): the checkpoint was made with other"):
        train_plan([new, PlannedRun("a", other, tmp_path / "a.pt")], backend="local", log=lambda _: None)
    assert (tmp_path / "a.pt").read_bytes() == before and not (tmp_path / "b.pt").exists()
    assert iterations_done(PlannedRun("a", config, tmp_path / "a.pt")) == 1
    assert iterations_done(new) == 0


def test_config_differences_name_each_setting_as_the_caller_spells_it():
    a = TrainConfig(**TINY)
    b = replace(a, rollouts=4, iterations=9, policy=replace(a.policy, embed_channels=8))
    assert sorted(config_differences(b, a)) == ["embed_channels 8 (checkpoint: 32)", "rollouts 4 (checkpoint: 2)"]
    assert all(d.startswith("--") for d in config_differences(b, a, lambda name: "--" + name))
