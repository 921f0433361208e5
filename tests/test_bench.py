"""``make bench``'s measurements run at tiny sizes (they are never timed here: a benchmark is not a test).

Each was once broken only in ``make bench`` itself: the training throughput's config stopped validating when
``validate_every`` gained its ceiling, and nothing else ran it."""

from dataclasses import replace

from mrta import bench
from mrta.nn.scheduler import DECODER_STAGES


def test_training_throughput_runs_a_tiny_training():
    steps_per_second, seconds = bench.training_throughput(3, 3, iterations=1)
    assert steps_per_second > 0 and seconds > 0


def test_policy_and_search_decisions_are_timed():
    narrow = replace(bench.EXTENDED_POLICY, embed_channels=8, hidden_channels=8)
    tiny = bench.DecisionBenchmark("tiny", 3, 3, 1.0, narrow)
    policy_ms, baseline_ms = bench.time_policy_decisions(tiny, episodes=1)
    assert policy_ms > 0 and baseline_ms > 0
    search_ms, policy_ms = bench.time_search_decisions(3, 3, episodes=1, network=narrow)
    assert search_ms > 0 and policy_ms > 0


def test_the_core_and_its_reference_are_timed_on_the_same_episodes_and_states():
    compiled, reference = bench.time_episode_speedup(bench.SpeedupBenchmark("tiny", "srpt", 3, 3, 1.0), repeats=2)
    assert compiled > 0 and reference > 0
    tiny = bench.SpeedupBenchmark("tiny", "rollout", 3, 3, 1.0, noise=True, samples=2)
    compiled, reference = bench.time_decision_speedup(tiny, states=2)
    assert compiled > 0 and reference > 0


def test_a_decision_is_timed_stage_by_stage():
    narrow = replace(bench.EXTENDED_POLICY, embed_channels=8, hidden_channels=8)
    stages = bench.time_decision_stages(bench.DecisionBenchmark("tiny", 3, 3, 1.0, narrow), episodes=1)
    assert list(stages) == list(DECODER_STAGES) and all(ms > 0 for ms in stages.values())
