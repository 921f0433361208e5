"""The searches over the learned policies at every scale (ours), run once into files that notebook 12 reads.

A searched variant (:data:`mrta.replication.experiments.self_improvement.SEARCHES`) samples whole episodes from
the policy on the nominal model at every decision and keeps the first action of the best, so a decision costs
tenths of a second: the benchmarks from 3x3 to 10x10 and the 5x5 noisy test set take about 25 minutes on two
cores, more than ``make reproduce``'s hour has left beside the rest. So they have their own command, resumable:
``python -m mrta.replication.experiments.searched`` (``make searched-policies``) appends each finished (scale,
variant) to :data:`NOISE_FREE` (the exact benchmark's instances, noise-free, as notebook 12's table) and
:data:`NOISY` (the Table I test sets under the calibrated noise, noise seed 0, as its table against ``srpt``) and
skips those already there. Each episode is the harness's own, so a row is the same whenever and wherever it was played.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from mrta.evaluate import EpisodeRecord, to_csv
from mrta.execution import ExecutionModel
from mrta.files import atomic_write_text
from mrta.replication import runs
from mrta.replication.experiments import self_improvement as si
from mrta.stats import read_episodes

NOISE_FREE = Path("results") / "searched_noise_free_episodes.csv"
NOISY = Path("results") / "searched_noisy_episodes.csv"
NOISE_FREE_PLAN: dict[str, tuple[str, ...]] = {
    "3x3": ("dagger_best_of_16", "slim_own_best_of_16", "slim_exact_best_of_16"),
    "4x4": ("slim_own_best_of_16",),
    "5x5": ("slim_own_best_of_16", "slim_search_best_of_16"),
    "10x10": ("slim_own_best_of_16",),
}
"""The searched variants at each scale of the exact benchmark (every instance of its file)."""
NOISY_PLAN: dict[str, tuple[str, ...]] = {"5x5": ("dagger_best_of_16", "slim_own_best_of_16")}
"""The searched variants on each Table I test set under the calibrated noise."""
NOISY_INSTANCES = 50
"""Test instances per noisy scale: the noisy table's, so that each episode pairs with ``srpt``'s."""


def _exact_file(name: str) -> Path:
    return Path("results") / name


def run(
    noise_free: str | os.PathLike = NOISE_FREE,
    noisy: str | os.PathLike = NOISY,
    noise_free_plan: Mapping[str, Sequence[str]] = NOISE_FREE_PLAN,
    noisy_plan: Mapping[str, Sequence[str]] = NOISY_PLAN,
    instances: int | None = None,
    noisy_instances: int = NOISY_INSTANCES,
    root: str | os.PathLike = runs.CHECKPOINTS,
    read: Callable[[str], Path] = _exact_file,
    workers: int | None = None,
    log=print,
) -> tuple[list[EpisodeRecord], list[EpisodeRecord]]:
    """Every (scale, variant) of the plans not yet in its file, each appended to it (atomically) once its episodes
    are done; the two files' rows. ``instances``: the first of each benchmark file (default: all of them);
    ``read``: where a benchmark file is, by its name under ``results/``."""
    noise_free, noisy = Path(noise_free), Path(noisy)
    benchmarks = si.benchmarks(read, list(noise_free_plan), instances or 10**9)
    clean = _complete(noise_free, noise_free_plan, log, lambda scale, variants: si.noise_free_episodes(
        {scale: benchmarks[scale]}, variants, root, workers=workers, references=()), benchmarks)  # fmt: skip
    noised = _complete(noisy, noisy_plan, log, lambda scale, variants: si.noisy_episodes(
        [scale], noisy_instances, ExecutionModel(), variants, root, workers=workers, references=()))  # fmt: skip
    return clean, noised


def _complete(path: Path, plan: Mapping[str, Sequence[str]], log, play, available=None) -> list[EpisodeRecord]:
    rows = read_episodes(path) if path.exists() else []
    done = {(f"{r.robots}x{r.groups}", r.method) for r in rows}
    for scale, keys in plan.items():
        if available is not None and scale not in available:
            continue
        for key in keys:
            if (scale, key) in done:
                continue
            found = play(scale, {key: si.VARIANTS[key]})
            rows += found
            atomic_write_text(path, to_csv(rows))
            log(f"{path.name}: {scale} {key} done ({len(found)} episodes)")
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m mrta.replication.experiments.searched", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: one per core)")
    args = parser.parse_args(argv)
    run(workers=args.workers)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
