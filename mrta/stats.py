"""Statistics and tables: means with t-intervals, paired differences, and tables as pandas DataFrames.

Every interval is Student's t at 95%: :func:`mean_ci` from ``scipy.stats.ttest_1samp``, a
paired difference (:func:`paired_difference`) from ``scipy.stats.ttest_rel`` over the
episodes two methods share (the same instance and noise seed: common random numbers make
the pairing meaningful). Lower is better everywhere; a difference is ``method - reference``
and :func:`compared` words it. Tables are DataFrames: written with :func:`write_table`
(atomic CSV), rendered with :func:`markdown` (``DataFrame.to_markdown``), read back with
:func:`read_table` or, for the harness's episode rows, :func:`read_episodes`.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields

import numpy as np
import pandas as pd
from scipy import stats

from mrta.evaluate import EpisodeRecord
from mrta.files import atomic_write_text

LEVEL = 0.95
"""The confidence level of every interval."""


def mean_ci(values: Sequence[float], level: float = LEVEL) -> tuple[float, float]:
    """Mean and the half-width of its Student-t confidence interval (0 for one value, or for equal values)."""
    x = np.asarray(values, dtype=np.float64)
    mean = float(x.mean())
    if len(x) < 2 or np.all(x == x[0]):
        return mean, 0.0
    low, high = stats.ttest_1samp(x, 0.0).confidence_interval(level)
    return mean, float(high - low) / 2


def paired_difference(rows: Sequence[EpisodeRecord], method: str, reference: str) -> tuple[float, float]:
    """Mean and 95% CI half-width of ``method - reference`` over the episodes both ran."""
    a = {(r.robots, r.groups, r.instance, r.seed): r.average_completion for r in rows if r.method == method}
    b = {(r.robots, r.groups, r.instance, r.seed): r.average_completion for r in rows if r.method == reference}
    common = sorted(set(a) & set(b))
    if not common:
        raise ValueError(f"no episodes shared by {method!r} and {reference!r}")
    x, y = np.array([a[k] for k in common]), np.array([b[k] for k in common])
    diff = x - y
    if len(common) < 2 or np.all(diff == diff[0]):
        return float(diff.mean()), 0.0
    low, high = stats.ttest_rel(x, y).confidence_interval(LEVEL)
    return float(diff.mean()), float(high - low) / 2


def relative_difference(
    rows: Sequence[EpisodeRecord], method: str, reference: str, reference_mean: float
) -> tuple[float, float]:
    """:func:`paired_difference` in units of ``reference_mean`` (the reference's mean): ``method / reference - 1``
    and its 95% CI half-width, as every table of the project gives a comparison."""
    diff, half = paired_difference(rows, method, reference)
    return diff / reference_mean, half / reference_mean


def compared(difference: float, half_width: float) -> str:
    """A paired difference (lower is better) in words: "better" or "worse" when its 95% CI excludes zero."""
    if difference + half_width < 0:
        return "better"
    return "worse" if difference - half_width > 0 else "no significant difference"


@dataclass(frozen=True)
class Summary:
    """One method at one scale: its episodes' mean average completion, CI and spread, and its decision time."""

    method: str
    robots: int
    groups: int
    episodes: int
    mean: float
    ci95: float
    std: float
    mean_decision_ms: float


def summarize(rows: Sequence[EpisodeRecord]) -> list[Summary]:
    """Mean, std and 95% CI of the average completion time per (method, robots, groups), in the rows' order."""
    frame = episodes_frame(rows)
    out = []
    for (method, robots, groups), sel in frame.groupby(["method", "robots", "groups"], sort=False):
        values = sel["average_completion"].to_numpy()
        mean, half = mean_ci(values)
        std = float(np.std(values, ddof=1)) if len(values) > 1 else 0.0
        decision = float(sel["mean_decision_ms"].mean())
        out.append(Summary(method, int(robots), int(groups), len(values), mean, half, std, decision))
    return out


# ------------------------------------------------------------------------------------------- tables
def episodes_frame(rows: Sequence[EpisodeRecord]) -> pd.DataFrame:
    """The harness's episode rows as a DataFrame, one column per :class:`~mrta.evaluate.EpisodeRecord` field."""
    return pd.DataFrame([asdict(r) for r in rows], columns=[f.name for f in fields(EpisodeRecord)])


def read_episodes(path: str | os.PathLike) -> list[EpisodeRecord]:
    """The tidy per-episode table written by :func:`mrta.evaluate.write_csv`, back as records."""
    frame = pd.read_csv(path, dtype={"method": str})
    types = {"int": int, "float": float, "str": str}
    kinds = {f.name: types[f.type] for f in fields(EpisodeRecord)}
    return [EpisodeRecord(**{k: kinds[k](v) for k, v in row.items()}) for row in frame.to_dict("records")]


def table_csv(rows: Sequence[dict] | pd.DataFrame) -> str:
    """A table (a DataFrame, or dicts whose keys are its columns, in first-seen order) as CSV; missing cells empty."""
    # Records keep their Python values (dtype object): an int stays an int beside missing cells, a float is written
    # as its shortest repr, None and a key a row lacks as an empty cell, NaN as nan.
    if not isinstance(rows, pd.DataFrame):
        rows = list(rows)
        columns = list(dict.fromkeys(k for r in rows for k in r))
        records = [[("" if r.get(k) is None else r[k]) for k in columns] for r in rows]
        rows = pd.DataFrame(records, columns=columns, dtype=object)
    buffer = io.StringIO()
    rows.to_csv(buffer, index=False, lineterminator="\n", na_rep="nan")  # a NaN value reads back as one
    return buffer.getvalue()


def write_table(path: str | os.PathLike, rows: Sequence[dict] | pd.DataFrame) -> None:
    """:func:`table_csv`, written atomically."""
    atomic_write_text(path, table_csv(rows))


def read_table(path: str | os.PathLike) -> list[dict]:
    """A table written by :func:`write_table`, as rows of its cells' text (an empty cell is ``""``)."""
    frame = pd.read_csv(path, dtype=str, keep_default_na=False)
    return frame.to_dict("records")


def markdown(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A GitHub table of already formatted cells (``DataFrame.to_markdown``)."""
    frame = pd.DataFrame([list(map(str, r)) for r in rows], columns=list(header))
    return frame.to_markdown(index=False, disable_numparse=True)
