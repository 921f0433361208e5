"""The exact pricing program of the column generation: its least priced schedule equals a brute force over every
schedule of a group on random tiny groups and prices, and the bound it gives stays below the sweep's brute-force
optima while rising above the relaxation's."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from mrta.bounds.colgen import column_generation_bound
from mrta.bounds.group_dp import price_group
from mrta.evaluate import run_episode
from mrta.exact.brute import sweep_case
from mrta.execution import ExecutionModel
from mrta.generate import instance_set
from mrta.schedulers import make_scheduler

SWEEP = Path(__file__).resolve().parents[2] / "results" / "exact" / "sweep.json"


def _brute_force(pred_mask, span, offset, prefix, m, horizon, deadline, interval) -> float:
    """Every schedule of the group, tick by tick, by plain recursion: the least completion plus priced use."""
    n, ticks = pred_mask.size, prefix.size - 1
    best = math.inf

    def allocations(tasks, free):
        if not tasks:
            yield ()
            return
        for k in range(free + 1):
            for rest in allocations(tasks[1:], free - k):
                yield ((tasks[0], k),) + rest

    def visit(t, plan):  # plan: task -> (a, k, travel class)
        nonlocal best
        if len(plan) == n:
            finish = max(a * interval + offset[i, k - 1, c] for i, (a, k, c) in plan.items())
            use = sum(k * (prefix[min(a + span[i, k - 1, c], ticks)] - prefix[a]) for i, (a, k, c) in plan.items())
            best = min(best, finish + use)
            return
        if t >= horizon:
            return
        done = {i for i, (a, k, c) in plan.items() if a + span[i, k - 1, c] <= t}
        engaged = sum(k for i, (a, k, c) in plan.items() if a + span[i, k - 1, c] > t)
        ready = [i for i in range(n) if i not in plan and all(p in done for p in range(n) if pred_mask[i] >> p & 1)]
        travel = 0 if plan else (1 if t == 0 else 2)
        for choice in allocations(ready, m - engaged):
            chosen = {i: (t, k, travel) for i, k in choice if k > 0}
            if any(span[i, k - 1, travel] < 0 or t * interval + offset[i, k - 1, travel] > deadline
                   for i, (_, k, _) in chosen.items()):  # fmt: skip
                continue
            visit(t + 1, {**plan, **chosen})

    visit(0, {})
    return best


def _random_group(rng):
    n, m = int(rng.integers(1, 5)), int(rng.integers(1, 4))
    pred_mask = np.zeros(n, np.int64)
    for v in range(n):
        for u in range(v):
            if rng.random() < 0.4:
                pred_mask[v] |= 1 << u
    interval = 1000.0
    base = rng.uniform(500, 3000, size=(n, m))  # each size's time, travel classes 0, depot, later first tick
    offset = base[:, :, None] + np.array([0.0, 539.0, 400.0])[None, None, :]
    offset[rng.random(offset.shape) < 0.1] = math.inf  # some sizes with no usable time
    span = np.where(np.isfinite(offset), np.ceil(np.where(np.isfinite(offset), offset, 0) / interval), -1)
    span = span.astype(np.int64)
    least = np.min(np.where(np.isfinite(offset), offset, 1e18), axis=(1, 2))
    tail = np.zeros(n)
    for i in range(n - 1, -1, -1):
        tail[i] = least[i] + max((tail[j] for j in range(n) if pred_mask[j] >> i & 1), default=0.0)
    horizon = int(rng.integers(2, 7))
    prefix = np.concatenate(([0.0], np.cumsum(rng.choice([0.0, 300.0, 2000.0], size=horizon + 6))))
    deadline = float(rng.choice([math.inf, 6000.0]))
    return pred_mask, span, np.where(np.isfinite(offset), offset, math.inf), tail, prefix, m, horizon, deadline


@pytest.mark.parametrize("seed", range(4))
def test_the_program_equals_a_brute_force_over_every_schedule(seed):
    rng = np.random.default_rng((41, seed))
    for _ in range(60):
        pred_mask, span, offset, tail, prefix, m, horizon, deadline = _random_group(rng)
        expected = _brute_force(pred_mask, span, offset, prefix, m, horizon, deadline, 1000.0)
        a_of, k_of = np.full(pred_mask.size, -1, np.int16), np.full(pred_mask.size, -1, np.int16)
        value = price_group(pred_mask, span, offset, tail, prefix, m, horizon, deadline, 1000.0, math.inf,
                            100_000, a_of, k_of)  # fmt: skip
        assert value == pytest.approx(expected, rel=1e-12) if expected < math.inf else value == math.inf
        if value < math.inf:  # an incumbent at the least value leaves nothing cheaper to find
            assert price_group(pred_mask, span, offset, tail, prefix, m, horizon, deadline, 1000.0,
                               value * (1 - 1e-12), 100_000, a_of, k_of) == math.inf  # fmt: skip
            again = price_group(pred_mask, span, offset, tail, prefix, m, horizon, deadline, 1000.0,
                                value * (1 + 1e-9), 100_000, a_of, k_of)  # fmt: skip
            assert again == pytest.approx(value, rel=1e-12)
        capped = price_group(pred_mask, span, offset, tail, prefix, m, horizon, deadline, 1000.0, math.inf, 0, a_of,
                             k_of)  # fmt: skip
        assert math.isnan(capped) or capped == value  # out of states: no value rather than a wrong one


@pytest.mark.slow
def test_the_exact_bound_stays_below_the_optimum_and_above_the_relaxation():
    rows = [r for r in json.loads(SWEEP.read_text())["cases"][:60] if r["interval"] > 0 and not r["noisy"]]
    for row in rows:  # the brute force's optima: tiny cases
        instance, model, episode, _ = sweep_case(row["case"])
        assert column_generation_bound(instance, model, episode, exact_states=100_000).bound <= row["optimum"] * (
            1 + 1e-9
        ), row["case"]
    # a benchmark instance, where a group's branches would engage more robots than there are: the bound rises
    instance, model = instance_set("test", 3, 3)[4], ExecutionModel().nominal()
    exact = column_generation_bound(instance, model, exact_states=100_000)
    relaxed = column_generation_bound(instance, model)
    assert exact.converged and relaxed.converged and exact.bound > relaxed.bound * 1.02
    for name in ("srpt", "cpath", "gch"):
        value = run_episode(instance, make_scheduler(name), model)[0].average_completion
        assert exact.bound <= value * (1 + 1e-12), name


def test_the_benchmark_command_writes_the_exact_bound_apart(tmp_path, capsys):
    from mrta.cli import main

    args = ["exact", "colgen", "2x2", "--count", "1", "--out", str(tmp_path)]
    assert main([*args, "--exact-states", "10000"]) == 0
    data = json.loads((tmp_path / "colgen_exact_2x2.json").read_text())
    assert data["settings"]["exact_states"] == 10_000 and len(data["instances"]) == 1
    assert all(r["bound"] <= r["upper"] for r in data["instances"])
    assert not (tmp_path / "colgen_2x2.json").exists()  # the relaxation's file is another file
    assert main(args) == 0 and "exact_states" not in json.loads((tmp_path / "colgen_2x2.json").read_text())["settings"]
