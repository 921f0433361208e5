"""The tables beyond the paper, on small hand-made episode sets."""

import pytest
from conftest import episode_rows

from mrta.evaluate import EpisodeRecord, write_csv
from mrta.replication import claims
from mrta.replication.experiments import strong
from mrta.stats import read_episodes


def episodes(values: dict[str, list[float]], groups=5) -> list[EpisodeRecord]:
    return episode_rows(values, 5, groups, makespan_factor=1.5, decisions=40, ms=0.01)


def test_episode_files_read_back_exactly(tmp_path):
    rows = episodes({"mininterfere": [50000.5, 51000.25], "srpt": [40000.0, 41000.0]})
    write_csv(rows, tmp_path / "rows.csv")
    assert read_episodes(tmp_path / "rows.csv") == rows


def test_strength_table_pairs_every_method_with_mininterfere_and_the_policy_with_the_best():
    rows = episodes(
        {
            "mininterfere": [50000.0, 60000.0, 55000.0],
            "srpt": [40000.0, 48000.0, 44000.0],
            "cpath": [41000.0, 49000.0, 45000.0],
            "policy": [42000.0, 50000.0, 46000.0],
            "extended": [39000.0, 47500.0, 43000.0],
        }
    )
    (row,) = strong.strength_table(rows)
    assert row.best_classical == "srpt"
    rel, half = row.vs_mininterfere["srpt"]
    assert rel == pytest.approx(-11000 / 55000) and half > 0
    rel, half = row.learned_vs_best["policy"]
    assert rel == pytest.approx(2000 / 44000) and half == pytest.approx(0.0, abs=1e-9)
    rel, half = row.learned_vs_best["extended"]
    assert rel + half < 0
    text = strong.strength_markdown([row], "cmd")
    assert "SRPT (ours)" in text and "**worse**" in text and "**better**" in text and "Made by: `cmd`" in text
    header = strong.strength_csv([row]).splitlines()[0]
    assert "srpt_vs_mininterfere" in header and "policy_vs_best" in header and "extended_vs_best_ci95" in header


def test_without_a_learned_policy_there_is_no_comparison_column():
    (row,) = strong.strength_table(episodes({"mininterfere": [5.0, 6.0], "srpt": [4.0, 5.0]}))
    assert row.learned_vs_best == {} and "strongest classical" not in strong.strength_markdown([row], "cmd")


def test_gaps_are_per_instance_ratios_to_the_best_bound():
    noise_free = episodes({"srpt": [30000.0, 44000.0], "mininterfere": [40000.0, 55000.0]})
    bounds = [
        {
            "robots": 5,
            "groups": 5,
            "instance": 0,
            "closed_form": 20000.0,
            "cpsat": 25000.0,
            "cpsat_status": "feasible",
            "best": 25000.0,
        },
        {
            "robots": 5,
            "groups": 5,
            "instance": 1,
            "closed_form": 40000.0,
            "cpsat": float("nan"),
            "cpsat_status": "",
            "best": 40000.0,
        },
    ]
    (row,) = strong.gap_table(noise_free, bounds)
    assert row["srpt_gap"] == pytest.approx((30000 / 25000 + 44000 / 40000) / 2 - 1)
    assert row["bound_mean"] == 32500.0 and row["cpsat_statuses"] == "1 feasible"
    assert row["cpsat_lift_mean"] == pytest.approx(0.25)
    assert "+15%" in strong.gap_markdown([row], "cmd")


def test_sensitivity_takes_the_best_grid_points_of_each_kind():
    point = dict(release="robot", alpha=0.0, beta=0.05, noise_std=2000.0, rate=1.0, depot_transfer_time=0.0)
    calibration = {
        "grid": [
            {"profile": {**point, "decision_interval": 1000.0}, "loss": 0.07},
            {"profile": {**point, "decision_interval": 0.0}, "loss": 0.40},
            {"profile": {**point, "decision_interval": 0.0, "beta": 0.01}, "loss": 0.38},
            {"profile": {**point, "release": "coalition", "decision_interval": 500.0}, "loss": 0.37},
        ]
    }
    profiles = strong.sensitivity_profiles(calibration)
    assert [p.beta for p in profiles.values()] == [0.01, 0.05]
    assert [p.decision_interval for p in profiles.values()] == [0.0, 500.0]
    assert list(profiles.values())[1].release == "coalition"
    assert strong.sensitivity_profiles({"grid": calibration["grid"][:1]}) == {}


def strength_csv_rows(policy_rel, policy_half, srpt_rel=-0.25, srpt_half=0.02):
    return [
        {
            "scale": s,
            "srpt_mean": "40000",
            "cpath_mean": "41000",
            "srpt_vs_mininterfere": str(srpt_rel),
            "srpt_vs_mininterfere_ci95": str(srpt_half),
            "best_classical": "srpt",
            "policy_vs_best": str(policy_rel),
            "policy_vs_best_ci95": str(policy_half),
        }
        for s in ("5x5", "10x10")
    ]


def test_our_claims_follow_their_criteria():
    assert claims.claim_o1(strength_csv_rows(-0.05, 0.02), []).reproduced
    assert not claims.claim_o3(strength_csv_rows(-0.05, 0.02), []).reproduced  # no extended policy results
    lost = claims.claim_o1(strength_csv_rows(0.10, 0.02), [])
    assert not lost.reproduced and "(worse)" in lost.evidence
    assert claims.claim_o2(strength_csv_rows(0.1, 0.02)).reproduced
    assert not claims.claim_o2(strength_csv_rows(0.1, 0.02, srpt_rel=-0.21, srpt_half=0.03)).reproduced


def test_a_scale_without_the_learned_policy_says_so_and_fails_the_claim():
    rows = strength_csv_rows(-0.05, 0.02)
    rows[1]["policy_vs_best"] = rows[1]["policy_vs_best_ci95"] = ""
    claim = claims.claim_o1(rows, [])
    assert not claim.reproduced and "10x10: no policy checkpoint" in claim.evidence
