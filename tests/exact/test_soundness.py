"""The exact search's claims against brute force on tiny cases built to break its shortcuts (transpositions,
pruning by bound, a stopped search's bound), the shipped sweep's counts, and the compiled-code cache's key."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mrta.exact import branch_and_bound, play, solve
from mrta.exact.brute import brute_force, check_case, sweep_case
from mrta.exact.search import state_key
from mrta.execution import ExecutionModel
from mrta.generate import GeneratorConfig, generate_instance
from mrta.sim import Assign, MRTAEnv

pytestmark = pytest.mark.slow  # brute force over every action sequence, seconds per case

ROOT = Path(__file__).resolve().parents[2]
SWEEP = ROOT / "results" / "exact" / "sweep.json"


def test_robots_swapped_are_another_state():
    """The simulator breaks ties by robot id: a twin with two robots' places swapped has other futures, so the
    search must not take one for the other (it did, and called a worse schedule optimal)."""
    instance = generate_instance(2, 4, (32, 12), GeneratorConfig(min_tasks=1, max_tasks=2))
    model = ExecutionModel(noise_std=0.0)
    env = MRTAEnv(instance, model, record_schedule=False)
    env.reset(seed=0)
    env.step(Assign(4, 1))
    env.step(Assign(3, 1))  # two robots, each in a group of its own
    twin = env._state._replace(location=env._state.location[::-1].copy())
    assert env._state.location[0] != env._state.location[1]
    assert state_key(env._state, np.uint64(1)) != state_key(twin, np.uint64(1))  # the search's own seed type


def test_the_counterexample_to_robot_symmetry_is_solved_to_its_optimum():
    instance = generate_instance(2, 4, (32, 12), GeneratorConfig(min_tasks=1, max_tasks=2))
    model = ExecutionModel(noise_std=0.0)
    better = play(instance, model, [(4, 1), (3, 1), (0, 1), (5, 1), (2, 2), (1, 2)]).average_completion
    optimum, _ = brute_force(instance, model)
    assert optimum == pytest.approx(better, rel=1e-12)
    found = solve(instance, model)
    assert found.status == "optimal" and found.objective == pytest.approx(optimum, rel=1e-9)
    assert found.bound <= optimum * (1 + 1e-12)
    assert branch_and_bound(instance, model).objective == pytest.approx(optimum, rel=1e-9)


@pytest.mark.parametrize("start", range(0, 12, 6))
def test_on_the_sweeps_first_cases_no_verdict_is_wrong_and_no_bound_above_the_optimum(start):
    for index in range(start, start + 6):  # the shipped sweep holds the rest
        row = check_case(index)
        assert not row["wrong_optimal"] and not row["bound_above"], row
        assert row["proven"], row


def test_the_sweep_covers_every_shape_and_model_variant():
    seen = {(a["robots"], a["groups"], a["release"], a["interval"], a["noisy"]) for a in
            (sweep_case(i)[3] for i in range(400))}  # fmt: skip
    assert len(seen) == 4 * 2 * 4 * 2


def test_the_shipped_sweep_found_no_wrong_verdict_and_no_bound_above_the_optimum():
    data = json.loads(SWEEP.read_text())
    summary = data["summary"]
    checked = [r for r in data["cases"] if not r.get("skipped")]
    assert summary["cases"] >= 1000 and summary["cases"] == len(checked)
    assert summary["skipped"] == len(data["cases"]) - len(checked) and all(r["states"] > 0 for r in data["cases"])
    assert summary["wrong_optimal"] == 0 and summary["bound_above"] == 0
    assert all(not r["wrong_optimal"] and not r["bound_above"] for r in data["cases"])


PROBE_CALLEE = "from numba import njit\n\n\n@njit(cache=True)\ndef value():\n    return {}\n"
PROBE_CALLER = """\
import mrta.core  # noqa: F401  (the cache folder first)
from numba import njit

from mrta.exact.probe_callee import value


@njit(cache=True)
def twice():
    return 2 * value()
"""


@pytest.mark.parametrize("shared", [False, True], ids=["user cache", "NUMBA_CACHE_DIR"])
def test_a_cached_caller_recompiles_when_a_callee_in_another_file_changes(tmp_path, shared):
    package = tmp_path / "src" / "mrta"
    shutil.copytree(ROOT / "mrta", package, ignore=shutil.ignore_patterns("__pycache__"))
    (package / "exact" / "probe_caller.py").write_text(PROBE_CALLER)
    env = {**os.environ, "PYTHONPATH": str(tmp_path / "src"), "XDG_CACHE_HOME": str(tmp_path / "xdg")}
    if shared:
        env["NUMBA_CACHE_DIR"] = str(tmp_path / "shared")
    else:
        env.pop("NUMBA_CACHE_DIR", None)
    code = "from mrta.exact.probe_caller import twice; print(twice())"

    def run() -> str:
        done = subprocess.run([sys.executable, "-c", code], env=env, cwd=tmp_path, capture_output=True, text=True,
                              timeout=300)  # fmt: skip
        assert done.returncode == 0, done.stderr
        return done.stdout.strip()

    (package / "exact" / "probe_callee.py").write_text(PROBE_CALLEE.format(1))
    assert run() == "2"
    assert run() == "2"  # from the cache
    (package / "exact" / "probe_callee.py").write_text(PROBE_CALLEE.format(5))
    assert run() == "10"
    cached = tmp_path / ("shared" if shared else "xdg/mrta-numba")
    assert len([p for p in cached.iterdir() if p.is_dir()]) == 2  # one folder per version of the sources
