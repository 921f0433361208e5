"""The replication's vocabulary."""

import pytest

from mrta.replication import methods, runs
from mrta.schedulers import SCHEDULERS


def test_every_scheduler_and_learned_policy_has_one_label():
    for name in [*SCHEDULERS, *methods.LEARNED]:
        assert methods.label(name) != name, name
    labels = [methods.label(m) for m in methods.LABELS]
    assert len(labels) == len(set(labels))


def test_a_dagger_run_s_method_takes_its_label_from_the_registry():
    stage = runs.run("dagger/5x5")
    assert stage.method == "dagger_stage" and methods.label("dagger_stage") == stage.label
    assert methods.label("unknown") == "unknown" and methods.colour("unknown") == "black"


def test_each_learned_method_has_one_shipped_run_at_each_scale():
    names = {"policy": "{}", "extended": "extended/{}", "dagger": "dagger/{}-ppo"}
    for method in methods.LEARNED:
        for scale in runs.SCALES:
            standing = [r for r in runs.RUNS.values() if (r.method, r.scale, r.status) == (method, scale, "shipped")]
            assert standing == [runs.run_of(method, scale)] and standing[0].name == names[method].format(scale)
    with pytest.raises(KeyError, match="no shipped run stands as 'dagger' at 3x3"):
        runs.run_of("dagger", "3x3")


def test_scales_are_spelled_one_way():
    assert methods.parse_scale("10x20") == (10, 20) and methods.scale_name((10, 20)) == "10x20"
    assert methods.by_size(["20x20", "5x5", "10x10", "5x5"]) == ["5x5", "10x10", "20x20"]
    for bad in ("10", "x5", "5x", "ax5", "5x5x5"):
        with pytest.raises(ValueError, match="not a scale"):
            methods.parse_scale(bad)
