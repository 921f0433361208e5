"""The exact model against brute force on tiny instances, its schedules replayed, and its bounds' validity."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from mrta.evaluate import run_episode
from mrta.exact import assignments_of, replay, solve
from mrta.exact.model import ticks_until
from mrta.exact.protocol import load, result_of, solve_set
from mrta.exact.solve import SolverSettings, hindsight_bound
from mrta.execution import ExecutionModel
from mrta.generate import GeneratorConfig, generate_instance
from mrta.schedulers import make_scheduler
from mrta.sim import Assign, MRTAEnv

pytestmark = pytest.mark.slow  # CP-SAT solves, a few seconds each

TINY = GeneratorConfig(min_tasks=1, max_tasks=3)
FAST = SolverSettings(time_limit=5.0, workers=8, rollout=False)
NOMINAL = ExecutionModel().nominal()
RESULTS = Path(__file__).resolve().parents[2] / "results" / "exact"


def brute_force(instance, model) -> float:
    """The least average completion over every action sequence the simulator accepts (``Assign`` of any size)."""
    best = math.inf

    def search(env: MRTAEnv) -> None:
        nonlocal best
        if env.done:
            best = min(best, float(np.mean(env.group_completion)))
            return
        obs = env._observation()
        for task in obs.executable.tolist():
            for k in range(1, obs.num_free + 1):
                twin = env.copy()
                twin.step(Assign(task, k))
                search(twin)

    env = MRTAEnv(instance, model, record_schedule=False)
    env.reset(seed=0)
    search(env)
    return best


def tiny(seed: int, robots: int = 2, groups: int = 2):
    return generate_instance(robots, groups, (7, seed), TINY)


@pytest.mark.parametrize("seed", range(4))
def test_the_optimum_is_the_brute_force_optimum_and_replays(seed):
    instance = tiny(seed)
    result = solve(instance, NOMINAL, FAST)
    assert result.status == "optimal"
    assert result.objective == pytest.approx(brute_force(instance, NOMINAL), rel=1e-9)
    episode = replay(instance, NOMINAL, list(result.schedule))
    assert episode.matched
    assert episode.result.average_completion == pytest.approx(result.objective, rel=1e-12)
    assert result.bound == pytest.approx(result.objective)


@pytest.mark.parametrize("release", ["robot", "coalition"])
def test_coalition_release_and_three_robots_match_brute_force(release):
    model = ExecutionModel(release=release).nominal()
    instance = generate_instance(3, 2, (8, int(release == "coalition")), GeneratorConfig(min_tasks=1, max_tasks=3))
    result = solve(instance, model, FAST)
    assert result.status == "optimal"
    assert result.objective == pytest.approx(brute_force(instance, model), rel=1e-9)


@pytest.mark.parametrize("seed", [1])
def test_the_bound_is_below_every_method_and_the_best_schedule_replays(seed):
    instance = generate_instance(3, 3, (9, seed), GeneratorConfig(min_tasks=2, max_tasks=4))
    result = solve(instance, NOMINAL, SolverSettings(time_limit=0.5, workers=8, rollout=False))
    for name in ("random", "gch", "mininterfere", "srpt", "cpath"):
        value = run_episode(instance, make_scheduler(name), NOMINAL, seed=0)[0].average_completion
        assert result.bound <= value * (1 + 1e-12), name
        assert result.objective <= value * (1 + 1e-12), name
    assert result.bound <= result.objective
    episode = replay(instance, NOMINAL, list(result.schedule))
    assert episode.matched and episode.result.average_completion == pytest.approx(result.objective, rel=1e-12)


def test_a_simulator_schedule_replays_as_itself():
    instance = generate_instance(3, 3, (10, 0), GeneratorConfig(min_tasks=2, max_tasks=8))
    original = run_episode(instance, make_scheduler("mininterfere"), NOMINAL, seed=0)[0]
    episode = replay(instance, NOMINAL, assignments_of(instance, NOMINAL, original))
    assert episode.matched
    assert episode.result.average_completion == original.average_completion


def test_the_hindsight_bound_is_below_every_scheduler_in_its_episode():
    model = ExecutionModel()
    instance = tiny(3)
    for seed in (0,):
        bound, status = hindsight_bound(instance, model, seed, FAST)
        assert status == "OPTIMAL"
        for name in ("random", "gch", "mininterfere", "srpt", "cpath"):
            assert bound <= run_episode(instance, make_scheduler(name), model, seed=seed)[0].average_completion


def test_ticks_follow_the_simulators_clock():
    assert ticks_until(972.0, 972.0) == 1
    assert ticks_until(972.0 * (1 + 1e-15), 972.0) == 1
    assert ticks_until(973.0, 972.0) == 2
    assert ticks_until(0.5, 972.0) == 1


def test_the_benchmark_file_resumes_and_refuses_other_settings(tmp_path):
    lines = []
    quick = SolverSettings(time_limit=0.2, workers=1, rollout=False)
    path = solve_set("1x1", tmp_path, quick, count=1, progress=lines.append)
    first = json.loads(path.read_text())
    solve_set("1x1", tmp_path, quick, count=2, progress=lines.append)
    data = load(path)
    assert [r["instance"] for r in data["instances"]] == [0, 1] and len(lines) == 2
    assert data["instances"][0] == first["instances"][0]  # kept, not solved again
    with pytest.raises(ValueError, match="other settings"):
        solve_set("1x1", tmp_path, SolverSettings(time_limit=1.0), count=2)
    (tmp_path / "bad.json").write_text("[1]")
    with pytest.raises(ValueError, match="bad.json"):
        load(tmp_path / "bad.json")


@pytest.mark.parametrize("path", sorted(RESULTS.glob("*.json")), ids=lambda p: p.name)
def test_every_shipped_schedule_replays_to_its_objective(path):
    from mrta.execution import model_from_dict
    from mrta.generate import instance_set, parse_scale

    data = load(path)
    model = model_from_dict(data["settings"]["model"])
    robots, groups = parse_scale(data["scale"])
    count = max(r["instance"] for r in data["instances"]) + 1
    instances = instance_set("test", robots, groups, count)
    for row in data["instances"]:
        result = result_of(row)
        episode = replay(instances[row["instance"]], model, list(result.schedule))
        assert episode.matched, row["instance"]
        assert episode.result.average_completion == pytest.approx(result.objective, rel=1e-12)
        assert result.bound <= result.objective
