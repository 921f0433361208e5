"""The paper policy at the paper's 12000 iterations (ours): its learning curve, what goes wrong in it, and its test
sets against the 500-iteration checkpoint, ``srpt`` and MinInterfere.

The ``paper-budget`` runs of the registry continue the shipped paper-policy runs with the same recipe. Their logs
say where the validation was best (the weights every table uses) and how the update behaved: :func:`diagnosis`
finds the iteration after which the gradient norm stays above :data:`BLOWN_UP` (the clipped step then follows a
few exploding directions), and :func:`weight_growth` measures the weight norms that drive it.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

import numpy as np

from mrta.evaluate import EpisodeRecord, evaluate
from mrta.generate import instance_set
from mrta.replication import runs
from mrta.replication.checkpoints import checkpoint_path
from mrta.replication.methods import parse_scale
from mrta.stats import markdown, relative_difference, summarize
from mrta.training.checkpoint import PolicySchedulerFactory, read_checkpoint
from mrta.training.logs import best_validation

BLOWN_UP = 1e3
"""A gradient norm this large (before clipping; the paper policy's first 500 iterations stay below 10) marks an
update that no longer follows the loss's slope."""
SHORT, BUDGET = "policy-500", "policy-budget"
"""The two checkpoints' method labels: the shipped 500-iteration run and its continuation to the paper's budget."""
REFERENCES = ("srpt", "mininterfere")


def scales(root: str | os.PathLike = runs.CHECKPOINTS) -> list[str]:
    """The scales with a paper-budget checkpoint under ``root``."""
    return [
        name.split("/")[1]
        for name, r in runs.RUNS.items()
        if r.group == "paper-budget" and checkpoint_path(name, root).exists()
    ]


def checkpoints(scale: str, root: str | os.PathLike = runs.CHECKPOINTS) -> dict[str, object]:
    """The 500-iteration checkpoint and the paper-budget one at ``scale``."""
    return {SHORT: checkpoint_path(scale, root), BUDGET: checkpoint_path(f"paper-budget/{scale}", root)}


def diagnosis(log) -> dict:
    """What a run's log says: iterations, the best validation and where, the first iteration from which the gradient
    norm stays above :data:`BLOWN_UP` (its running median over 100 iterations), and the entropy there and at the
    end (each head's entropy over the log of its choices, summed: 2 is uniform)."""
    validated = log.dropna(subset=["validation/average_completion"])
    best_iteration, best = best_validation(log)
    median = log["train/grad_norm"].replace(np.inf, np.nan).rolling(100, min_periods=1).median().ffill()
    below = log.loc[median <= BLOWN_UP, "iteration"]
    onset = None  # the first iteration of the blown-up stretch that lasts to the end
    if median.iloc[-1] > BLOWN_UP:
        onset = int(below.max()) + 1 if len(below) else int(log["iteration"].min())
    return {
        "iterations": int(log["iteration"].max()),
        "best_iteration": best_iteration,
        "best_validation": best,
        "final_validation": float(validated["validation/average_completion"].iloc[-1]),
        "blow_up_iteration": onset,
        "entropy_at_best": float(log.loc[log["iteration"] == best_iteration, "train/entropy"].iloc[0]),
        "final_entropy": float(log["train/entropy"].tail(100).mean()),
        "skipped_updates": int(np.isinf(log["train/grad_norm"]).sum()),
    }


def weight_growth(start: str | os.PathLike, end: str | os.PathLike, top: int = 3) -> list[tuple[str, float, float]]:
    """The ``top`` parameter tensors whose norm grew most from checkpoint ``start``'s current weights to ``end``'s:
    (name, norm at start, norm at end)."""
    a, b = (read_checkpoint(p)[0]["policy"] for p in (start, end))
    rows = [(k, float(a[k].norm()), float(b[k].norm())) for k in a if a[k].is_floating_point()]
    return sorted(rows, key=lambda r: r[2] / max(r[1], 1e-12), reverse=True)[:top]


def run_test_sets(scale_names: Sequence[str], root: str | os.PathLike, instances: int, workers: int | None = None):
    """Both checkpoints and the references on each scale's test set (noise seed 0, common random numbers)."""
    rows: list[EpisodeRecord] = []
    for scale in scale_names:
        m, n = parse_scale(scale)
        methods: dict = {m: m for m in REFERENCES}
        methods |= {label: PolicySchedulerFactory(path, name=label) for label, path in checkpoints(scale, root).items()}
        rows += evaluate(methods, instance_set("test", m, n, size=instances), workers=workers)
    return rows


def budget_table(rows: Sequence[EpisodeRecord], logs: Mapping[str, object]) -> list[dict]:
    """Per scale: each checkpoint's mean, its paired difference to each reference and to the other checkpoint (in %
    of the reference's mean, negative: better), and the run's :func:`diagnosis`."""
    out = []
    for scale, log in logs.items():
        m, n = parse_scale(scale)
        sel = [r for r in rows if (r.robots, r.groups) == (m, n)]
        means = {s.method: s.mean for s in summarize(sel)}
        episodes = sum(r.method == BUDGET for r in sel)
        row: dict = {
            "scale": scale,
            "episodes": episodes,
            **{f"{k}_mean": means[k] for k in (*REFERENCES, SHORT, BUDGET)},
        }
        for method, reference in [(SHORT, r) for r in REFERENCES] + [(BUDGET, r) for r in (*REFERENCES, SHORT)]:
            rel, half = relative_difference(sel, method, reference, means[reference])
            row[f"{method}_vs_{reference}"], row[f"{method}_vs_{reference}_ci95"] = rel, half
        out.append(row | diagnosis(log))
    return out


def _pct(row: dict, method: str, reference: str) -> str:
    return f"{100 * row[f'{method}_vs_{reference}']:+.1f}% ± {100 * row[f'{method}_vs_{reference}_ci95']:.1f}"


def budget_markdown(
    table: Sequence[dict], growth: Mapping[str, Sequence[tuple[str, float, float]]], command: str
) -> str:
    header = ["scale", "iterations (of 12000)", "weights of iteration (best validation)", "500 iterations",
              "paper budget", "budget vs 500", "500 vs srpt", "budget vs srpt", "budget vs MinInterfere"]  # fmt: skip
    cells = [
        [r["scale"], r["iterations"], r["best_iteration"], f"{r[f'{SHORT}_mean']:.0f}", f"{r[f'{BUDGET}_mean']:.0f}",
         _pct(r, BUDGET, SHORT), _pct(r, SHORT, "srpt"), _pct(r, BUDGET, "srpt"), _pct(r, BUDGET, "mininterfere")]
        for r in table
    ]  # fmt: skip
    lines = []
    for r in table:
        onset = r["blow_up_iteration"]
        blown = (
            f"the gradient norm (before clipping) stays above {BLOWN_UP:g} from iteration {onset}"
            if onset
            else f"the gradient norm stays below {BLOWN_UP:g}"
        )
        grown = "; ".join(f"`{k}` {a:.1f} -> {b:.1f}" for k, a, b in growth.get(r["scale"], ()))
        lines.append(
            f"- {r['scale']}: best validation {r['best_validation']:.0f} at iteration {r['best_iteration']} (entropy "
            f"{r['entropy_at_best']:.2f}), last validation {r['final_validation']:.0f}; {blown}, "
            f"{r['skipped_updates']} updates skipped as overflowed; entropy over the last 100 iterations "
            f"{r['final_entropy']:.2f} (2 is uniform). Weight norms that grew most since iteration 500: {grown}."
        )
    note = (
        "The paper policy's shipped 500-iteration runs continued with the same recipe (MinInterfere warm start, then "
        "REINFORCE, Adam at 1e-3, gradient norm clipped at 1) towards the paper's 12000 iterations. Means over the "
        f"{'/'.join(str(e) for e in sorted({r['episodes'] for r in table}))} test instances of each scale (noise "
        "seed 0, greedy decoding, the best-validation weights of each "
        "checkpoint); differences paired per instance, in % of the reference's mean with their 95% CI, negative when "
        "the first is better."
    )
    return "\n".join([markdown(header, cells), "", note, "", *lines, "", f"Made by: `{command}`", ""])
