"""Statistics on scipy and tables on pandas: the same numbers as the textbook formulas, tables that round-trip."""

import math

import numpy as np
import pytest
from scipy import stats as scipy_stats

from mrta.evaluate import EpisodeRecord, write_csv
from mrta.stats import compared, markdown, mean_ci, paired_difference, read_episodes, read_table, table_csv


def test_mean_ci_is_the_student_t_interval():
    x = np.array([3.0, 5.0, 4.0, 9.0, 1.0])
    mean, half = mean_ci(x)
    expected = scipy_stats.t.ppf(0.975, 4) * x.std(ddof=1) / math.sqrt(5)
    assert mean == pytest.approx(4.4) and half == pytest.approx(expected, rel=1e-12)
    assert mean_ci([7.0]) == (7.0, 0.0) and mean_ci([2.0, 2.0, 2.0]) == (2.0, 0.0)


def _row(method, instance, value):
    return EpisodeRecord(method, 2, 2, instance, 0, value, value, 3, 0.1)


def test_paired_difference_pairs_the_same_episodes():
    rows = [_row("a", i, 10.0 + i + d) for i, d in enumerate([0.5, 1.0, 0.0])] + [
        _row("b", i, 10.0 + i) for i in range(4)
    ]
    diff, half = paired_difference(rows, "a", "b")
    d = np.array([0.5, 1.0, 0.0])
    assert diff == pytest.approx(0.5) and half == pytest.approx(scipy_stats.t.ppf(0.975, 2) * d.std(ddof=1) / 3**0.5)
    assert compared(-2.0, 1.0) == "better" and compared(2.0, 1.0) == "worse" and compared(0.5, 1.0).startswith("no")
    with pytest.raises(ValueError, match="no episodes shared"):
        paired_difference(rows, "a", "c")


def test_tables_keep_ints_empty_cells_and_nan():
    text = table_csv([{"a": 1, "b": None, "c": math.nan}, {"a": 2.5, "d": "x"}])
    assert text == "a,b,c,d\n1,,nan,\n2.5,,,x\n"


def test_episodes_round_trip_through_their_csv(tmp_path):
    rows = [_row("srpt", i, 100.0 / (i + 3)) for i in range(3)]
    write_csv(rows, tmp_path / "rows.csv")
    assert read_episodes(tmp_path / "rows.csv") == rows
    assert read_table(tmp_path / "rows.csv")[0]["method"] == "srpt"


def test_markdown_is_a_github_table():
    text = markdown(["scale", "mean"], [["5x5", "10 ± 1"], ["10x10", "-"]])
    lines = text.splitlines()
    assert lines[0].startswith("| scale") and lines[1].startswith("|:-") and "10 ± 1" in lines[2]
