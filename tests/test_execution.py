from __future__ import annotations

import math

import numpy as np
import pytest

from mrta.execution import DEPOT, ExecutionModel, USLDuration
from mrta.generate import generate_instance
from mrta.sim import MRTAEnv, SetParallelism


def test_usl_falls_then_rises():
    law = USLDuration(alpha=0.1, beta=0.05)
    times = [law.mean_time(1000.0, k) for k in range(1, 21)]
    best = int(np.argmin(times)) + 1
    assert times[0] == 1000.0
    assert 1 < best < 20
    assert abs(best - law.best_coalition_size()) <= 1
    assert times[-1] > times[best - 1]


def test_usl_without_congestion_is_linear_speedup():
    law = USLDuration(alpha=0.0, beta=0.0)
    assert law.mean_time(1200.0, 4) == 300.0
    assert law.best_coalition_size() == float("inf")


def test_hidden_congestion_scales_the_penalty_only():
    law = USLDuration(alpha=0.1, beta=0.05)
    assert law.mean_time(1000.0, 1, congestion=3.0) == 1000.0
    assert law.mean_time(1000.0, 4, congestion=2.0) > law.mean_time(1000.0, 4)


def test_congestion_factors_have_mean_one():
    model = ExecutionModel(congestion_spread=0.5)
    factors = model.sample_congestion(np.random.default_rng(0), 200_000)
    assert factors.min() > 0
    assert abs(factors.mean() - 1.0) < 0.01
    assert np.all(ExecutionModel().sample_congestion(np.random.default_rng(0), 5) == 1.0)


def test_robot_times_are_a_truncated_normal():
    model = ExecutionModel(noise_std=300.0)
    u = np.random.default_rng(0).random(200_000)
    times = model.robot_times(5000.0, u)
    assert abs(times.mean() - 5000.0) < 5.0
    assert abs(times.std() - 300.0) < 5.0
    wide = ExecutionModel(noise_std=50_000.0).robot_times(1000.0, u)
    assert wide.min() >= 0.05 * 1000.0
    assert np.median(wide) > 1000.0  # the mass below the floor is re-spread above it, not piled on it


def test_the_noise_law_is_scipys_truncated_normal_and_the_elapsed_one_too():
    from scipy.stats import truncnorm

    model = ExecutionModel(noise_std=300.0, min_time_fraction=0.05)
    u = np.linspace(0.0005, 0.9995, 101)
    floor = (0.05 * 5000.0 - 5000.0) / 300.0
    np.testing.assert_allclose(model.robot_times(5000.0, u), truncnorm.ppf(u, floor, np.inf, 5000.0, 300.0), rtol=1e-9)
    elapsed = [model.time_given_elapsed(5000.0, 5200.0, x) for x in u]  # truncated at the time already worked
    np.testing.assert_allclose(elapsed, truncnorm.ppf(u, 200.0 / 300.0, np.inf, 5000.0, 300.0), rtol=1e-9)
    assert model.robot_times(5000.0, u.reshape(1, -1)).shape == (1, 101)


def test_robot_times_are_monotone_in_the_uniform():
    model = ExecutionModel(noise_std=300.0)
    u = np.linspace(0.01, 0.99, 50)
    assert np.all(np.diff(model.robot_times(2000.0, u)) > 0)


def test_transfer():
    model = ExecutionModel(transfer_time=1000.0, depot_transfer_time=250.0)
    assert model.transfer(3, 3) == 0.0
    assert model.transfer(2, 3) == 1000.0
    assert model.transfer(DEPOT, 3) == 250.0
    origins = np.array([3, 2, DEPOT])
    assert model.transfer_times(origins, np.array(3)).tolist() == [0.0, 1000.0, 250.0]
    assert model.transfer(np.int64(2), np.int64(3)) == 1000.0  # numpy scalars, as the harness passes them


def test_a_model_is_nominal_with_neither_noise_nor_hidden_congestion():
    assert ExecutionModel().nominal().is_nominal and not ExecutionModel().is_nominal
    assert not ExecutionModel(noise_std=0.0, congestion_spread=0.1).is_nominal


@pytest.mark.parametrize(
    "kwargs",
    [{"noise_std": -1.0}, {"transfer_time": float("nan")}, {"release": "group"}, {"min_time_fraction": 0.0}],
)
def test_bad_parameters_are_refused(kwargs):
    with pytest.raises(ValueError):
        ExecutionModel(**kwargs)


class _Backwards:
    def __init__(self, value: float):
        self.value = value

    def mean_time(self, workload: float, k: int, congestion: float = 1.0) -> float:
        return self.value


@pytest.mark.parametrize(
    "field, value, needle",
    [
        ("decision_interval", 1e17, "decision_interval must lie in"),
        ("decision_interval", 1e-320, r"decision_interval must be 0 \(event-driven\) or at least"),
        ("noise_std", 1e308, "noise_std must lie in"),
        ("transfer_time", math.inf, "transfer_time must be finite"),
        ("depot_transfer_time", 1e308, "depot_transfer_time must lie in"),
        ("congestion_spread", 1e308, "congestion_spread must lie in"),
        ("min_time_fraction", math.nan, "min_time_fraction must be finite"),
    ],
)
def test_the_model_refuses_values_outside_its_documented_ranges(field, value, needle):
    with pytest.raises(ValueError, match=needle):
        ExecutionModel(**{field: value})


@pytest.mark.parametrize("field, value", [("alpha", 1e308), ("beta", 1e308), ("rate", 1e-320), ("rate", 1e308)])
def test_the_duration_law_refuses_values_outside_its_ranges(field, value):
    with pytest.raises(ValueError, match=f"{field} must lie in"):
        USLDuration(**{field: value})


@pytest.mark.parametrize("value", [-100.0, 0.0, math.inf, math.nan])
def test_a_duration_law_giving_an_unusable_time_is_named(value):
    env = MRTAEnv(generate_instance(2, 2, 0), ExecutionModel(duration=_Backwards(value)))
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match="a duration must be finite and positive"):
        env.step(SetParallelism(int(obs.executable[0]), 1))
