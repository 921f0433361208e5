"""Training variance (our addition): the learned policies trained with three seeds at one scale.

Seed 0 is the shipped checkpoint (``results/checkpoints/SCALE.pt``, ``extended/SCALE.pt``,
``dagger/SCALE-ppo.pt``); seeds 1 and 2 are ``make train-seeds``'s runs in
``seeds/{paper,extended,dagger}/SCALE-seedS.pt``, trained by the same presets (the extended one
through its own 10x10 run; the DAgger one's seeds repeat only its last stage, PPO at this scale
from the same 5x5 policy, so they measure that stage's spread). The seed
changes the initial weights, the training instances, the noise and the sampling; the
test set and its noise stay the same, so every checkpoint is paired with the strongest
classical scheduler on identical episodes.
"""

from __future__ import annotations

import os
import statistics
from collections.abc import Sequence
from pathlib import Path

from mrta.evaluate import EpisodeRecord
from mrta.replication import runs
from mrta.replication.checkpoints import checkpoint_path
from mrta.replication.experiments.ablation import beside_classical, best_classical, versus_text
from mrta.replication.methods import DAGGER, EXTENDED, POLICY
from mrta.stats import markdown as table_markdown
from mrta.stats import mean_ci, paired_difference, summarize
from mrta.training.logs import run_cost

SEEDS = (0, *runs.TRAINING_SEEDS)
POLICIES = (POLICY, EXTENDED, DAGGER)
_FOLDER = {POLICY: "paper", EXTENDED: "extended", DAGGER: "dagger"}


def run_name(policy: str, seed: int, scale: str) -> str:
    """The shipped run of ``policy`` trained with ``seed`` at ``scale`` (:mod:`mrta.replication.runs`)."""
    if seed == 0:
        return runs.run_of(policy, scale).name
    return f"seeds/{_FOLDER[policy]}/{scale}-seed{seed}"


def checkpoint_of(policy: str, seed: int, checkpoints: str | os.PathLike, scale: str) -> Path:
    """Its checkpoint, with the checkpoints folder at ``checkpoints``."""
    return checkpoint_path(run_name(policy, seed, scale), checkpoints)


def label(policy: str, seed: int) -> str:
    return f"{policy}-seed{seed}"


def run(
    scale: tuple[int, int], checkpoints: str | os.PathLike, instances: int, workers: int | None = None
) -> list[EpisodeRecord]:
    """Every seed's checkpoint that exists, and the classical references, on the scale's test set."""
    name = f"{scale[0]}x{scale[1]}"
    paths = {label(p, s): checkpoint_of(p, s, checkpoints, name) for p in POLICIES for s in SEEDS}
    return beside_classical(paths, scale, instances, workers)


def table(rows: Sequence[EpisodeRecord], checkpoints: str | os.PathLike) -> list[dict]:
    """One row per seed (mean, CI, paired difference to the strongest classical scheduler, training cost), then one
    per policy over its seeds: the mean of the seeds' means, their standard deviation and a t-interval."""
    scale = f"{rows[0].robots}x{rows[0].groups}"
    summary = {s.method: s for s in summarize(rows)}
    best = best_classical(summary)
    reference = summary[best].mean
    out = []
    for policy in POLICIES:
        seeds = [s for s in SEEDS if label(policy, s) in summary]
        per_seed = []
        for seed in seeds:
            s = summary[label(policy, seed)]
            diff, half = paired_difference(rows, s.method, best)
            per_seed.append(
                {"scale": scale, "policy": policy, "seed": str(seed), "mean": s.mean, "ci95": s.ci95,
                 "vs_best": diff / reference, "vs_best_ci95": half / reference, "best_classical": best,
                 **run_cost(checkpoint_of(policy, seed, checkpoints, scale)).columns()}
            )  # fmt: skip
        out += per_seed
        if len(per_seed) >= 2:
            means = [r["mean"] for r in per_seed]
            mean, half = mean_ci(means)
            std = statistics.stdev(means)
            wins = sum(r["vs_best"] + r["vs_best_ci95"] < 0 for r in per_seed)
            out.append(
                {"scale": scale, "policy": policy, "seed": "all", "mean": mean, "ci95": half, "std": std,
                 "vs_best": (mean - reference) / reference, "best_classical": best, "seeds_better": wins,
                 "seeds": len(per_seed), "hours": sum(r["hours"] for r in per_seed)}
            )  # fmt: skip
    return out


def markdown(rows: Sequence[dict], command: str) -> str:
    best = rows[0]["best_classical"]
    cells = []
    for r in rows:
        if r["seed"] == "all":
            versus = f"{100 * r['vs_best']:+.1f}%; {r['seeds_better']} of {r['seeds']} seeds better"
            mean = f"**{r['mean']:.0f} ± {r['ci95']:.0f}** (std {r['std']:.0f})"
            cells.append([f"**{r['policy']}**", f"**{r['seeds']} seeds**", mean, versus, "", f"{r['hours']:.2f}"])
        else:
            cells.append([r["policy"], r["seed"], f"{r['mean']:.0f} ± {r['ci95']:.0f}", versus_text(r, "best"),
                          r["iterations_text"], f"{r['hours']:.2f}"])  # fmt: skip
    header = ["policy", "training seed", "mean ± 95% CI", f"vs {best} (paired)", "iterations", "hours"]
    note = (
        f"{rows[0]['scale']}: each seed's checkpoint on the same test episodes (greedy decoding, common random numbers "
        "with the classical schedulers). A seed's row: its mean with the 95% CI over episodes, and its paired "
        "difference to the strongest classical scheduler. A policy's bold row: the mean of its seeds' means with a "
        "t-interval over seeds (training variance) and their standard deviation. Seed 0 is the shipped checkpoint. "
        "Iterations and hours: training on this machine's 2 cores, the extended policy's including its own 10x10 "
        "start, the DAgger policy's including the 5x5 stages its seeds share (counted in each seed's row and in "
        "its sum). The DAgger policy's seeds repeat only its PPO stage at this scale, so their spread is that "
        "stage's."
    )
    return table_markdown(header, cells) + f"\n\n{note}\n\nMade by: `{command}`\n"
