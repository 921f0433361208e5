"""How far a legal search goes under noise when samples are cheap (ours): the Monte Carlo rollout search against
``srpt`` by samples per candidate and candidates per decision, beside the clairvoyant rollout.

The search (:class:`~mrta.schedulers.rollout.Rollout`) scores each of its first ``candidates`` candidates by the
mean of ``samples`` rollouts of ``srpt`` on sampled copies of the state (common random numbers across the
candidates), so a decision costs ``candidates x samples`` episode remainders. With few samples the lowest of many
noisy estimates is luck; with many, the estimates converge to each candidate's expected cost under the noise law,
and what is left between the search and the clairvoyant rollout (:mod:`.headroom`, which knows
the episode's own draws) is the value of knowing the future, which no legal scheduler can take.

The grid runs for hours, so it has its own command, resumable: ``python -m
mrta.replication.experiments.search_samples`` (``make search-samples``) appends each finished (scale, configuration) to
``results/search_samples_episodes.csv`` and skips those already there; notebook 09 reads the file.
"""

from __future__ import annotations

import argparse
import functools
import os
from collections.abc import Sequence
from pathlib import Path

from mrta.evaluate import EpisodeRecord, evaluate, to_csv
from mrta.execution import ExecutionModel
from mrta.files import atomic_write_text
from mrta.generate import instance_set
from mrta.replication.methods import CLAIRVOYANT
from mrta.schedulers import Rollout
from mrta.schedulers.clairvoyant import ClairvoyantRollout
from mrta.stats import mean_ci, read_episodes, relative_difference, summarize

SAMPLES = (16, 64, 256)
CANDIDATES = (4, 8, 16)
INSTANCES = {(5, 5): 20, (10, 10): 10}
"""The test instances per scale (the first of each test set, noise seed 0): the grid's cost grows with the
scale, and 10x10's decisions each cost up to 4096 rollouts."""
EPISODES = Path("results") / "search_samples_episodes.csv"


def method(candidates: int, samples: int) -> str:
    """The label of one configuration's rows."""
    return f"rollout_{candidates}x{samples}"


class SampledRollout(Rollout):
    """The Monte Carlo search with ``candidates`` candidates and ``samples`` samples each (a picklable factory)."""

    def __init__(self, candidates: int, samples: int):
        super().__init__(samples=samples, budget=candidates * samples)


GRID = tuple((c, s) for c in CANDIDATES for s in SAMPLES)
"""Every (candidates, samples) of the study."""


def configurations(grid: Sequence[tuple[int, int]] = GRID) -> dict[str, object]:
    """Every method of the study by its label: ``srpt``, the clairvoyant rollout, the grid's searches."""
    searches = {method(c, s): functools.partial(SampledRollout, c, s) for c, s in grid}
    return {"srpt": "srpt", CLAIRVOYANT: ClairvoyantRollout, **searches}


def run(
    path: str | os.PathLike = EPISODES,
    instances: dict[tuple[int, int], int] = INSTANCES,
    grid: Sequence[tuple[int, int]] = GRID,
    workers: int | None = None,
    log=print,
) -> list[EpisodeRecord]:
    """Every (scale, method) not yet in ``path``, each appended to it (atomically) once its episodes are done."""
    path = Path(path)
    rows = read_episodes(path) if path.exists() else []
    done = {(r.robots, r.groups, r.method) for r in rows}
    model = ExecutionModel()
    for scale, count in instances.items():
        chosen = instance_set("test", *scale, size=count)
        for label, factory in configurations(grid).items():
            if (*scale, label) in done:
                continue
            rows += evaluate({label: factory}, chosen, model, workers=workers)
            atomic_write_text(path, to_csv(rows))
            log(f"{scale[0]}x{scale[1]} {label}: done ({len(chosen)} episodes)")
    return rows


def table(rows: Sequence[EpisodeRecord]) -> list[dict]:
    """Per scale and configuration: episodes, mean decision time, and the paired difference to ``srpt`` in % of its
    mean with its 95% CI (the clairvoyant rollout's row too)."""
    out = []
    for robots, groups in dict.fromkeys((r.robots, r.groups) for r in rows):
        sel = [r for r in rows if (r.robots, r.groups) == (robots, groups)]
        summary = {s.method: s for s in summarize(sel)}
        if "srpt" not in summary:
            continue
        for label, s in summary.items():
            if label == "srpt":
                continue
            rel, half = relative_difference(sel, label, "srpt", summary["srpt"].mean)
            candidates, samples = _grid_point(label)
            out.append({"scale": f"{robots}x{groups}", "method": label, "candidates": candidates, "samples": samples,
                        "episodes": s.episodes, "vs_srpt": rel, "vs_srpt_ci95": half,
                        "decision_ms": mean_ci([r.mean_decision_ms for r in sel if r.method == label])[0]})  # fmt: skip
    return out


def _grid_point(label: str) -> tuple[int | None, int | None]:
    if not label.startswith("rollout_") or "x" not in label:
        return None, None
    candidates, samples = label.removeprefix("rollout_").split("x")
    return int(candidates), int(samples)


def markdown(rows: Sequence[dict], command: str, source: str | os.PathLike = EPISODES) -> str:
    """The study's table: one line per scale and candidates, a column per samples, the clairvoyant rollout last."""
    lines = [f"Made by: `{command}`, from `{Path(source).as_posix()}` (`make search-samples`).", "",
             "The Monte Carlo rollout search against srpt under the calibrated noise (% of srpt's mean, 95% paired "
             "CI; negative: better), by candidates per decision and samples per candidate; mean decision time in "
             "brackets.", ""]  # fmt: skip
    header = "| scale | candidates | " + " | ".join(f"{s} samples" for s in SAMPLES) + " |"
    lines += [header, "|---" * (len(SAMPLES) + 2) + "|"]
    for scale in dict.fromkeys(r["scale"] for r in rows):
        at = {(r["candidates"], r["samples"]): r for r in rows if r["scale"] == scale}
        for c in CANDIDATES:
            cells = [_cell(at.get((c, s))) for s in SAMPLES]
            lines.append(f"| {scale} | {c} | " + " | ".join(cells) + " |")
        oracle = [r for r in rows if r["scale"] == scale and r["method"] == CLAIRVOYANT]
        if oracle:
            lines.append(f"| {scale} | clairvoyant rollout | {_cell(oracle[0])} | | |")
    return "\n".join(lines) + "\n"


def _cell(row: dict | None) -> str:
    if row is None:
        return "not run"
    return f"{100 * row['vs_srpt']:+.1f}% ± {100 * row['vs_srpt_ci95']:.1f} ({row['decision_ms']:.0f} ms)"


def figure(rows: Sequence[dict]):
    """One panel per scale: the search against srpt by samples, a line per candidates, the clairvoyant rollout as
    a band."""
    import matplotlib.pyplot as plt

    scales = list(dict.fromkeys(r["scale"] for r in rows))
    fig, axes = plt.subplots(1, len(scales), figsize=(5.5 * len(scales), 4), squeeze=False)
    for ax, scale in zip(axes[0], scales, strict=True):
        for c in CANDIDATES:
            points = sorted((r["samples"], r) for r in rows if r["scale"] == scale and r["candidates"] == c)
            if points:
                x = [p[0] for p in points]
                y = [100 * p[1]["vs_srpt"] for p in points]
                e = [100 * p[1]["vs_srpt_ci95"] for p in points]
                ax.errorbar(x, y, yerr=e, marker="o", capsize=3, label=f"{c} candidates")
        for r in rows:
            if r["scale"] == scale and r["method"] == CLAIRVOYANT:
                low, high = 100 * (r["vs_srpt"] - r["vs_srpt_ci95"]), 100 * (r["vs_srpt"] + r["vs_srpt_ci95"])
                ax.axhspan(low, high, color="grey", alpha=0.3, label="clairvoyant rollout")
        ax.axhline(0.0, color="black", linewidth=0.8)
        ax.set_xscale("log", base=2)
        ax.set_xticks(list(SAMPLES), [str(s) for s in SAMPLES])
        ax.set_xlabel("samples per candidate")
        ax.set_ylabel("vs srpt (%, 95% CI; lower is better)")
        ax.set_title(f"{scale}, calibrated noise")
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m mrta.replication.experiments.search_samples", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--out", default=str(EPISODES), help="the episodes file to complete (default: %(default)s)")
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: one per core)")
    args = parser.parse_args(argv)
    run(args.out, workers=args.workers)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
