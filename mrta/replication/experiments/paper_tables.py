"""The paper's experiments: Table I, Table II and Figure 4, as functions the notebooks call.

Every method runs on the same fixed test instances with the same noise seeds
(common random numbers, see :mod:`mrta.evaluate`). The learned policy is loaded
from a checkpoint and decoded greedily.
"""

from __future__ import annotations

import os
import platform
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from mrta.evaluate import EpisodeRecord, evaluate
from mrta.execution import ExecutionModel
from mrta.generate import instance_set
from mrta.replication import paper
from mrta.replication.methods import LABELS, POLICY
from mrta.stats import markdown, mean_ci, paired_difference, summarize, table_csv
from mrta.training.checkpoint import PolicySchedulerFactory


def paper_column(method: str) -> str:
    """The paper's name for a method's column ("Ours" for the learned policy)."""
    return "ours" if method == POLICY else method


def run_scales(
    scales: Sequence[tuple[int, int]],
    checkpoints: Mapping[tuple[int, int], str | os.PathLike | None],
    instances: int = 50,
    seeds: Sequence[int] = (0,),
    model: ExecutionModel | None = None,
    workers: int | None = None,
) -> list[EpisodeRecord]:
    """The baselines and, where a checkpoint is given for the scale, the policy, on each scale's test set."""
    rows: list[EpisodeRecord] = []
    for scale in scales:
        methods: dict = {m: m for m in paper.BASELINES}
        checkpoint = checkpoints.get(scale)
        if checkpoint is not None:
            methods[POLICY] = PolicySchedulerFactory(checkpoint, name=POLICY)
        rows += evaluate(methods, instance_set("test", *scale, size=instances), model, seeds=seeds, workers=workers)
    return rows


@dataclass(frozen=True)
class Table1Row:
    """One scale of Table I: per method mean and 95% CI, the paper's number, and the policy against the best
    baseline as every comparison of the project is given: ``policy / best baseline - 1``, negative when better
    (the paper's "improvement" is this with the opposite sign)."""

    scale: str
    episodes: int
    """Episodes per method (instances x seeds)."""
    means: dict[str, float]
    ci95: dict[str, float]
    reported: dict[str, float]
    best_baseline: str
    difference: float | None
    """``policy / best baseline - 1`` from the paired per-instance differences (ours); ``None`` without a policy."""
    difference_ci95: float | None
    """Half-width of its 95% CI."""
    reported_difference: float
    """The same from the paper's Table I (its "Ours" against its best baseline: minus the paper's improvement)."""


def table1(rows: Sequence[EpisodeRecord]) -> list[Table1Row]:
    out = []
    for robots, groups in dict.fromkeys((r.robots, r.groups) for r in rows):
        sel = [r for r in rows if (r.robots, r.groups) == (robots, groups)]
        summary = {s.method: s for s in summarize(sel)}
        baselines = [m for m in paper.BASELINES if m in summary]
        best = min(baselines, key=lambda m: summary[m].mean)
        index = paper.SCALES.index((robots, groups)) if (robots, groups) in paper.SCALES else None
        reported = {}
        if index is not None:
            reported = {m: paper.TABLE1_AVERAGE_COMPLETION[m][index] for m in (*paper.BASELINES, "ours")}
        difference = half = None
        if POLICY in summary:
            diff, diff_half = paired_difference(sel, POLICY, best)
            difference = diff / summary[best].mean
            half = diff_half / summary[best].mean
        reported_difference = float("nan")
        if reported:
            reported_difference = reported["ours"] / min(reported[m] for m in paper.BASELINES) - 1
        out.append(
            Table1Row(
                scale=f"{robots}x{groups}",
                episodes=summary[best].episodes,
                means={m: s.mean for m, s in summary.items()},
                ci95={m: s.ci95 for m, s in summary.items()},
                reported=reported,
                best_baseline=best,
                difference=difference,
                difference_ci95=half,
                reported_difference=reported_difference,
            )
        )
    return out


def _method_order(rows: Sequence[Table1Row]) -> list[str]:
    methods = list(paper.BASELINES)
    if any(POLICY in r.means for r in rows):
        methods.append(POLICY)
    return methods


def table1_csv(rows: Sequence[Table1Row]) -> str:
    """Table I as CSV: per method its mean, CI and the paper's number, then the policy against the best baseline."""
    methods = _method_order(rows)
    records = []
    for r in rows:
        record: dict = {"scale": r.scale}
        for m in methods:
            record |= {
                f"{m}_mean": r.means.get(m),
                f"{m}_ci95": r.ci95.get(m),
                f"{m}_paper": r.reported.get(paper_column(m)),
            }
        record |= {"best_baseline": r.best_baseline, "policy_vs_best": r.difference,
                   "policy_vs_best_ci95": r.difference_ci95, "paper_policy_vs_best": r.reported_difference}  # fmt: skip
        records.append(record)
    return table_csv(records)


def method_cells(present, methods: Sequence[str], cell) -> list[str]:
    """One cell per method: ``cell(method)`` for those in ``present``, ``-`` for the others."""
    return [cell(m) if m in present else "-" for m in methods]


def _paper_best_baseline(row: Table1Row) -> str | None:
    """The baseline with the paper's lowest number at the row's scale (what its "Ours" is quoted against)."""
    reported = {m: row.reported[m] for m in paper.BASELINES if m in row.reported}
    return min(reported, key=reported.get) if reported else None


def table1_markdown(rows: Sequence[Table1Row], command: str, checkpoints: Mapping[str, str] | None = None) -> str:
    """Table I beside the paper's; ``checkpoints``: per scale, the policy's checkpoint in words (which run, how long
    it trained), said under the table."""
    methods = _method_order(rows)
    cells = []
    for r in rows:

        def cell(m: str, r: Table1Row = r) -> str:
            value = f"{r.means[m]:.0f} ± {r.ci95[m]:.0f}"
            reported = r.reported.get(paper_column(m))
            return f"{value} (paper {reported:.0f})" if reported else value

        line = [r.scale, *method_cells(r.means, methods, cell)]
        paper_best = _paper_best_baseline(r)
        quoted = f"paper {100 * r.reported_difference:+.1f}% vs {LABELS[paper_best]}" if paper_best else "paper -"
        if r.difference is None:
            line.append(f"- ({quoted})")
        else:
            line.append(
                f"{100 * r.difference:+.1f}% ± {100 * r.difference_ci95:.1f} vs {LABELS[r.best_baseline]} ({quoted})"
            )
        cells.append(line)
    header = ["scale", *(LABELS[m] for m in methods), "Ours vs best baseline (negative: better)"]
    episodes = "/".join(str(e) for e in sorted({r.episodes for r in rows}))
    note = (
        f"Mean average task-group completion time over the {episodes} test episodes of each scale, ± the half-width "
        "of its 95% CI; the paper's number in brackets. Last column: the policy's paired per-instance difference to "
        "our best baseline at that scale (common random numbers), in % of that baseline's mean, with its 95% CI; in "
        "brackets the same for the paper's Ours against the paper's best baseline at that scale, which may be another "
        'one (the paper\'s "improvement" of 5.1% at 5x5 is -5.1% here: every comparison in this project is '
        "method - reference, negative when the method is better). The policy is decoded greedily."
    )
    if checkpoints:
        note += " Ours at each scale: " + "; ".join(f"{scale} {text}" for scale, text in checkpoints.items()) + "."
    return markdown(header, cells) + f"\n\n{note}\n\nMade by: `{command}`\n"


def hardware() -> str:
    import torch

    cpu = platform.processor() or platform.machine()
    return f"{cpu}, {os.cpu_count()} cores, CPU only (torch {torch.__version__}, 1 thread per process)"


def decision_times(rows: Sequence[EpisodeRecord]) -> dict[tuple[str, tuple[int, int]], tuple[float, float, str]]:
    """Per (method, scale): mean decision time in ms, its 95% CI half-width, and the paper's figure ("" if none)."""
    out = {}
    for s in summarize(rows):
        scale = (s.robots, s.groups)
        mean, half = mean_ci([r.mean_decision_ms for r in rows if (r.method, r.robots, r.groups) == (s.method, *scale)])
        reported = ""
        if scale in paper.SCALES:
            reported = str(paper.TABLE2_DECISION_MS[paper_column(s.method)][paper.SCALES.index(scale)])
        out[(s.method, scale)] = (mean, half, reported)
    return out


def table2_markdown(rows: Sequence[EpisodeRecord], command: str) -> str:
    """Mean decision time per task, per method and scale, beside the paper's."""
    times = decision_times(rows)
    scales = list(dict.fromkeys((r.robots, r.groups) for r in rows))
    methods = [m for m in (*paper.BASELINES, POLICY) if any(r.method == m for r in rows)]
    cells = []
    for scale in scales:
        line = [f"{scale[0]}x{scale[1]}"]
        for m in methods:
            if (m, scale) not in times:
                line.append("-")
                continue
            mean, half, reported = times[(m, scale)]
            line.append(f"{mean:.3f} ± {half:.3f}" + (f" (paper {reported})" if reported else ""))
        cells.append(line)
    note = (
        f"Mean wall time of one decision in ms (± 95% CI over instances), measured around every `act` call. "
        f"Here: {hardware()}. Paper: {paper.TABLE2_HARDWARE}."
    )
    return markdown(["scale", *(LABELS[m] for m in methods)], cells) + f"\n\n{note}\n\nMade by: `{command}`\n"


def table2_csv(rows: Sequence[EpisodeRecord]) -> str:
    where = hardware()
    return table_csv(
        {"scale": f"{robots}x{groups}", "method": method, "mean_decision_ms": mean, "ci95": half,
         "paper_ms": reported, "hardware": where}
        for (method, (robots, groups)), (mean, half, reported) in decision_times(rows).items()
    )  # fmt: skip


def figure4_summary(rows: Sequence[EpisodeRecord]) -> list[dict]:
    """Per number of groups and method: mean, 95% CI, and the policy's paired difference to the best baseline."""
    out = []
    for groups in sorted({r.groups for r in rows}):
        sel = [r for r in rows if r.groups == groups]
        summary = {s.method: s for s in summarize(sel)}
        best = min((m for m in paper.BASELINES if m in summary), key=lambda m: summary[m].mean)
        row = {"robots": sel[0].robots, "groups": groups, "best_baseline": best}
        for m, s in summary.items():
            row[f"{m}_mean"], row[f"{m}_ci95"] = s.mean, s.ci95
        if POLICY in summary:
            diff, half = paired_difference(sel, POLICY, best)
            row["policy_minus_best"], row["policy_minus_best_ci95"] = diff, half
        out.append(row)
    return out


def figure4_markdown(summary: Sequence[dict], command: str) -> str:
    """Figure 4's numbers: each method's mean per number of groups, and the policy against the best baseline."""
    methods = [m for m in (*paper.BASELINES, POLICY) if f"{m}_mean" in summary[0]]
    cells = []
    for row in summary:
        diff = "-"
        if "policy_minus_best" in row:
            diff = f"{row['policy_minus_best']:+.0f} ± {row['policy_minus_best_ci95']:.0f}"
            diff += f" vs {LABELS[row['best_baseline']]}"
        cells.append([row["groups"], *(f"{row[f'{m}_mean']:.0f} ± {row[f'{m}_ci95']:.0f}" for m in methods), diff])
    note = (
        "20 robots; mean average completion time ± 95% CI over the test instances; last column the paired "
        "difference of the 20x20 policy to the best baseline at that size, with its 95% CI. The paper gives "
        "Figure 4 as an image only, so there are no paper numbers to set beside these."
    )
    header = ["groups", *(LABELS[m] for m in methods), "policy - best baseline"]
    return markdown(header, cells) + f"\n\n{note}\n\nMade by: `{command}`\n"
