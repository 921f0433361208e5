from __future__ import annotations

import pytest

from mrta.evaluate import EpisodeRecord
from mrta.replication.experiments import self_improvement as si


def record(method: str, instance: int, value: float, seed: int = 0, scale: tuple[int, int] = (3, 3)) -> EpisodeRecord:
    return EpisodeRecord(method, *scale, instance, seed, value, value, 9, 1.0)


def test_a_variant_is_a_policy_and_a_search_and_reads_the_nearest_smaller_trained_scale_elsewhere():
    best = si.variant("slim_own_best_of_16")
    assert (best.run, best.width, best.samples) == ("slim/{scale}-own", 1, 16)
    assert best.run_at("3x3") == "slim/3x3-own" and si.variant("dagger").run_at("10x10") == "dagger/10x10-ppo"
    assert best.run_at("4x4") == "slim/3x3-own" and best.run_at("20x20") == "slim/10x10-own"
    assert si.variant("dagger").run_at("3x3") == "dagger/5x5-ppo"  # none smaller: the smallest
    assert si.variant("slim_own_seed1").run_at("10x10") == "slim/5x5-own-seed1"
    with pytest.raises(KeyError, match="not a policy"):
        si.variant("dagger_best_of_3")


def test_the_gap_is_to_the_best_of_the_file_and_every_method():
    benchmark = {"3x3": {"instances": [{"instance": 0, "objective": 100.0, "status": "optimal"},
                                       {"instance": 1, "objective": 200.0, "status": "feasible"}]}}  # fmt: skip
    rows = [record("srpt", 0, 110.0), record("srpt", 1, 220.0), record("policy", 0, 100.0), record("policy", 1, 190.0)]
    table = {r["method"]: r for r in si.noise_free_table(rows, benchmark)}
    assert table["policy"]["gap"] == pytest.approx(0.0)  # instance 1's best is the policy's own 190
    assert table["srpt"]["gap"] == pytest.approx((0.1 + 220 / 190 - 1) / 2)
    assert table["srpt"]["proven_optimal"] == 1
    upper = {"3x3": {"instances": [{"instance": 0, "upper": 120.0}]}}  # a column-generation file
    assert si.noise_free_table([record("srpt", 0, 110.0)], upper)[0]["gap"] == 0.0


def test_versus_srpt_is_paired_over_the_episodes():
    rows = [record("srpt", i, v) for i, v in enumerate((100.0, 200.0))]
    rows += [record("policy", i, v) for i, v in enumerate((90.0, 190.0))]
    table = {r["method"]: r for r in si.versus_srpt_table(rows)}
    assert table["srpt"]["vs_srpt"] == 0.0 and table["policy"]["vs_srpt"] == pytest.approx(-10 / 150)
    assert table["policy"]["vs_srpt_ci95"] == pytest.approx(0.0)  # the same difference in both episodes


def test_the_training_table_reads_each_runs_log():
    rows = si.training_table(names=("slim/5x5-own", "slim/5x5-own-ppo"))
    assert rows[0]["after"] == "dagger/5x5-ppo" and rows[0]["iterations"] == 400 and rows[0]["decisions"] > 0
    assert rows[0]["best_validation"] <= rows[0]["first_validation"]
    assert [r["validated"] for r in rows] == ["no noise", "calibrated noise"]


def test_the_seeds_spread_is_over_the_recipes_seeds_at_each_scale():
    table = [{"scale": "5x5", "method": m, "gap": g} for m, g in zip(si.SEED_POLICIES, (0.01, 0.02, 0.03), strict=True)]
    table.append({"scale": "5x5", "method": "srpt", "gap": 0.5})
    table.append({"scale": "3x3", "method": "slim_own", "gap": 0.1})  # one seed only there: no spread
    (row,) = si.seed_spread(table, "gap")
    assert (row["scale"], row["seeds"], row["lowest"], row["highest"]) == ("5x5", 3, 0.01, 0.03)
    assert row["mean"] == pytest.approx(0.02) and row["ci95"] > 0


def test_each_run_starts_from_its_starts_score_at_its_own_scale(monkeypatch):
    scored = []
    monkeypatch.setattr("mrta.training.checkpoint.load_policy", lambda path: (path, None))
    monkeypatch.setattr("mrta.training.loop.validate", lambda policy, config, validation: scored.append(
        (policy.name, config.robots)) or 10.0 * config.robots + (config.model.noise_std > 0))  # fmt: skip
    starts = si.start_validation(names=("slim/3x3-own", "slim/5x5-search", "slim/5x5-own", "slim/5x5-own-seed1",
                                        "slim/5x5-own-ppo"))  # fmt: skip
    assert starts == {"slim/3x3-own": 30.0, "slim/5x5-search": 50.0, "slim/5x5-own": 50.0, "slim/5x5-own-seed1": 50.0,
                      "slim/5x5-own-ppo": 51.0}  # fmt: skip
    # one score per start, scale and model: slim/5x5-own starts a noise-free run and a noisy one
    assert scored == [("5x5-own.pt", 3), ("5x5-own.pt", 5), ("5x5-ppo.pt", 5), ("5x5-own.pt", 5)]


def test_the_noisy_comparison_reads_a_references_known_episodes_and_runs_the_rest():
    from mrta.execution import ExecutionModel

    known = [record("srpt", i, 1.0 + i, scale=(2, 2)) for i in range(3)]  # notebook 05's, on more instances
    known += [record("srpt", 0, 7.0, seed=1, scale=(2, 2)), record("gch", 0, 5.0, scale=(2, 2))]  # another seed; short
    rows = si.noisy_episodes(["2x2"], 2, ExecutionModel(), {}, references=("srpt", "gch"), known=known)
    assert [(r.method, r.instance) for r in rows] == [("srpt", 0), ("srpt", 1), ("gch", 0), ("gch", 1)]
    assert [r.average_completion for r in rows[:2]] == [1.0, 2.0]  # read, not run
    assert rows[2].average_completion > 1000  # gch's known episodes do not cover the set: it ran


def test_the_bound_gap_is_to_the_best_of_the_file_and_every_method():
    benchmark = {"3x3": {"instances": [{"instance": 0, "objective": 100.0, "bound": 90.0},
                                       {"instance": 1, "upper": 200.0, "bound": 150.0}]}}  # fmt: skip
    gap, _ = si.bound_gaps([record("policy", 1, 180.0)], benchmark)["3x3"]
    assert gap == pytest.approx((0.1 + 30 / 180) / 2)
    assert "below the best known by 3x3 13.3%" in si.noise_free_markdown([], "test", bounds={"3x3": (0.133, 0.01)})


def test_the_exact_teacher_is_a_reference_by_its_class_and_the_others_by_name():
    from mrta.exact.replan import ExactReplanning

    assert si.schedulers("3x3", {}, references=("srpt", si.EXACT)) == {"srpt": "srpt", si.EXACT: ExactReplanning}
