"""The robot-head diagnosis: coalition sizes from the schedules, and the probe of a policy's robot head."""

import pytest

from mrta.replication import runs
from mrta.replication.checkpoints import in_repository
from mrta.replication.experiments import robot_head


def test_coalition_sizes_count_the_robots_of_every_task():
    rows = robot_head.coalition_sizes([(4, 3)], {"mininterfere": "mininterfere", "srpt": "srpt"}, instances=2)
    assert [(r["scale"], r["method"]) for r in rows] == [("4x3", "mininterfere"), ("4x3", "srpt")]
    for r in rows:
        shares = [r[k] for k in ("k=1", "k=2", "k=3", "k>=4")]
        assert sum(shares) == pytest.approx(1.0) and 1.0 <= r["mean_k"] <= 4.0


def test_the_probe_sees_the_heads_inputs_and_gradients():
    found = robot_head.probe(in_repository(runs.run("5x5").path), (5, 5), instances=1)
    assert found["decisions"] > 0 and 0 <= found["one_robot_share"] <= 1
    assert sum(found["p_minus_busy_probabilities"]) <= 1 + 1e-9
    assert found["inputs"] > found["constant_inputs"] and found["gradient_norm_median"] > 0
