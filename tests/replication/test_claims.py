import csv

from mrta.replication import claims


def write_csv(path, rows):
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def table1_row(scale, random, gch, mini, policy, difference, half):
    return {
        "scale": scale,
        "random_mean": random,
        "gch_mean": gch,
        "mininterfere_mean": mini,
        "policy_mean": policy,
        "best_baseline": "mininterfere",
        "policy_vs_best": difference,
        "policy_vs_best_ci95": half,
        "paper_policy_vs_best": -0.04,
    }


def test_c1_and_c2_follow_their_criteria():
    good = [
        table1_row(s, 60000 + 10000 * i, 55000 + 9000 * i, 50000 + 500 * i, 48000, -0.04, 0.01)
        for i, s in enumerate(["5x5", "10x10", "15x15", "20x20"])
    ]
    assert claims.claim_c1(good).reproduced and claims.claim_c2(good).reproduced
    not_significant = [dict(r, policy_vs_best_ci95=0.05) for r in good]
    assert not claims.claim_c1(not_significant).reproduced
    rising_mini = [dict(r, mininterfere_mean=40000 + 5000 * i) for i, r in enumerate(good)]
    assert not claims.claim_c2(rising_mini).reproduced
    assert "spread" in claims.claim_c2(rising_mini).evidence


def test_c3_compares_growth_and_multiple():
    rows = [
        {"scale": f"{m}x{m}", "method": method, "mean_decision_ms": ms}
        for m in (5, 10, 15, 20)
        for method, ms in [("random", 1.0), ("gch", 1.2), ("mininterfere", 1.1), ("policy", 4.0 + m / 20)]
    ]
    assert claims.claim_c3(rows).reproduced
    fast_heuristics = [dict(r, mean_decision_ms=0.01) if r["method"] != "policy" else r for r in rows]
    claim = claims.claim_c3(fast_heuristics)
    assert not claim.reproduced and "microseconds" in claim.evidence


def test_c4_needs_every_size(tmp_path):
    rows = [
        {
            "groups": str(g),
            "best_baseline": "mininterfere",
            "mininterfere_mean": 60000.0,
            "policy_minus_best": -1000.0,
            "policy_minus_best_ci95": 500.0,
        }
        for g in (25, 30)
    ]
    assert claims.claim_c4(rows).reproduced
    rows[1]["policy_minus_best_ci95"] = 2000.0
    claim = claims.claim_c4(rows)
    assert not claim.reproduced and "not at 30 groups" in claim.evidence


def test_o4_needs_every_scale_below_zero_and_the_margin_from_10x10_up():
    def row(scale, rel, half, method="dagger", setting="calibrated noise"):
        return {"setting": setting, "scale": scale, "method": method, "vs_srpt": str(rel), "vs_srpt_ci95": str(half)}

    met = [row("5x5", -0.01, 0.008), *(row(s, -0.031, 0.01) for s in ("10x10", "15x15", "20x20"))]
    others = [row("10x10", -0.2, 0.01, method="extended"), row("10x10", -0.2, 0.01, setting="no noise"),
              {"setting": "calibrated noise", "scale": "5x5", "method": "srpt", "vs_srpt": ""}]  # fmt: skip
    judged = claims.claim_o4(met + others)
    assert judged.reproduced and "10x10: -3.1% ± 1.0 (better)" in judged.evidence and "extended" not in judged.evidence
    short = claims.claim_o4([*met[:3], row("20x20", -0.029, 0.01)])
    assert not short.reproduced and short.evidence.endswith("Not met at 20x20 (short of -3%)")
    tie = claims.claim_o4([row("5x5", -0.01, 0.02), *met[1:]])
    assert not tie.reproduced and tie.evidence.endswith("Not met at 5x5 (the 95% CI reaches zero)")
    assert not claims.claim_o4(met[:3]).reproduced  # a scale missing
    assert claims.claim_o4(met[:3]).evidence.endswith("Not met at 20x20 (no result)")
    assert claims.claim_o4(others).evidence == "no DAgger results"


def test_o5_needs_a_learned_row_close_to_the_search_and_fast_at_every_search_scale():
    def row(scale, method, rel, ratio, setting="no noise"):
        return {"setting": setting, "scale": scale, "method": method, "vs_rollout": str(rel),
                "vs_rollout_ci95": "0.007", "time_vs_rollout": str(ratio)}  # fmt: skip

    near = [
        row("5x5", "dagger_stage", 0.026, 0.1),
        row("5x5", "dagger", 0.014, 0.09),
        row("10x10", "dagger_stage", 0.0, 0.05),
    ]
    others = [row("5x5", "srpt", 0.04, 0.01), row("10x10", "dagger_stage", 0.03, 0.05, setting="calibrated noise"),
              {"setting": "no noise", "scale": "15x15", "method": "dagger_stage", "vs_rollout": ""}]  # fmt: skip
    judged = claims.claim_o5(near + others)
    assert judged.reproduced and "5x5: DAgger policy (ours)" in judged.evidence
    assert "+1.4% ± 0.7, time ratio 0.090 (the closest of 2 learned rows)" in judged.evidence
    assert "15x15:" not in judged.evidence and "SRPT" not in judged.evidence
    # A stage is named by its run: its label ("that DAgger continued ...") reads only after the row above it.
    assert claims.claim_o5([row("5x5", "dagger_stage", 0.01, 0.05)]).evidence.startswith("5x5: the run `dagger/5x5`")
    assert claims.claim_o5([near[0], near[2]]).evidence.endswith("Not met at 5x5 (too far)")
    assert not claims.claim_o5([row("10x10", "dagger_stage", 0.0, 0.2)]).reproduced  # too slow
    assert claims.claim_o5(others).evidence == "no learned policy beside the search"


def test_o6_needs_the_deep_search_four_percent_better_than_srpt_at_5x5_and_10x10():
    def row(scale, rel, half=0.005, method="rollout_deep", setting="no noise"):
        return {"setting": setting, "scale": scale, "method": method, "vs_srpt": str(rel), "vs_srpt_ci95": str(half),
                "decision_ms": "12.5"}  # fmt: skip

    met = [row("5x5", -0.045), row("10x10", -0.05)]
    others = [row("5x5", -0.2, method="rollout"), row("10x10", -0.2, setting="calibrated noise")]
    judged = claims.claim_o6(met + others)
    assert (
        judged.reproduced
        and judged.evidence == "5x5: -4.5% ± 0.5, 12.5 ms per decision; 10x10: -5.0% ± 0.5, 12.5 ms per decision"
    )
    assert not claims.claim_o6([row("5x5", -0.039), met[1]]).reproduced  # short of the margin
    assert not claims.claim_o6([row("5x5", -0.045, 0.05), met[1]]).reproduced  # its CI reaches zero
    assert claims.claim_o6([met[0], *others]).evidence == "the deep search ran at 5x5 only"


def test_o7_needs_nine_in_ten_3x3_instances_proven_and_the_5x5_bound_within_five_percent():
    def row(scale, share, gap, **gaps):
        return {"scale": scale, "optimal": str(round(50 * share)), "instances": "50", "optimal_share": str(share),
                "bound_gap": str(gap), **{f"{m}_gap": str(v) for m, v in gaps.items()}}  # fmt: skip

    met = [row("3x3", 0.9, 0.01, rollout=0.05, dagger=0.1), row("5x5", 0.2, 0.049, rollout=0.04)]
    judged = claims.claim_o7(met)
    assert judged.reproduced
    assert judged.evidence.startswith("3x3: 45 of 50 proven, gap to the bound 1.0%; to the best known: rollout "
                                      "search +5.0%, DAgger policy +10.0%")  # fmt: skip
    few = claims.claim_o7([row("3x3", 0.88, 0.01), met[1]])
    assert not few.reproduced and few.evidence.endswith("Not met at 3x3 (the share proven below 90%)")
    assert not claims.claim_o7([met[0], row("5x5", 0.2, 0.06)]).reproduced  # the bound too far
    assert claims.claim_o7([met[0]]).evidence == "the benchmark has 3x3 only"
    bounded = claims.claim_o7([met[0]], [{"scale": "3x3", "gap": "0.1"}, {"scale": "5x5", "gap": "0.156"}])
    assert not bounded.reproduced  # the column-generation file judges 5x5 where the search has not solved it
    assert bounded.evidence.endswith("5x5 (not solved by the search): the best incumbent 15.6% above the "
                                     "column-generation bound. Not met at 5x5 (the gap above 5%)")  # fmt: skip
    assert claims.claim_o7([met[0]], [{"scale": "5x5", "gap": "0.04"}]).reproduced


def test_o3_needs_the_ci_below_zero_at_every_scale_and_names_where_it_is_not():
    def row(scale, rel, half):
        return {"scale": scale, "best_classical": "rollout", "extended_vs_best": str(rel),
                "extended_vs_best_ci95": str(half)}  # fmt: skip

    met = [row("5x5", -0.01, 0.005), row("10x10", -0.02, 0.01)]
    assert claims.claim_o3(met, []).reproduced and "Not met" not in claims.claim_o3(met, []).evidence
    tie = claims.claim_o3([row("5x5", 0.005, 0.008), met[1]], [])
    assert not tie.reproduced and tie.evidence.endswith("Not met at 5x5: the 95% CI reaches zero or above")
