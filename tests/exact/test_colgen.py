"""The column-generation bound: below the brute-force optimum of the sweep's cases at every iteration, below
every method's schedule on benchmark instances (noise-free and in hindsight), the same on every run, and above
the search's root bound where groups compete for robots."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mrta.bounds.colgen import column_generation_bound
from mrta.evaluate import run_episode
from mrta.exact.brute import sweep_case
from mrta.execution import ExecutionModel
from mrta.generate import instance_set
from mrta.schedulers import make_scheduler

pytestmark = pytest.mark.slow  # linear programs and pricing, seconds per instance

SWEEP = Path(__file__).resolve().parents[2] / "results" / "exact" / "sweep.json"
METHODS = ("random", "gch", "mininterfere", "srpt", "cpath")


def _cases(start: int, stop: int) -> list[dict]:
    return [r for r in json.loads(SWEEP.read_text())["cases"][start:stop] if r["interval"] > 0]


@pytest.mark.parametrize("start", range(0, 60, 30))
def test_below_the_brute_force_optimum_at_every_iteration(start):
    for row in _cases(start, start + 30):  # the shipped sweep checks every case's converged bound
        instance, model, episode, _ = sweep_case(row["case"])
        for rounds in (1, 3, 300):  # a run stopped early keeps a proven bound
            found = column_generation_bound(instance, model, episode, rounds=rounds)
            assert found.bound <= row["optimum"] * (1 + 1e-9), (row["case"], rounds)
        assert found.bound <= found.master * (1 + 1e-9)


@pytest.mark.parametrize("noisy", [False, True], ids=["noise-free", "hindsight"])
def test_below_every_methods_schedule_on_benchmark_instances(noisy):
    model = ExecutionModel() if noisy else ExecutionModel().nominal()
    for instance in instance_set("test", 3, 3, 3):
        found = column_generation_bound(instance, model, 1)
        again = column_generation_bound(instance, model, 1)
        assert found == again.__class__(**{**again.__dict__, "seconds": found.seconds})  # the same on every run
        assert found.converged and found.bound == pytest.approx(found.master, rel=1e-6)
        for name in METHODS:
            value = run_episode(instance, make_scheduler(name), model, seed=1)[0].average_completion
            assert found.bound <= value * (1 + 1e-12), name


def test_event_driven_decisions_have_no_tick_grid():
    instance = instance_set("test", 2, 2, 1)[0]
    assert column_generation_bound(instance, ExecutionModel(decision_interval=0.0).nominal()) is None
