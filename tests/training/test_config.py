"""The training config's checks."""

from __future__ import annotations

import math

import pytest

from mrta.training.config import TrainConfig


def test_train_config_refuses_bad_values_in_python_too():
    for bad in (dict(rollouts=1), dict(iterations=0), dict(validate_every=0), dict(learning_rate=math.nan)):
        with pytest.raises(ValueError, match=next(iter(bad))):
            TrainConfig(**bad)
