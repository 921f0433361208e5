"""The branch and bound against brute force on tiny instances (noise-free and in hindsight, both release rules,
ticks and event-driven decisions), its bound against every state's true optimum, its schedules replayed, the
benchmark files, and the CP-SAT formulation against the same brute force."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mrta.bounds.node import lower_bound, tables
from mrta.evaluate import episode_seed, run_episode
from mrta.exact import branch_and_bound, hindsight, play, solve
from mrta.exact.brute import every_state
from mrta.exact.cpsat.model import ticks_until
from mrta.exact.cpsat.replay import assignments_of, replay
from mrta.exact.cpsat.solve import CpSatSettings, solve_cp_sat
from mrta.exact.protocol import (
    HINDSIGHT_FORMAT,
    HINDSIGHT_NODES,
    hindsight_set,
    load,
    result_of,
    settings_for,
    solve_set,
)
from mrta.exact.solve import SolverSettings, actions_of
from mrta.execution import ExecutionModel
from mrta.generate import GeneratorConfig, generate_instance
from mrta.schedulers import make_scheduler
from mrta.sim import MRTAEnv

pytestmark = pytest.mark.slow  # exhaustive searches, a few seconds each

TINY = GeneratorConfig(min_tasks=1, max_tasks=3)
NOMINAL = ExecutionModel().nominal()
RESULTS = Path(__file__).resolve().parents[2] / "results" / "exact"
METHODS = ("random", "gch", "mininterfere", "srpt", "cpath")


def brute_force(instance, model, seed: int = 0, check_bound: bool = False) -> float:
    """The least average completion over every action sequence the simulator accepts (``Assign`` of any size);
    with ``check_bound``, the search's bound is checked at every state against that state's own optimum."""
    env = MRTAEnv(instance, model, record_schedule=False)
    env.reset(seed=seed)
    tb = tables(instance, env._static)

    def holds(state: MRTAEnv, best: float) -> None:
        assert lower_bound(state._state, state._static, tb) <= best * (1 + 1e-12)

    return every_state(env, holds if check_bound else None) / instance.num_groups


def tiny(seed: int, robots: int = 2, groups: int = 2, max_tasks: int = 3):
    return generate_instance(robots, groups, (7, seed), GeneratorConfig(min_tasks=1, max_tasks=max_tasks))


CASES = [
    ("2 robots", tiny(0), NOMINAL),
    ("2 robots, other DAGs", tiny(1), NOMINAL),
    ("3 robots", tiny(2, robots=3), NOMINAL),
    ("coalition release", tiny(3, robots=3), ExecutionModel(release="coalition").nominal()),
    ("event-driven", tiny(4), ExecutionModel(decision_interval=0.0).nominal()),
    ("3 groups", tiny(5, groups=3, max_tasks=2), NOMINAL),
]


@pytest.mark.parametrize(("case", "instance", "model"), CASES, ids=[c[0] for c in CASES])
def test_the_search_finds_the_brute_force_optimum_and_its_bound_holds_at_every_state(case, instance, model):
    optimum = brute_force(instance, model, check_bound=True)
    result = branch_and_bound(instance, model)
    assert result.proven and result.bound == result.objective
    assert result.objective == pytest.approx(optimum, rel=1e-9)
    assert play(instance, model, result.actions).average_completion == pytest.approx(result.objective, rel=1e-12)


@settings(max_examples=120, deadline=None)
@given(
    robots=st.integers(2, 3),
    groups=st.integers(2, 3),
    seed=st.integers(0, 10**6),
    release=st.sampled_from(["robot", "coalition"]),
    interval=st.sampled_from([972.0, 0.0, 400.0, 3000.0]),
    noise_free=st.booleans(),
    episode=st.integers(0, 99),
)
def test_on_random_tiny_episodes_the_bound_holds_at_every_state_and_the_search_is_exact(
    robots, groups, seed, release, interval, noise_free, episode
):
    instance = generate_instance(robots, groups, (11, seed), GeneratorConfig(min_tasks=1, max_tasks=5 - groups))
    model = ExecutionModel(release=release, decision_interval=interval)
    model = model.nominal() if noise_free else model
    optimum = brute_force(instance, model, episode, check_bound=True)
    for depth_first in (1.0, 0.0):  # depth first alone; best first alone (no incumbent: it finds its own)
        result = branch_and_bound(instance, model, episode, depth_first=depth_first)
        assert result.proven and result.objective == pytest.approx(optimum, rel=1e-9)
        played = play(instance, model, result.actions, episode).average_completion
        assert played == pytest.approx(result.objective, rel=1e-12)


@pytest.mark.parametrize("release", ["robot", "coalition"])
def test_in_hindsight_the_search_finds_the_episodes_clairvoyant_optimum(release):
    model = ExecutionModel(release=release)  # calibrated noise and congestion
    instance = tiny(6, robots=3)
    for seed in (0, 1):
        found = hindsight(instance, model, seed, SolverSettings(rollout=False, colgen_rounds=0))
        assert found.proven and found.value == pytest.approx(brute_force(instance, model, seed, check_bound=True))
        for name in METHODS:
            assert found.bound <= run_episode(instance, make_scheduler(name), model, seed=seed)[0].average_completion


def test_a_search_stopped_depth_first_proves_the_optimum_best_first():
    instance = generate_instance(3, 3, (9, 1), GeneratorConfig(min_tasks=3, max_tasks=6))
    full = branch_and_bound(instance, NOMINAL, nodes=10**7, depth_first=1.0)
    hybrid = branch_and_bound(instance, NOMINAL, nodes=2 * full.nodes, depth_first=10 / (2 * full.nodes))
    assert full.proven and hybrid.proven and hybrid.objective == pytest.approx(full.objective, rel=1e-9)
    stopped = branch_and_bound(instance, NOMINAL, nodes=full.nodes // 4, depth_first=0.1)
    assert not stopped.proven and stopped.bound <= full.objective * (1 + 1e-12) <= stopped.objective * (1 + 1e-12)


def test_a_stopped_search_keeps_a_valid_bound_and_the_incumbent():
    instance = generate_instance(3, 3, (9, 1), GeneratorConfig(min_tasks=3, max_tasks=6))
    result = solve(instance, NOMINAL, SolverSettings(nodes=300, rollout=False))
    assert result.status != "optimal" and result.nodes == 300
    values = {name: run_episode(instance, make_scheduler(name), NOMINAL, seed=0)[0].average_completion
              for name in METHODS}  # fmt: skip
    assert result.objective <= min(values.values()) * (1 + 1e-12)
    assert result.closed_form <= result.bound <= result.objective
    full = solve(instance, NOMINAL, SolverSettings(nodes=10**7, rollout=False))
    assert full.status == "optimal" and result.bound <= full.objective * (1 + 1e-12) <= result.objective * (1 + 1e-12)
    assert play(instance, NOMINAL, result.actions).average_completion == pytest.approx(result.objective, rel=1e-12)


def test_a_recorded_episode_plays_back_from_its_actions():
    instance = generate_instance(3, 3, (10, 0), GeneratorConfig(min_tasks=2, max_tasks=8))
    for name in ("mininterfere", "srpt", "rollout"):
        original = run_episode(instance, make_scheduler(name), NOMINAL, seed=0)[0]
        assert play(instance, NOMINAL, actions_of(original)).average_completion == original.average_completion
    with pytest.raises(ValueError, match="end before"):
        play(instance, NOMINAL, actions_of(original)[:-1])


@pytest.mark.parametrize("seed", [0, 2])
def test_the_cp_sat_formulation_agrees_with_brute_force_and_replays(seed):
    instance = tiny(seed)
    result = solve_cp_sat(instance, NOMINAL, CpSatSettings(time_limit=5.0, workers=8, rollout=False))
    assert result.status == "optimal"
    assert result.objective == pytest.approx(brute_force(instance, NOMINAL), rel=1e-9)
    episode = replay(instance, NOMINAL, list(result.schedule))
    assert episode.matched
    assert episode.result.average_completion == pytest.approx(result.objective, rel=1e-12)
    original = run_episode(instance, make_scheduler("mininterfere"), NOMINAL, seed=0)[0]
    assert replay(instance, NOMINAL, assignments_of(instance, NOMINAL, original)).matched


def test_ticks_follow_the_simulators_clock():
    assert ticks_until(972.0, 972.0) == 1
    assert ticks_until(972.0 * (1 + 1e-15), 972.0) == 1
    assert ticks_until(973.0, 972.0) == 2
    assert ticks_until(0.5, 972.0) == 1


def test_the_benchmark_file_resumes_and_refuses_other_settings(tmp_path):
    lines = []
    quick = SolverSettings(nodes=1000, rollout=False)
    path = solve_set("1x1", tmp_path, quick, count=1, progress=lines.append)
    first = json.loads(path.read_text())
    solve_set("1x1", tmp_path, quick, count=2, progress=lines.append)
    data = load(path)
    assert [r["instance"] for r in data["instances"]] == [0, 1] and len(lines) == 2
    assert data["instances"][0] == first["instances"][0]  # kept, not solved again
    with pytest.raises(ValueError, match="other settings"):
        solve_set("1x1", tmp_path, SolverSettings(nodes=2000), count=2)
    (tmp_path / "bad.json").write_text("[1]")
    with pytest.raises(ValueError, match="bad.json"):
        load(tmp_path / "bad.json")
    # each scale its own stated budget, unless one is given
    assert settings_for("5x5") == SolverSettings() and settings_for("10x10").nodes == 200_000
    assert settings_for("10x10", 1000).nodes == 1000
    assert settings_for("3x3") == SolverSettings(nodes=8_000_000, depth_first=0.875)
    assert settings_for("3x3", budgets=HINDSIGHT_NODES) == SolverSettings()


def test_the_hindsight_benchmark_searches_the_episodes_every_method_plays(tmp_path, monkeypatch):
    from mrta.evaluate import evaluate
    from mrta.generate import instance_set
    from mrta.replication.experiments.optimality import hindsight_table

    path = hindsight_set("2x2", tmp_path, SolverSettings(nodes=10**6, rollout=False, colgen_rounds=0), count=2, seeds=2,
                         progress=lambda line: None)  # fmt: skip
    data = load(path, HINDSIGHT_FORMAT)
    assert all(r["proven"] for r in data["instances"])  # each bound is the episode's clairvoyant optimum
    rows = evaluate(list(METHODS), instance_set("test", 2, 2, 2), ExecutionModel(), seeds=[0, 1], workers=1)
    assert len(hindsight_table(rows, {"2x2": data})) == 1  # refuses a method below its episode's bound
    for r in rows:
        bound = next(x["bound"] for x in data["instances"] if (x["instance"], x["seed"]) == (r.instance, r.seed))
        assert r.average_completion >= bound * (1 - 1e-12)
    # and the very draws: the search resets its episode with the seed the harness resets the same episode with
    seen: list = []
    reset = MRTAEnv.reset
    monkeypatch.setattr(MRTAEnv, "reset", lambda env, seed=None: (seen.append(seed), reset(env, seed))[1])
    hindsight_set("2x2", tmp_path / "again", SolverSettings(nodes=10, rollout=False, colgen_rounds=0), count=2, seeds=2,
                  progress=lambda line: None)  # fmt: skip
    searched = set(map(tuple, seen))
    seen.clear()
    evaluate(["srpt"], instance_set("test", 2, 2, 2), ExecutionModel(), seeds=[0, 1], workers=1)
    assert searched == set(map(tuple, seen)) and len(searched) == 4


@pytest.mark.parametrize("path", sorted(RESULTS.glob("hindsight_*.json")), ids=lambda p: p.name)
def test_every_shipped_hindsight_bound_is_below_its_schedule_and_the_rules_in_the_harness(path):
    from mrta.evaluate import evaluate
    from mrta.execution import model_from_dict
    from mrta.generate import instance_set, parse_scale

    data = load(path, HINDSIGHT_FORMAT)
    bound = {}
    for row in data["instances"]:
        assert row["bound"] <= row["value"] and (row["bound"] == row["value"] or not row["proven"])
        bound[(row["instance"], row["seed"])] = row["bound"]
    instances = instance_set("test", *parse_scale(data["scale"]), max(i for i, _ in bound) + 1)
    seeds = sorted({s for _, s in bound})
    model = model_from_dict(data["settings"]["model"])
    for row in data["instances"]:  # each best schedule, known draws and all, replays to its value in its episode
        seed = episode_seed(row["seed"], row["instance"])
        played = play(instances[row["instance"]], model, row["actions"], seed).average_completion
        assert played == pytest.approx(row["value"], rel=1e-12), (row["instance"], row["seed"])
    rows = evaluate(["srpt", "mininterfere"], instances, model, seeds=seeds)
    for r in rows:
        if (r.instance, r.seed) in bound:
            assert r.average_completion >= bound[(r.instance, r.seed)] * (1 - 1e-12)


@pytest.mark.parametrize("path", sorted(RESULTS.glob("[0-9]*x*.json")), ids=lambda p: p.name)
def test_every_shipped_schedule_plays_to_its_objective_and_beats_no_bound(path):
    from mrta.execution import model_from_dict
    from mrta.generate import instance_set, parse_scale

    data = load(path)
    model = model_from_dict(data["settings"]["model"])
    robots, groups = parse_scale(data["scale"])
    count = max(r["instance"] for r in data["instances"]) + 1
    instances = instance_set("test", robots, groups, count)
    for row in data["instances"]:
        result = result_of(row)
        played = play(instances[row["instance"]], model, result.actions)
        assert played.average_completion == pytest.approx(result.objective, rel=1e-12), row["instance"]
        assert result.closed_form <= result.bound * (1 + 1e-12) and result.bound <= result.objective
        assert result.objective <= result.incumbent
