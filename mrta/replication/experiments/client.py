"""The Gymnasium env's reference client beside the project's schedulers (ours): sb3-contrib's MaskablePPO, trained on
``mrta/MRTAFlat-v0`` (:mod:`mrta.gym.client`), on the 5x5 test set with the same instances and noise as Table I.

The other methods' episodes are read from notebooks 02 and 05's per-episode files, so nothing is run twice and
every difference is paired (common random numbers).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from mrta.evaluate import EpisodeRecord, evaluate
from mrta.generate import instance_set
from mrta.gym.client import LABEL, AgentFactory, read_config, training_hours
from mrta.replication import runs
from mrta.replication.checkpoints import in_repository
from mrta.replication.methods import EXTENDED, LABELS, POLICY
from mrta.stats import compared, paired_difference, read_episodes, summarize
from mrta.stats import markdown as table_markdown

CHECKPOINT = runs.CHECKPOINTS / f"{runs.CLIENT}.pt"
"""The shipped client run (``make train-client``: :func:`main`)."""
SCALE = (5, 5)
REFERENCE = "srpt"
"""The client is compared with the strongest classical scheduler at 5x5."""
BESIDE = ("mininterfere", "srpt", POLICY, EXTENDED)
"""The project's methods in its table: the paper's strongest baseline, ours, and both learned policies."""
EPISODE_FILES = ("table1_episodes.csv", "strong_episodes.csv")


def run(
    checkpoint: str | os.PathLike,
    instances: int,
    episode_files: Sequence[str | os.PathLike],
    workers: int | None = None,
):
    """The client's episodes on the test set, with the other methods' episodes on the same test episodes (read
    from ``episode_files``, notebook 02's and 05's :data:`EPISODE_FILES`)."""
    test = instance_set("test", *SCALE, size=instances)
    rows = evaluate({LABEL: AgentFactory(str(checkpoint))}, test, workers=workers)
    shared = {(r.robots, r.groups, r.instance, r.seed) for r in rows}
    others: list[EpisodeRecord] = []
    for path in map(Path, episode_files):
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no such file (notebooks 02 and 05 write it)")
        others += [
            r for r in read_episodes(path) if r.method in BESIDE and (r.robots, r.groups, r.instance, r.seed) in shared
        ]
    missing = [m for m in BESIDE if not any(r.method == m for r in others)]
    if missing:
        raise ValueError(f"{', '.join(map(str, episode_files))}: no 5x5 test episodes of {', '.join(missing)}")
    return others + rows


def table(rows: Sequence[EpisodeRecord], checkpoint: str | os.PathLike) -> list[dict]:
    """One row per method: mean, CI, decision time, and the paired difference to ``srpt`` in % of its mean."""
    summary = {s.method: s for s in summarize(rows)}
    reference = summary[REFERENCE].mean
    config = read_config(checkpoint)
    out = []
    for method in (*BESIDE, LABEL):
        s = summary[method]
        row = {
            "method": config.label if method == LABEL else LABELS[method],
            "episodes": s.episodes,
            "mean": s.mean,
            "ci95": s.ci95,
            "decision_ms": s.mean_decision_ms,
        }
        if method != REFERENCE:
            diff, half = paired_difference(rows, method, REFERENCE)
            row |= {"vs_srpt": diff / reference, "vs_srpt_ci95": half / reference}
        if method == LABEL:
            row["training_hours"] = training_hours(checkpoint)
        out.append(row)
    return out


def markdown(rows: Sequence[dict], command: str) -> str:
    cells = []
    for r in rows:
        versus = "-"
        if "vs_srpt" in r:
            rel, half = r["vs_srpt"], r["vs_srpt_ci95"]
            versus = f"{100 * rel:+.1f}% ± {100 * half:.1f}: **{compared(rel, half)}**"
        hours = f"{r['training_hours']:.2f}" if "training_hours" in r else ""
        cells.append([r["method"], f"{r['mean']:.0f} ± {r['ci95']:.0f}", versus, f"{r['decision_ms']:.3g}", hours])
    header = ["method (5x5)", "average completion", f"vs {LABELS[REFERENCE]} (paired)", "decision ms", "training h"]
    note = (
        f"Mean average task-group completion time over the {rows[0]['episodes']} 5x5 test episodes (the calibrated "
        "model, the same instances and noise as Table I), ± its 95% CI; the paired difference to SRPT in % of its "
        "mean (negative: better). The last row is sb3-contrib's MaskablePPO (`MultiInputPolicy`, the library's "
        "defaults but for those in `mrta/gym/client.py`) trained on `mrta/MRTAFlat-v0` with the exact mask, greedy, "
        "scored by the project's harness; the training hours are its own run's (`make train-client`)."
    )
    return table_markdown(header, cells) + f"\n\n{note}\n\nMade by: `{command}`\n"


def main() -> int:
    """``python -m mrta.replication.experiments.client``: train the shipped client run into :data:`CHECKPOINT`
    if it is missing."""
    from mrta.gym.client import ClientConfig, train

    weights = in_repository(CHECKPOINT)
    if weights.exists():
        print(f"{CHECKPOINT} exists: nothing to train (delete it, its .config.json and .csv to train again)")
        return 0
    weights.parent.mkdir(parents=True, exist_ok=True)
    log = train(ClientConfig(), weights)
    print(f"wrote {CHECKPOINT}: {log[-1]['steps']} steps in {log[-1]['time/seconds'] / 3600:.2f} h")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
