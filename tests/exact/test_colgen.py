"""The column-generation bound: below the brute-force optimum of the sweep's cases at every iteration, below
every method's schedule on benchmark instances (noise-free and in hindsight), the same on every run, and above
the search's root bound where groups compete for robots; from any state of small trees, below that state's own
optimum."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mrta.bounds.colgen import bound_from_state, column_generation_bound
from mrta.evaluate import run_episode
from mrta.exact.brute import every_state, sweep_case
from mrta.execution import ExecutionModel
from mrta.generate import GeneratorConfig, generate_instance, instance_set
from mrta.schedulers import make_scheduler
from mrta.sim import MRTAEnv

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


def _below_every_state_optimum(instance, model, seed: int) -> int:
    """The bound from each state of the whole tree against that state's own optimum; the states checked."""
    checked = []

    def holds(state: MRTAEnv, best: float) -> None:
        for rounds in (1, 10):  # stopped early, a proven bound too
            found = bound_from_state(state, best / instance.num_groups * (1 + 1e-9), rounds=rounds)
            assert found.bound * instance.num_groups <= best * (1 + 1e-9), (rounds, state.core_state()[0].clock)
        checked.append(best)

    env = MRTAEnv(instance, model, record_schedule=False)
    env.reset(seed=seed)
    every_state(env, holds)
    return len(checked)


@settings(max_examples=8, deadline=None)
@given(
    robots=st.integers(2, 3),
    groups=st.integers(2, 3),
    seed=st.integers(0, 10**6),
    release=st.sampled_from(["robot", "coalition"]),
    interval=st.sampled_from([972.0, 400.0, 3000.0]),
    noise_free=st.booleans(),
    episode=st.integers(0, 99),
)
def test_from_any_state_below_that_states_optimum(robots, groups, seed, release, interval, noise_free, episode):
    instance = generate_instance(robots, groups, (13, seed), GeneratorConfig(min_tasks=1, max_tasks=5 - groups))
    model = ExecutionModel(release=release, decision_interval=interval)
    assert _below_every_state_optimum(instance, model.nominal() if noise_free else model, episode) > 0


def test_from_a_reset_state_it_is_the_root_bound():
    model = ExecutionModel().nominal()
    instance = instance_set("test", 3, 3, 1)[0]
    env = MRTAEnv(instance, model, record_schedule=False)
    env.reset(seed=0)
    root = column_generation_bound(instance, model)
    found = bound_from_state(env, run_episode(instance, make_scheduler("srpt"), model)[0].average_completion)
    assert found.converged and found.bound == pytest.approx(root.bound, rel=1e-9)
