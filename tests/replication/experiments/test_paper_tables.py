import csv
import io
import re

import pytest

from mrta.replication import methods, paper
from mrta.replication.experiments import paper_tables
from mrta.stats import table_csv
from mrta.training.config import TrainConfig
from mrta.training.loop import train


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    out = tmp_path_factory.mktemp("ckpt") / "5x5.pt"
    train(TrainConfig(robots=5, groups=5, iterations=1, rollouts=2, validation_instances=1), out, progress=False)
    return out


def test_table1_puts_the_paper_beside_every_cell(checkpoint):
    rows = paper_tables.run_scales([(5, 5), (10, 10)], {(5, 5): checkpoint}, instances=3, workers=2)
    assert {r.method for r in rows if r.groups == 5} == {*paper.BASELINES, methods.POLICY}
    assert {r.method for r in rows if r.groups == 10} == set(paper.BASELINES)
    table = paper_tables.table1(rows)
    first, second = table
    assert first.scale == "5x5" and first.episodes == 3
    assert first.reported["gch"] == paper.TABLE1_AVERAGE_COMPLETION["gch"][0]
    assert first.best_baseline == min(paper.BASELINES, key=lambda m: first.means[m])
    assert first.difference == pytest.approx(first.means[methods.POLICY] / first.means[first.best_baseline] - 1)
    assert second.difference is None
    assert first.reported_difference == pytest.approx(49079.7 / 51706.7 - 1)
    text = paper_tables.table1_markdown(table, "the command")
    assert "(paper 59083)" in text and "Made by: `the command`" in text and "3 test episodes" in text
    parsed = list(csv.DictReader(io.StringIO(paper_tables.table1_csv(table))))
    assert parsed[0]["policy_paper"] == "49079.7" and parsed[1]["policy_mean"] == ""
    table2 = paper_tables.table2_markdown(rows, "cmd")
    assert "(paper 5.0)" in table2 and re.search(r"\| 10x10 +\|", table2) and re.search(r"\| - +\|", table2)


def test_figure4_summary_pairs_the_policy_with_the_best_baseline(checkpoint):
    rows = paper_tables.run_scales([(5, 6), (5, 7)], {(5, 6): checkpoint, (5, 7): checkpoint}, instances=2, workers=1)
    summary = paper_tables.figure4_summary(rows)
    assert [s["groups"] for s in summary] == [6, 7]
    for s in summary:
        best = s["best_baseline"]
        assert s[f"{best}_mean"] == min(s[f"{m}_mean"] for m in paper.BASELINES)
        assert s["policy_minus_best"] == pytest.approx(s["policy_mean"] - s[f"{best}_mean"])
    assert table_csv(summary).startswith("robots,groups,best_baseline")
