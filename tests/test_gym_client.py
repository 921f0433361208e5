"""The env's reference client: a library no one here wrote trains on the env and is scored by the harness."""

import numpy as np
import pytest

pytest.importorskip("sb3_contrib", reason="the reference client needs the sb3 extra: pip install 'mrta[sb3]'")

import torch  # noqa: E402

from mrta.evaluate import evaluate  # noqa: E402
from mrta.generate import instance_set  # noqa: E402
from mrta.gym.client import AgentFactory, ClientConfig, load_agent, read_config, train, training_hours  # noqa: E402


def test_maskable_ppo_trains_reproducibly_and_is_scored_on_the_test_set(tmp_path):
    config = ClientConfig(robots=3, groups=2, steps=300, n_steps=100, batch_size=50)
    log = train(config, tmp_path / "a.pt")
    train(config, tmp_path / "b.pt")
    assert [row["steps"] for row in log] == [100, 200, 300] and training_hours(tmp_path / "a.pt") > 0
    assert (tmp_path / "a.pt").read_bytes() == (tmp_path / "b.pt").read_bytes()  # same seed, same weights
    assert read_config(tmp_path / "a.pt") == config
    with pytest.raises(FileExistsError, match="a.pt exists"):
        train(config, tmp_path / "a.pt")

    instances = instance_set("test", 3, 2, size=3)
    rows = evaluate({"client": AgentFactory(str(tmp_path / "a.pt")), "srpt": "srpt"}, instances, workers=2)
    assert [r.method for r in rows] == ["client"] * 3 + ["srpt"] * 3
    assert all(np.isfinite(r.average_completion) for r in rows)
    agent = load_agent(tmp_path / "a.pt")
    evaluate({"client": agent}, instances, workers=1)
    assert agent.decisions == sum(i.num_tasks for i in instances) and agent.repaired == 0


def test_a_bad_weights_file_is_one_line_naming_it(tmp_path):
    config = ClientConfig(robots=3, groups=2, steps=100, n_steps=100, batch_size=50)
    train(config, tmp_path / "a.pt")
    torch.save({"not": torch.zeros(1)}, tmp_path / "a.pt")
    with pytest.raises(ValueError, match="a.pt: not the weights of this config's MaskablePPO"):
        load_agent(tmp_path / "a.pt")
    with pytest.raises(FileNotFoundError, match="missing.pt: no such checkpoint"):
        load_agent(tmp_path / "missing.pt")
