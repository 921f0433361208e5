"""The ablation (our addition): from the paper's policy to the extended one, one change at a time.

Each :class:`Variant` is a shipped checkpoint (``make train``'s presets
``ablation-KEY-SCALE``, the paper policy's and the extended policy's own), evaluated
greedily on the scale's fixed test set beside the strongest classical schedulers,
with the same instances and noise (common random numbers). Each row gives its mean,
its paired difference to the paper policy and to the strongest classical scheduler,
and what its training cost.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

from mrta.evaluate import EpisodeRecord, evaluate
from mrta.generate import instance_set
from mrta.replication import runs
from mrta.replication.checkpoints import checkpoint_path
from mrta.replication.methods import POLICY
from mrta.stats import Summary, compared, relative_difference, summarize
from mrta.stats import markdown as table_markdown
from mrta.training.checkpoint import PolicySchedulerFactory
from mrta.training.logs import run_cost

CLASSICAL = ("srpt", "cpath")
"""The strongest classical schedulers of notebook 05 (the reference of the last column)."""


VARIANTS = runs.ABLATION_STEPS
"""The ablation's rows, from the registry of shipped runs (:data:`mrta.replication.runs.ABLATION_STEPS`)."""


def checkpoint_of(variant: runs.AblationStep, checkpoints: str | os.PathLike, scale: str) -> Path:
    """The variant's checkpoint at ``scale``, with the checkpoints folder at ``checkpoints``."""
    return checkpoint_path(variant.run.format(scale=scale), checkpoints)


def beside_classical(
    paths: Mapping[str, Path], scale: tuple[int, int], instances: int, workers: int | None = None
) -> list[EpisodeRecord]:
    """The checkpoints among ``paths`` (label: file) that exist, greedily, and the classical references, on the
    scale's test set (noise seed 0, common random numbers)."""
    methods: dict = {m: m for m in CLASSICAL}
    methods.update({key: PolicySchedulerFactory(path, name=POLICY) for key, path in paths.items() if path.exists()})
    return evaluate(methods, instance_set("test", *scale, size=instances), workers=workers)


def run(
    scale: tuple[int, int], checkpoints: str | os.PathLike, instances: int, workers: int | None = None
) -> list[EpisodeRecord]:
    """Every variant with a checkpoint, and the classical references, on the scale's test set."""
    name = f"{scale[0]}x{scale[1]}"
    paths = {v.key: checkpoint_of(v, checkpoints, name) for v in VARIANTS if v.applies(name)}
    return beside_classical(paths, scale, instances, workers)


def best_classical(summary: Mapping[str, Summary]) -> str:
    """The classical reference with the lowest mean among those in ``summary`` (method: summary)."""
    return min((m for m in CLASSICAL if m in summary), key=lambda m: summary[m].mean)


def table(rows: Sequence[EpisodeRecord], checkpoints: str | os.PathLike) -> list[dict]:
    """One dict per variant present: mean, CI, paired differences (relative) and training cost."""
    robots, groups = rows[0].robots, rows[0].groups
    scale = f"{robots}x{groups}"
    summary = {s.method: s for s in summarize(rows)}
    best = best_classical(summary)
    out = []
    for v in VARIANTS:
        if v.key not in summary:
            continue
        row = {"scale": scale, "variant": v.key, "change": v.change, "mean": summary[v.key].mean}
        row["ci95"] = summary[v.key].ci95
        for label, reference in (("paper", POLICY), ("best_classical", best)):
            if reference in summary and reference != v.key:
                rel, half = relative_difference(rows, v.key, reference, summary[reference].mean)
                row[f"vs_{label}"], row[f"vs_{label}_ci95"] = rel, half
        row["best_classical"] = best
        row.update(run_cost(checkpoint_of(v, checkpoints, scale)).columns())
        out.append(row)
    return out


def versus_text(row: dict, key: str) -> str:
    """``vs_KEY`` and its CI as ``+1.2% ± 0.3 (worse)``; ``-`` when the row has none."""
    if f"vs_{key}" not in row:
        return "-"
    rel, half = row[f"vs_{key}"], row[f"vs_{key}_ci95"]
    word = compared(rel, half)
    return f"{100 * rel:+.1f}% ± {100 * half:.1f} ({word})"


def markdown(rows: Sequence[dict], command: str) -> str:
    best = rows[0]["best_classical"]
    header = ["change (each on top of the row above)", "mean ± 95% CI", "vs paper policy", f"vs {best}", "iterations",
              "hours"]  # fmt: skip
    cells = [
        [
            r["change"],
            f"{r['mean']:.0f} ± {r['ci95']:.0f}",
            versus_text(r, "paper"),
            versus_text(r, "best_classical"),
            r["iterations_text"],
            f"{r['hours']:.2f}",
        ]  # fmt: skip
        for r in rows
    ]
    note = (
        f"{rows[0]['scale']}: mean average task-group completion time over the scale's test episodes (the calibrated "
        "model, Table I's instances and noise), greedy decoding. Differences are paired per episode (common random "
        "numbers), relative to the reference's mean, with their 95% CI. Hours: training time on this machine's "
        "2-core CPU, with the runs it started from (the 5x5, 15x15 and 20x20 extended runs continue the 10x10 one; the "
        "DAgger runs continue the 5x5 one, itself after its DAgger stage, and the shipped 10x10 and 15x15 ones the "
        "20x20 one). All rows are our additions except the paper network's."
    )
    return table_markdown(header, cells) + f"\n\n{note}\n\nMade by: `{command}`\n"
