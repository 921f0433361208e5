"""Speed benchmarks against the project's targets (``make bench``, ``mrta bench``).

Figures are medians over repeated whole episodes on one core, after a warm-up
episode, so imports and first-call costs are excluded. They are measurements,
never assertions: the test suite does not time anything.
"""

from __future__ import annotations

import platform
import statistics
import time
from dataclasses import dataclass

from mrta.evaluate import run_episode
from mrta.generate import instance_set
from mrta.schedulers import make_scheduler


@dataclass(frozen=True)
class EpisodeBenchmark:
    label: str
    method: str
    robots: int
    groups: int
    target_ms: float | None


SIMULATOR_BENCHMARKS = (
    EpisodeBenchmark("episode 20x20, MinInterfere", "mininterfere", 20, 20, 20.0),
    EpisodeBenchmark("episode 20 robots x 80 groups, MinInterfere", "mininterfere", 20, 80, 100.0),
    EpisodeBenchmark("episode 20x20, GCH", "gch", 20, 20, None),
    EpisodeBenchmark("episode 20x20, Random", "random", 20, 20, None),
)


def time_episodes(bench: EpisodeBenchmark, repeats: int) -> tuple[float, float]:
    """Median wall time of one episode (ms) and the median time per decision (ms)."""
    instances = instance_set("test", bench.robots, bench.groups, min(repeats, 10))
    scheduler = make_scheduler(bench.method)
    run_episode(instances[0], scheduler, seed=0, record_schedule=False)  # warm-up
    episode_ms, decision_ms = [], []
    for i in range(repeats):
        instance = instances[i % len(instances)]
        start = time.perf_counter()
        result, _ = run_episode(instance, scheduler, seed=i, record_schedule=False)
        elapsed = (time.perf_counter() - start) * 1e3
        episode_ms.append(elapsed)
        decision_ms.append(elapsed / result.decisions)
    return statistics.median(episode_ms), statistics.median(decision_ms)


def main(repeats: int = 30) -> int:
    print(
        f"mrta benchmarks on {platform.processor() or platform.machine()}, Python {platform.python_version()}, "
        f"{repeats} episodes each (medians)"
    )
    print(f"{'benchmark':<46}{'ms/episode':>12}{'target':>9}{'ms/decision':>13}  verdict")
    for bench in SIMULATOR_BENCHMARKS:
        episode, per_decision = time_episodes(bench, repeats)
        target = f"{bench.target_ms:.0f}" if bench.target_ms else "-"
        verdict = "" if bench.target_ms is None else ("meets target" if episode <= bench.target_ms else "MISSES target")
        print(f"{bench.label:<46}{episode:>12.2f}{target:>9}{per_decision:>13.4f}  {verdict}")
    return 0
