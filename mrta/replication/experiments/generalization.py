"""The learned policies in settings they were not trained on (ours): the 20x20 checkpoints against ``srpt``, paired.

Every setting changes one thing of the calibrated 20x20 test setting: the robots (10 and 30, at 20 groups: other
test instances), the noise (doubled, zero), the decision semantics (event-driven), the release (coalitions), the
whole model (the calibration grid's best event-driven and coalition-release profiles, as in the sensitivity
table), or the groups themselves: 24 groups of 60 tasks each, the shape of public multi-project networks (MPLIB's
24 projects of 60 activities), with 10 and 20 robots. In each, every method meets the same instances and noise
(common random numbers), and each policy's difference to ``srpt`` is paired.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import replace

from mrta.evaluate import EpisodeRecord, evaluate
from mrta.execution import ExecutionModel
from mrta.generate import GeneratorConfig, instance_set
from mrta.replication.experiments.strong import sensitivity_profiles
from mrta.replication.methods import LABELS
from mrta.stats import compared, paired_difference, summarize
from mrta.stats import markdown as table_markdown
from mrta.training.checkpoint import PolicySchedulerFactory

REFERENCE = "srpt"
TRAINED = (20, 20)
"""The scale the policies were trained at."""
LARGE_GROUPS = GeneratorConfig(min_tasks=60, max_tasks=60, edge_probability=4 / 59)
"""Groups of 60 tasks with 2 precedence edges per task on average (``4 / 59`` of the ordered pairs), as sparse as
PSPLIB's and MPLIB's networks; the paper's groups have 2 to 15 tasks."""
LARGE_INSTANCES = 20
"""The test instances of a large-group setting in ``make reproduce`` (an episode is 1,440 decisions)."""
GROUP_CONFIGS: dict[str, GeneratorConfig] = {
    "24 groups of 60 tasks, 20 robots": LARGE_GROUPS,
    "24 groups of 60 tasks, 10 robots": LARGE_GROUPS,
}
"""The settings that change the groups, with their generator's configuration (the others: the paper's)."""


def settings(calibration: Mapping | None = None, first: int | None = None
             ) -> dict[str, tuple[tuple[int, int], ExecutionModel]]:  # fmt: skip
    """Each setting's name, its scale and its model; the calibration's alternative profiles when it is given;
    only the ``first`` settings where given (a quick run's)."""
    calibrated = ExecutionModel()
    out = {
        "as trained (20 robots, calibrated model)": (TRAINED, calibrated),
        "10 robots": ((10, 20), calibrated),
        "30 robots": ((30, 20), calibrated),
        "noise doubled": (TRAINED, replace(calibrated, noise_std=2 * calibrated.noise_std)),
        "no noise": (TRAINED, replace(calibrated, noise_std=0.0)),
        "event-driven decisions": (TRAINED, replace(calibrated, decision_interval=0.0)),
        "coalition release": (TRAINED, replace(calibrated, release="coalition")),
        "24 groups of 60 tasks, 20 robots": ((20, 24), calibrated),
        "24 groups of 60 tasks, 10 robots": ((10, 24), calibrated),
    }
    for name, profile in sensitivity_profiles(calibration or {"grid": []}).items():
        out[name] = (TRAINED, profile.model())
    return out if first is None else dict(list(out.items())[:first])


def run(
    chosen: Mapping[str, tuple[tuple[int, int], ExecutionModel]],
    checkpoints: Mapping[str, str | os.PathLike],
    instances: int,
    workers: int | None = None,
    large_instances: int = LARGE_INSTANCES,
) -> dict[str, list[EpisodeRecord]]:
    """``srpt`` and every checkpoint (``label -> path``) in every setting, on that scale's first ``instances`` test
    instances (of its groups' configuration, :data:`GROUP_CONFIGS`: then its first ``large_instances``; none: those
    settings are left out)."""
    methods = {
        REFERENCE: REFERENCE,
        **{label: PolicySchedulerFactory(path, name=label) for label, path in checkpoints.items()},
    }
    out = {}
    for name, (scale, model) in chosen.items():
        config = GROUP_CONFIGS.get(name, GeneratorConfig())
        size = large_instances if name in GROUP_CONFIGS else instances
        if size == 0:
            continue
        out[name] = evaluate(methods, instance_set("test", *scale, size=size, config=config), model, workers=workers)
    return out


def table(rows_by_setting: Mapping[str, Sequence[EpisodeRecord]]) -> list[dict]:
    """Per setting: ``srpt``'s mean and each policy's mean with its paired difference to ``srpt`` (in % of its mean)."""
    out = []
    for setting, rows in rows_by_setting.items():
        summary = {s.method: s for s in summarize(rows)}
        reference = summary[REFERENCE]
        scale = f"{reference.robots}x{reference.groups}"
        row: dict = {"setting": setting, "scale": scale, "episodes": reference.episodes,
                     f"{REFERENCE}_mean": reference.mean}  # fmt: skip
        for method, s in summary.items():
            if method == REFERENCE:
                continue
            diff, half = paired_difference(rows, method, REFERENCE)
            row |= {f"{method}_mean": s.mean, f"{method}_vs_srpt": diff / reference.mean,
                    f"{method}_vs_srpt_ci95": half / reference.mean}  # fmt: skip
        out.append(row)
    return out


def markdown(rows: Sequence[dict], command: str) -> str:
    methods = [k.removesuffix("_vs_srpt") for k in rows[0] if k.endswith("_vs_srpt")]

    def cell(r: dict, m: str) -> str:
        rel, half = r[f"{m}_vs_srpt"], r[f"{m}_vs_srpt_ci95"]
        return f"{r[f'{m}_mean']:.0f} ({100 * rel:+.1f}% ± {100 * half:.1f}: **{compared(rel, half)}**)"

    cells = [[r["setting"], r["scale"], f"{r[f'{REFERENCE}_mean']:.0f}", *(cell(r, m) for m in methods)] for r in rows]
    header = ["setting", "scale", LABELS[REFERENCE], *(f"{LABELS.get(m, m)} (vs SRPT)" for m in methods)]
    note = (
        "The policies trained at 20x20 (greedy) in settings they were not trained on, on the first "
        f"{'/'.join(str(e) for e in sorted({r['episodes'] for r in rows}, reverse=True))} test instances of each "
        "setting's scale (fewer for the 1,440-task instances) with the same noise for every method; each "
        "policy's paired difference to SRPT in % of SRPT's mean, with its 95% CI (negative: better)."
    )
    return table_markdown(header, cells) + f"\n\n{note}\n\nMade by: `{command}`\n"
