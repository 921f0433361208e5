"""The ablation (our addition): from the paper's policy to the extended one, one change at a time.

Each :class:`Variant` is a shipped checkpoint (``make train``'s presets
``ablation-KEY-SCALE``, the paper policy's and the extended policy's own), evaluated
greedily on the scale's fixed test set beside the strongest classical schedulers,
with the same instances and noise (common random numbers). Each row gives its mean,
its paired difference to the paper policy and to the strongest classical scheduler,
and what its training cost.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from mrta.evaluate import EpisodeRecord, Summary, compared, evaluate, paired_difference, summarize
from mrta.generate import instance_set
from mrta.replication.experiments import EXTENDED, POLICY, policy_factory

CLASSICAL = ("srpt", "cpath")
"""The strongest classical schedulers of notebook 06 (the reference of the last column)."""


@dataclass(frozen=True)
class Variant:
    """One row of the ablation: a change on top of the row before, and where its checkpoint lies."""

    key: str
    change: str
    checkpoint: str
    """Relative to the checkpoints folder, with ``{scale}`` for the scale."""


VARIANTS: tuple[Variant, ...] = (
    Variant("paper-no-free-input", "the paper network as first shipped: free robots only in the masks",
            "ablation/paper-no-free-input/{scale}.pt"),
    Variant(POLICY, "+ free robots and group busy as inputs (the paper's state; Table I's 'Ours')", "{scale}.pt"),
    Variant("features", "+ decision features (work, paths, locality, coalition times), no advice",
            "ablation/features/{scale}.pt"),
    Variant("features-srpt", "+ imitation of srpt instead of MinInterfere", "ablation/features-srpt/{scale}.pt"),
    Variant("advice-srpt", "+ srpt's advice as input (residual on the rule)", "ablation/advice-srpt/{scale}.pt"),
    Variant("advice-srpt-imitation-only", "+ srpt's advice, cloning srpt only (40 iterations, no RL)",
            "ablation/advice-srpt-imitation-only/{scale}.pt"),
    Variant(EXTENDED, "+ PPO, 16 rollouts, entropy 0.05 (the extended policy)", "extended/{scale}.pt"),
)  # fmt: skip


def checkpoint_of(variant: Variant, checkpoints: str | os.PathLike, scale: str) -> Path:
    return Path(checkpoints) / variant.checkpoint.format(scale=scale)


def beside_classical(
    paths: Mapping[str, Path], scale: tuple[int, int], instances: int, workers: int | None = None
) -> list[EpisodeRecord]:
    """The checkpoints among ``paths`` (label: file) that exist, greedily, and the classical references, on the
    scale's test set (noise seed 0, common random numbers)."""
    methods: dict = {m: m for m in CLASSICAL}
    methods.update({key: policy_factory(path) for key, path in paths.items() if path.exists()})
    return evaluate(methods, instance_set("test", *scale, size=instances), workers=workers)


def run(
    scale: tuple[int, int], checkpoints: str | os.PathLike, instances: int, workers: int | None = None
) -> list[EpisodeRecord]:
    """Every variant with a checkpoint, and the classical references, on the scale's test set."""
    name = f"{scale[0]}x{scale[1]}"
    paths = {v.key: checkpoint_of(v, checkpoints, name) for v in VARIANTS}
    return beside_classical(paths, scale, instances, workers)


@dataclass(frozen=True)
class TrainingCost:
    """What a checkpoint's training took, from its logs, with the runs it started from."""

    iterations: int
    """Iterations logged so far."""
    planned: int
    """Iterations its configs ask for (more than ``iterations`` while a run is still under way)."""
    hours: float

    def iterations_text(self) -> str:
        if self.iterations >= self.planned:
            return str(self.iterations)
        return f"{self.iterations} of {self.planned} (still training)"

    def columns(self) -> dict:
        """The table columns of this cost."""
        return {"iterations": self.iterations, "planned_iterations": self.planned, "hours": self.hours,
                "iterations_text": self.iterations_text()}  # fmt: skip


def best_classical(summary: Mapping[str, Summary]) -> str:
    """The classical reference with the lowest mean among those in ``summary`` (method: summary)."""
    return min((m for m in CLASSICAL if m in summary), key=lambda m: summary[m].mean)


def training_cost(path: Path) -> TrainingCost:
    """The cost of the run that wrote ``path`` (its log and config), with that of the run it started from (its
    config's ``init_from``, followed back), since a curriculum's later stage costs its earlier ones too."""
    iterations, planned, hours = 0, 0, 0.0
    seen = set()
    while path not in seen:
        seen.add(path)
        log = path.with_suffix(".csv")
        if log.exists():
            with log.open() as fh:
                rows = list(csv.DictReader(fh))
            iterations += len(rows)
            hours += sum(float(r["time/seconds"]) for r in rows) / 3600
        config = path.with_suffix(".config.json")
        settings = json.loads(config.read_text()) if config.exists() else {}
        planned += int(settings.get("iterations", 0))
        if not settings.get("init_from"):
            break
        path = Path(settings["init_from"])
    return TrainingCost(iterations, max(planned, iterations), hours)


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
                diff, half = paired_difference(rows, v.key, reference)
                row[f"vs_{label}"] = diff / summary[reference].mean
                row[f"vs_{label}_ci95"] = half / summary[reference].mean
        row["best_classical"] = best
        row.update(training_cost(checkpoint_of(v, checkpoints, scale)).columns())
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
    lines = [
        f"| change (each on top of the row above) | mean ± 95% CI | vs paper policy | vs {best} | iterations | hours |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['change']} | {r['mean']:.0f} ± {r['ci95']:.0f} | {versus_text(r, 'paper')} | "
            f"{versus_text(r, 'best_classical')} | {r['iterations_text']} | {r['hours']:.2f} |"
        )
    note = (
        f"{rows[0]['scale']}: mean average task-group completion time over the scale's test episodes (the calibrated "
        "model, Table I's instances and noise), greedy decoding. Differences are paired per episode (common random "
        "numbers), relative to the reference's mean, with their 95% CI. Hours: training time on this machine's "
        "2-core CPU, with the run it started from (the 5x5, 15x15 and 20x20 extended runs continue the 10x10 one). All "
        "rows are our additions except the paper network's."
    )
    return "\n".join(lines) + f"\n\n{note}\n\nMade by: `{command}`\n"
