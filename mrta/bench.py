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
from mrta.nn.policy import DAGGER_POLICY, EXTENDED_POLICY, PolicyConfig
from mrta.schedulers import Rollout, make_scheduler


@dataclass(frozen=True)
class SpeedupBenchmark:
    """The compiled core against the pure-Python reference it replaced (:mod:`mrta.reference`), in the same run:
    whole episodes of a rule, or decisions of a search on the same states."""

    label: str
    method: str
    robots: int
    groups: int
    target: float
    """The least speed-up (reference time over compiled time) the core must reach."""
    noise: bool = False
    samples: int | None = None
    """A search's Monte Carlo samples per candidate (``None``: the scheduler's default)."""


EPISODE_SPEEDUPS = (
    SpeedupBenchmark("episode 20x20, srpt", "srpt", 20, 20, 30.0, noise=True),
    SpeedupBenchmark("episode 20x20, MinInterfere", "mininterfere", 20, 20, 5.0, noise=True),
    SpeedupBenchmark("episode 20 robots x 80 groups, MinInterfere", "mininterfere", 20, 80, 5.0, noise=True),
    SpeedupBenchmark("episode 20x20, GCH", "gch", 20, 20, 5.0, noise=True),
    SpeedupBenchmark("episode 20x20, Random", "random", 20, 20, 5.0, noise=True),
)
DECISION_SPEEDUPS = (
    SpeedupBenchmark("rollout decision 5x5, no noise (64 rollouts)", "rollout", 5, 5, 20.0),
    SpeedupBenchmark("rollout decision 10x10, no noise (64 rollouts)", "rollout", 10, 10, 20.0),
    SpeedupBenchmark("rollout decision 10x10, noise (4 x 16 samples)", "rollout", 10, 10, 20.0, noise=True),
    SpeedupBenchmark("lookahead decision 10x10, noise", "lookahead", 10, 10, 20.0, noise=True),
)


def _model(noise: bool):
    from mrta.execution import ExecutionModel

    return ExecutionModel() if noise else ExecutionModel().nominal()


def _reference_scheduler(method: str, samples: int | None = None):
    from mrta.reference import rules as reference

    factories = {
        "srpt": reference.ShortestRemainingWork,
        "cpath": reference.ShortestCriticalPath,
        "mininterfere": reference.MinInterfere,
        "gch": reference.GreedyConstructive,
        "random": reference.RandomScheduler,
        "rollout": lambda: reference.Rollout(samples=samples),
        "lookahead": reference.Lookahead,
    }
    return factories[method]()


def time_episode_speedup(bench: SpeedupBenchmark, repeats: int) -> tuple[float, float]:
    """Median wall time of one whole episode (ms) on the compiled core and on the reference, the same episodes.
    Each instance is played once first: the core tabulates an instance's nominal times once (every later episode
    of any method reads them), the reference in every episode, as the simulator it replaced did."""
    from mrta.reference.sim import run_reference_episode

    model = _model(bench.noise)
    instances = instance_set("test", bench.robots, bench.groups, min(repeats, 10))
    compiled, reference = make_scheduler(bench.method), _reference_scheduler(bench.method)
    for instance in instances:  # warm-up
        run_episode(instance, compiled, model, seed=0, record_schedule=False)
    times: tuple[list[float], list[float]] = ([], [])
    for i in range(repeats):
        instance = instances[i % len(instances)]
        for out, play in ((times[0], run_episode), (times[1], run_reference_episode)):
            start = time.perf_counter()
            play(instance, compiled if play is run_episode else reference, model, i, record_schedule=False)
            out.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times[0]), statistics.median(times[1])


def search_states(robots: int, groups: int, noise: bool, count: int) -> list:
    """``count`` observations of ``srpt`` test episodes, spread over each episode, where a search has a choice."""
    from mrta.sim import MRTAEnv

    model = _model(noise)
    rule = make_scheduler("srpt")
    states = []
    for i, instance in enumerate(instance_set("test", robots, groups, 10)):
        env = MRTAEnv(instance, model, record_schedule=False)
        obs, _ = env.reset(seed=i)
        episode = []
        while not env.done:
            if obs.num_free > 0 and len(obs.executable) > 1:
                episode.append(obs)
            obs, *_ = env.step(rule.act(obs))
        states.extend(episode[:: max(1, len(episode) // 4)][:4])
        if len(states) >= count:
            break
    return states[:count]


def time_decision_speedup(bench: SpeedupBenchmark, states: int) -> tuple[float, float]:
    """Median time of one search decision (ms) on the compiled core and on the reference, on the same states."""
    compiled = make_scheduler(bench.method) if bench.samples is None else Rollout(samples=bench.samples)
    reference = _reference_scheduler(bench.method, bench.samples)
    observations = search_states(bench.robots, bench.groups, bench.noise, states)
    times: tuple[list[float], list[float]] = ([], [])
    compiled.reset(observations[0].instance, 0)
    compiled.act(observations[0])  # warm-up
    for obs in observations:
        for scheduler, out in ((compiled, times[0]), (reference, times[1])):
            scheduler.reset(obs.instance, 0)
            start = time.perf_counter()
            scheduler.act(obs)
            out.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times[0]), statistics.median(times[1])


def cold_compile_seconds() -> float:
    """Seconds a fresh process takes to compile every path of the core (:mod:`mrta.warmup`) with an empty
    cache (a temporary ``NUMBA_CACHE_DIR``, so the project's own cache is left as it is)."""
    import os
    import subprocess
    import sys
    import tempfile

    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "mrta.warmup"], env=env, check=True, capture_output=True)
        return time.perf_counter() - start


def _speedup_line(label: str, compiled: float, reference: float, target: float) -> str:
    ratio = reference / compiled
    verdict = "meets target" if ratio >= target else "MISSES target"
    return f"{label:<50}{compiled:>10.3f}{reference:>11.2f}{ratio:>8.1f}x{target:>7.0f}x  {verdict}"


@dataclass(frozen=True)
class DecisionBenchmark:
    label: str
    robots: int
    groups: int
    target_ms: float
    policy: PolicyConfig = PolicyConfig()
    """The network timed (its weights do not change its cost)."""


DECISION_BENCHMARKS = (
    DecisionBenchmark("paper policy decision 20x20", 20, 20, 1.5),
    DecisionBenchmark("paper policy decision 20 robots x 80 groups", 20, 80, 3.0),
    DecisionBenchmark("extended policy decision 20x20", 20, 20, 2.0, EXTENDED_POLICY),
    DecisionBenchmark("DAgger policy decision 20x20 (96 wide)", 20, 20, 2.0, DAGGER_POLICY),
)

TRAINING_TARGET = 1000.0
"""Env steps per second of a 20x20 paper-preset training iteration on one thread: 1.5x the 600 to 700 measured
before the fast collation (issue of the learned scheduler)."""


def time_policy_decisions(bench: DecisionBenchmark, episodes: int) -> tuple[float, float]:
    """Median time of one policy decision and of one MinInterfere decision (ms), on the same episodes, one thread.

    The network's weights do not change its cost, so a freshly initialised policy is timed."""
    import torch

    from mrta.nn.policy import SchedulingPolicy
    from mrta.nn.scheduler import PolicyScheduler

    torch.set_num_threads(1)
    torch.manual_seed(0)
    policy = PolicyScheduler(SchedulingPolicy(bench.policy))
    baseline = make_scheduler("mininterfere")
    instances = instance_set("test", bench.robots, bench.groups, episodes)
    run_episode(instances[0], policy, seed=0, record_schedule=False)  # warm-up
    policy_ms, baseline_ms = [], []
    for i, instance in enumerate(instances):
        policy_ms.extend(run_episode(instance, policy, seed=i, record_schedule=False)[1] * 1e3)
        baseline_ms.extend(run_episode(instance, baseline, seed=i, record_schedule=False)[1] * 1e3)
    return statistics.median(policy_ms), statistics.median(baseline_ms)


def time_decision_stages(bench: DecisionBenchmark, episodes: int) -> dict[str, float]:
    """Median time (ms) of each of :data:`~mrta.nn.scheduler.DECODER_STAGES` over every decision of ``episodes`` test
    episodes, one thread, a fresh policy: where a decision's time goes, for the decision-time target. Each decision
    is :meth:`~mrta.nn.scheduler.PolicyScheduler.act`'s own, timed by the decoder's marks."""
    import torch

    from mrta.nn.policy import SchedulingPolicy
    from mrta.nn.scheduler import DECODER_STAGES, PolicyScheduler
    from mrta.sim import SetParallelism

    torch.set_num_threads(1)
    torch.manual_seed(0)
    times: dict[str, list[float]] = {stage: [] for stage in DECODER_STAGES}

    class Staged(PolicyScheduler):
        @torch.inference_mode()
        def act(self, obs):
            decoder = self.decoder(obs)
            marks = [time.perf_counter()]
            action = SetParallelism(*decoder.greedy(obs, marks))
            # No marks where the decoder took the full pass (not a simulator state).
            for stage, start, end in zip(DECODER_STAGES, marks[:-1], marks[1:], strict=False):
                times[stage].append((end - start) * 1e3)
            return action

    staged = Staged(SchedulingPolicy(bench.policy))
    instances = instance_set("test", bench.robots, bench.groups, episodes)
    run_episode(instances[0], staged, seed=0, record_schedule=False)  # warm-up
    for values in times.values():
        values.clear()
    for i, instance in enumerate(instances):
        run_episode(instance, staged, seed=i, record_schedule=False)
    return {stage: statistics.median(values) for stage, values in times.items()}


SEARCH_SCALES = ((5, 5), (10, 10))
SEARCH_RATIO_TARGET = 0.1
"""A learned policy that amortizes the search may take at most a tenth of the search's time per decision."""


def time_search_decisions(
    robots: int, groups: int, episodes: int, network: PolicyConfig = DAGGER_POLICY
) -> tuple[float, float]:
    """Median time of one noise-free ``rollout`` decision and of one decision of the policy that amortizes it (ms;
    by default the DAgger policy's network), on the same test episodes without noise, one thread (the policy's
    weights do not change its cost, so a fresh one is timed)."""
    import torch

    from mrta.execution import ExecutionModel
    from mrta.nn.policy import SchedulingPolicy
    from mrta.nn.scheduler import PolicyScheduler

    torch.set_num_threads(1)
    torch.manual_seed(0)
    model = ExecutionModel().nominal()
    policy = PolicyScheduler(SchedulingPolicy(network))
    search = make_scheduler("rollout")
    instances = instance_set("test", robots, groups, episodes)
    out = []
    for scheduler in (search, policy):
        run_episode(instances[0], scheduler, model, seed=0, record_schedule=False)  # warm-up
        times = [
            run_episode(inst, scheduler, model, seed=i, record_schedule=False)[1] for i, inst in enumerate(instances)
        ]
        out.append(statistics.median(t for per_episode in times for t in per_episode) * 1e3)
    return out[0], out[1]


def training_throughput(robots: int, groups: int, iterations: int = 3) -> tuple[float, float]:
    """Environment steps per second of whole REINFORCE iterations (rollouts and update, the paper preset's 8
    rollouts), and seconds per iteration, medians over ``iterations`` after a warm-up, on one thread (as ``mrta
    train`` runs by default)."""
    import tempfile
    from pathlib import Path

    import torch

    from mrta.training.config import TrainConfig
    from mrta.training.loop import train

    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as folder:
        config = TrainConfig(
            robots=robots,
            groups=groups,
            iterations=iterations + 1,
            validate_every=iterations + 1,
            validation_instances=1,
        )
        state = train(config, Path(folder) / "bench.pt", progress=False)
    rows = state.log[1:-1] or state.log[1:]  # the last iteration also validates; the first warms up
    return (
        statistics.median(r["time/env_steps_per_second"] for r in rows),
        statistics.median(r["time/seconds"] for r in rows),
    )


RAY_OVERHEAD_TARGET = 1.2
"""Ray with 2 workers may take at most 1.2 times the local pool's 2 workers on the same evaluation."""
RAY_SCALING_TARGET = 1.7
"""Ray with 2 workers must be at least 1.7 times as fast as Ray with 1."""


BACKEND_WORKLOAD = ("rollout", 5, 5, 60)
"""The evaluation the backends are timed on: ``rollout`` without noise on 60 test instances at 5x5, seconds of work
(a MinInterfere evaluation, the workload before the compiled core, now takes a tenth of a second: too little to
time a backend by)."""


def _warm_worker() -> None:
    """A Ray worker's warm-up: the package and the compiled core loaded, then a second, so that the two warm-up
    tasks run on two workers."""
    from mrta import warmup

    warmup.load()
    time.sleep(1.0)


def backend_times() -> dict[str, float]:
    """Wall seconds of the :data:`BACKEND_WORKLOAD` evaluation: the local pool with 2 workers, and Ray with 2 and
    with 1 (the local Ray instance started and both its workers warmed up first, outside the timing: a forked
    local worker inherits the imported package, a Ray worker imports it once, at its first job)."""
    from mrta import cluster
    from mrta.evaluate import evaluate

    method, robots, groups, count = BACKEND_WORKLOAD
    chosen = instance_set("test", robots, groups, count)
    model = _model(noise=False)
    ray = cluster.connect(2)
    # Warm-up: both of Ray's workers at once (two tasks that wait for each other's start), each importing the package
    # and loading the compiled core; else a worker could start cold inside the timing.
    ray.get([ray.remote(num_cpus=1)(_warm_worker).remote() for _ in range(2)])
    evaluate([method], chosen[:8], model, workers=2, backend="ray")
    out = {}
    try:
        for label, backend, workers in (("local, 2 workers", "local", 2), ("ray, 2 workers", "ray", 2),
                                        ("ray, 1 worker", "ray", 1)):  # fmt: skip
            started = time.perf_counter()
            evaluate([method], chosen, model, workers=workers, backend=backend)
            out[label] = time.perf_counter() - started
    finally:
        cluster.shutdown()
    return out


def main(repeats: int = 30) -> int:
    print(
        f"mrta benchmarks on {platform.processor() or platform.machine()}, Python {platform.python_version()}, "
        f"{repeats} episodes each (medians)"
    )
    print(f"{'compiled core vs reference (ms, median)':<50}{'compiled':>10}{'reference':>11}{'speed-up':>9}"
          f"{'target':>8}  verdict")  # fmt: skip
    for bench in EPISODE_SPEEDUPS:
        print(_speedup_line(bench.label, *time_episode_speedup(bench, max(3, repeats // 3)), bench.target))
    for bench in DECISION_SPEEDUPS:
        print(_speedup_line(bench.label, *time_decision_speedup(bench, states=max(4, repeats // 3)), bench.target))
    print(f"compiling every path of the core with an empty cache (once per machine): {cold_compile_seconds():.0f} s")
    print()
    print(f"{'benchmark':<46}{'ms/decision':>12}{'target':>9}{'MinInterfere':>13}{'ratio':>7}  verdict")
    for bench in DECISION_BENCHMARKS:
        policy_ms, baseline_ms = time_policy_decisions(bench, episodes=max(2, repeats // 10))
        verdict = "meets target" if policy_ms <= bench.target_ms else "MISSES target"
        print(
            f"{bench.label:<46}{policy_ms:>12.3f}{bench.target_ms:>9.1f}{baseline_ms:>13.4f}"
            f"{policy_ms / baseline_ms:>7.0f}  {verdict}"
        )
    print("(the paper: 5.9 ms per decision for its policy and 1.8 ms for MinInterfere at 20x20, i9-9900k + RTX 3090)")
    staged = DECISION_BENCHMARKS[-1]
    stages = time_decision_stages(staged, episodes=max(2, repeats // 10))
    print(f"{staged.label}, median ms per stage: " + ", ".join(f"{k} {v:.3f}" for k, v in stages.items()))
    print()
    print(f"{'benchmark (no noise)':<46}{'rollout ms':>12}{'policy ms':>10}{'ratio':>8}{'target':>8}  verdict")
    for robots, groups in SEARCH_SCALES:
        search_ms, policy_ms = time_search_decisions(robots, groups, episodes=max(2, repeats // 10))
        ratio = policy_ms / search_ms
        verdict = "meets target" if ratio <= SEARCH_RATIO_TARGET else "MISSES target"
        print(f"{f'DAgger policy vs rollout search {robots}x{groups}':<46}{search_ms:>12.2f}{policy_ms:>10.3f}"
              f"{ratio:>8.3f}{SEARCH_RATIO_TARGET:>8.2f}  {verdict}")  # fmt: skip
    print()
    steps, seconds = training_throughput(20, 20)
    verdict = "meets target" if steps >= TRAINING_TARGET else "MISSES target"
    print(
        f"training 20x20 (8 rollouts, batched update, one thread): {steps:.0f} env steps/s (target "
        f"{TRAINING_TARGET:.0f}), {seconds:.1f} s per iteration  {verdict}"
    )
    print()
    try:
        times = backend_times()
    except Exception as exc:  # the ray extra absent, or no local instance can start here
        print(f"Ray backend: not measured ({type(exc).__name__}: {exc})")
        return 0
    method, robots, groups, count = BACKEND_WORKLOAD
    for label, seconds in times.items():
        print(f"{method} {robots}x{groups} without noise, {count} instances, {label:<16} {seconds:6.2f} s")
    overhead = times["ray, 2 workers"] / times["local, 2 workers"]
    scaling = times["ray, 1 worker"] / times["ray, 2 workers"]
    print(f"Ray overhead (ray 2 / local 2): {overhead:.2f}x (target at most {RAY_OVERHEAD_TARGET}x)  "
          f"{'meets target' if overhead <= RAY_OVERHEAD_TARGET else 'MISSES target'}")  # fmt: skip
    print(f"Ray scaling (ray 1 / ray 2): {scaling:.2f}x (target at least {RAY_SCALING_TARGET}x)  "
          f"{'meets target' if scaling >= RAY_SCALING_TARGET else 'MISSES target'}")  # fmt: skip
    return 0
