"""Lower bounds: exact on hand-computed instances, never above any noise-free schedule."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import RandomParallelism
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mrta.bounds import closed_form_bound, cpsat_bound
from mrta.evaluate import run_episode
from mrta.execution import ExecutionModel, USLDuration
from mrta.generate import GeneratorConfig, generate_instance
from mrta.instance import Instance, TaskGroup
from mrta.schedulers import SCHEDULERS

EXACT = ExecutionModel(duration=USLDuration(0.0, 0.0), noise_std=0.0, depot_transfer_time=0.0, decision_interval=0.0)


@pytest.mark.parametrize(
    "instance, model, optimum",
    [
        # One robot, two one-task groups: shortest first, completions 1000 and 3000.
        (Instance(1, (TaskGroup((1000.0,)), TaskGroup((2000.0,)))), EXACT, 2000.0),
        # Two robots, one task, no congestion: both on it, 500.
        (Instance(2, (TaskGroup((1000.0,)),)), EXACT, 500.0),
        # The depot is 300 away: 300 + 1000 and 300 + 1000 + 2000.
        (Instance(1, (TaskGroup((1000.0,)), TaskGroup((2000.0,)))), replace(EXACT, depot_transfer_time=300.0), 2300.0),
        # Ticks of 1000: a chain 1500 -> 500 frees its robot at 2000, then ends at 2500.
        (Instance(1, (TaskGroup((1500.0, 500.0), ((0, 1),)),)), replace(EXACT, decision_interval=1000.0), 2500.0),
    ],
)
def test_bounds_are_exact_where_the_optimum_is_known(instance, model, optimum):
    closed = closed_form_bound(instance, model)
    exact = cpsat_bound(instance, model, time_limit=5.0)
    assert closed.value == pytest.approx(optimum)
    assert exact.status == "optimal" and exact.value == pytest.approx(optimum, abs=1.0)
    assert exact.relaxation_schedule == pytest.approx(optimum, abs=1.0)


def test_congestion_makes_the_critical_path_pay():
    # beta = 1: delta(d, 2) = d / 2 * (1 + 2) = 1.5 d > d: one robot is fastest, and the second cannot help.
    inst = Instance(2, (TaskGroup((1000.0,)),))
    model = replace(EXACT, duration=USLDuration(0.0, 1.0))
    assert closed_form_bound(inst, model).value == pytest.approx(1000.0)


def test_cp_sat_reports_its_status_and_never_claims_a_schedule_it_lacks():
    inst = generate_instance(5, 5, 0)
    bound = cpsat_bound(inst, ExecutionModel().nominal(), time_limit=0.05)
    assert bound.status in ("optimal", "feasible", "bound only")
    assert (bound.relaxation_schedule is None) == (bound.status == "bound only")
    if bound.relaxation_schedule is not None:
        assert bound.relaxation_schedule >= bound.value
    assert bound.value >= closed_form_bound(inst, ExecutionModel().nominal()).value - 2.0


def test_cp_sat_is_the_same_on_every_run():
    inst = generate_instance(3, 3, 4)
    model = ExecutionModel().nominal()
    a, b = cpsat_bound(inst, model, time_limit=0.2), cpsat_bound(inst, model, time_limit=0.2)
    assert (a.value, a.status, a.relaxation_schedule) == (b.value, b.status, b.relaxation_schedule)


models = st.builds(
    ExecutionModel,
    duration=st.builds(USLDuration, alpha=st.sampled_from([0.0, 0.2]), beta=st.sampled_from([0.0, 0.05, 0.5])),
    noise_std=st.just(0.0),
    transfer_time=st.sampled_from([0.0, 1000.0]),
    depot_transfer_time=st.sampled_from([0.0, 539.0, 2000.0]),
    release=st.sampled_from(["robot", "coalition"]),
    decision_interval=st.sampled_from([0.0, 333.0, 972.0, 5000.0]),
)
FACTORIES = {**SCHEDULERS, "random-p": RandomParallelism}


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.integers(1, 6),
    st.integers(1, 4),
    st.integers(0, 10**6),
    models,
    st.sampled_from(sorted(FACTORIES)),
    st.integers(),
)
def test_the_closed_form_bound_never_exceeds_a_noise_free_schedule(robots, groups, seed, model, method, noise):
    instance = generate_instance(robots, groups, seed, GeneratorConfig(max_tasks=7))
    result, _ = run_episode(instance, FACTORIES[method](), model, seed=abs(noise) % 1000)
    assert closed_form_bound(instance, model).value <= result.average_completion * (1 + 1e-12)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(1, 3), st.integers(1, 3), st.integers(0, 10**6), models)
def test_the_cp_sat_bound_never_exceeds_a_noise_free_schedule(robots, groups, seed, model):
    instance = generate_instance(robots, groups, seed, GeneratorConfig(max_tasks=4))
    bound = cpsat_bound(instance, model, time_limit=0.5)
    for method in FACTORIES:
        result, _ = run_episode(instance, FACTORIES[method](), model, seed=1)
        assert bound.value <= result.average_completion + 1e-9


def test_noisy_models_are_reduced_to_their_nominal_part():
    model = ExecutionModel(noise_std=500.0, congestion_spread=0.3).nominal()
    assert (model.noise_std, model.congestion_spread) == (0.0, 0.0)
    assert np.isclose(model.nominal_time(1000.0, 2), ExecutionModel().nominal_time(1000.0, 2))


@pytest.mark.parametrize("interval", [0.5, 0.001, 1e-6])
def test_cpsat_below_unit_intervals_solves_the_event_driven_relaxation(interval):
    instance = generate_instance(3, 2, 0)
    periodic = cpsat_bound(instance, ExecutionModel(decision_interval=interval).nominal(), time_limit=0.2)
    event = cpsat_bound(instance, ExecutionModel(decision_interval=0.0).nominal(), time_limit=0.2)
    assert periodic.value == event.value > 0


@pytest.mark.parametrize("workers", [0, 100000, 2e10, True])
def test_cpsat_workers_out_of_range_are_named(workers):
    with pytest.raises(ValueError, match="cp-sat workers"):
        cpsat_bound(generate_instance(2, 2, 0), workers=workers)


def test_the_dispatch_gives_every_bound_below_the_exact_optimum():
    from mrta.bounds import METHODS, bound
    from mrta.exact import solve

    model = ExecutionModel(noise_std=0.0)
    instance = generate_instance(2, 3, 5, GeneratorConfig(min_tasks=1, max_tasks=2))
    optimum = solve(instance, model)
    assert optimum.status == "optimal"
    values = {method: bound(instance, model, method).value for method in METHODS}
    assert set(values) == {"closed-form", "cp-sat", "colgen", "node"}
    assert all(v <= optimum.objective * (1 + 1e-9) for v in values.values()), (values, optimum.objective)
    assert values["closed-form"] == closed_form_bound(instance, model).value
    with pytest.raises(ValueError, match="unknown bound 'lp'"):
        bound(instance, model, "lp")
    with pytest.raises(ValueError, match="periodic decisions"):
        bound(instance, replace(model, decision_interval=0.0), "colgen")
