"""The DAgger policies against the search they imitate (ours): quality, paired against ``srpt`` and the search, and
decision time, without noise and with the calibrated noise.

The ``dagger`` runs of the registry teach the extended policy the noise-free rollout search
(:class:`~mrta.schedulers.rollout.NominalRollout`) on the policy's own states without noise, then continue with
PPO on the calibrated model (``-ppo``; at 20x20 from the 5x5 policy, at 15x15 from the 20x20 one, at 10x10 from the
20x20 one taught again by the search there). The search is ``rollout``: without noise the exact rollout (the
teacher), with noise its Monte Carlo version; under noise the teacher itself (``rollout_nominal``) is shown too, to
tell how good a label it gives there, and the clairvoyant rollout (:mod:`.headroom`), to tell how
much room there is. :func:`sweep` puts the 20x20 DAgger policy on Figure 4's sizes beside ``srpt`` and the extended
policy, and :func:`regret_test_sets` scores each policy's own decisions by the teacher
(:mod:`.imitation`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

from mrta.evaluate import EpisodeRecord, evaluate
from mrta.execution import ExecutionModel
from mrta.generate import instance_set
from mrta.replication import runs
from mrta.replication.checkpoints import checkpoint_path, describe
from mrta.replication.experiments.ablation import versus_text
from mrta.replication.experiments.headroom import evaluate_clairvoyant
from mrta.replication.experiments.imitation import CLOSE, COSTLY, DecisionRegret, decision_regrets
from mrta.replication.methods import (
    DAGGER,
    DEEP,
    EXTENDED,
    SEARCH,
    TEACHER,
    by_size,
    label,
    parse_scale,
)
from mrta.stats import markdown, relative_difference, summarize
from mrta.training.checkpoint import PolicySchedulerFactory, read_log

REFERENCES = ("srpt", SEARCH)


def scales(root: str | os.PathLike = runs.CHECKPOINTS) -> list[str]:
    """The scales with a DAgger checkpoint (any run of the ``dagger`` group) under ``root``."""
    return [s for s in runs.SCALES if any(key != EXTENDED for key in shipped(s, root))]


def compared_runs(scale: str) -> list[runs.Run]:
    """The learned methods of the comparison at ``scale``, in the registry's order: the extended policy and every
    run of the ``dagger`` group that stands as a method there (:attr:`~mrta.replication.runs.Run.method`)."""
    return [r for r in runs.RUNS.values() if r.scale == scale and r.method
            and (r.method == EXTENDED or r.group == "dagger")]  # fmt: skip


def shipped(scale: str, root: str | os.PathLike = runs.CHECKPOINTS) -> dict[str, tuple[str, object]]:
    """Each learned method of :func:`compared_runs` whose checkpoint at ``scale`` is under ``root``: its run's name
    and checkpoint."""
    found = {}
    for r in compared_runs(scale):
        path = checkpoint_path(r.name, root)
        if path.exists():
            found[r.method] = (r.name, path)
    return found


def union(*scale_lists: Sequence[str]) -> list[str]:
    """The scales of every list, each once, smallest first."""
    return by_size(s for scales in scale_lists for s in scales)


def methods(scale: str, root: str | os.PathLike, noisy: bool, search: bool, deep: bool = False) -> dict:
    """``srpt``, the search where ``search`` (and its teacher under noise), the deep search where ``deep``, and each
    learned policy whose checkpoint is under ``root``, as the harness takes them."""
    out: dict = {"srpt": "srpt"}
    if search:
        out[SEARCH] = SEARCH
        if noisy:
            out[TEACHER] = TEACHER
    if deep:
        out[DEEP] = DEEP
    out |= {key: PolicySchedulerFactory(path, name=key) for key, (_, path) in shipped(scale, root).items()}
    return out


def run_test_sets(
    scale_names: Sequence[str],
    root: str | os.PathLike,
    instances: int,
    model: ExecutionModel,
    search_scales: Sequence[str],
    workers: int | None = None,
    clairvoyant_scales: Sequence[str] = (),
    deep_scales: Sequence[str] = (),
    known: Sequence[EpisodeRecord] = (),
) -> list[EpisodeRecord]:
    """Every method of :func:`methods` on each scale's test set under ``model`` (noise seed 0; the deep search at
    ``deep_scales``), and at ``clairvoyant_scales`` the clairvoyant rollout (:mod:`.headroom`) on
    the same episodes. A method whose episodes at a scale are among ``known`` (notebook 05's, on the same test
    sets and noise seeds under the same model) is read from them instead of run again."""
    noisy = not model.is_nominal
    rows: list[EpisodeRecord] = []
    for scale in scale_names:
        m, n = parse_scale(scale)
        chosen = methods(scale, root, noisy, scale in search_scales, scale in deep_scales)
        test_set = instance_set("test", m, n, size=instances)
        reused = {key: [r for r in known if (r.method, r.robots, r.groups) == (key, m, n)] for key in chosen}
        reused = {key: found for key, found in reused.items() if len(found) == instances}
        run = {key: method for key, method in chosen.items() if key not in reused}
        evaluated = evaluate(run, test_set, model, workers=workers) if run else []
        rows += [r for key in chosen for r in (reused[key] if key in reused else
                                                [e for e in evaluated if e.method == key])]  # fmt: skip
        if scale in clairvoyant_scales:
            rows += evaluate_clairvoyant(test_set, model, workers=workers)
    return rows


def _episodes(table: Sequence[dict]) -> str:
    """The table's numbers of episodes per row, each once (``50``, or ``10/50``)."""
    return "/".join(str(e) for e in sorted({r["episodes"] for r in table}))


def _with_note(header: Sequence[str], cells: list, note: str, command: str, checkpoints: str = "") -> str:
    """A table, its note (with the checkpoints' names when given) and the command that made it."""
    if checkpoints:
        note += f" Checkpoints: {checkpoints}."
    return markdown(header, cells) + f"\n\n{note}\n\nMade by: `{command}`\n"


def regret_test_sets(
    scale_names: Sequence[str], root: str | os.PathLike, instances: int, workers: int | None = None
) -> list[DecisionRegret]:
    """The teacher's regret (:mod:`.imitation`) of every decision of ``srpt`` and of each learned
    policy under ``root``, on the first ``instances`` test instances of each scale, without noise."""
    rows: list[DecisionRegret] = []
    for scale in scale_names:
        m, n = parse_scale(scale)
        chosen = methods(scale, root, noisy=False, search=False)
        rows += decision_regrets(chosen, instance_set("test", m, n, size=instances), workers=workers)
    return rows


def regret_markdown(table: Sequence[dict], command: str) -> str:
    """:func:`mrta.replication.experiments.imitation.regret_summary` as a table, one row per scale and method."""
    header = ["scale", "method", "decisions", "as good as the teacher's", f"within {100 * CLOSE:g}%",
              f"costing over {100 * COSTLY:g}%", "mean regret"]  # fmt: skip

    def share(r: dict, key: str) -> str:
        return f"{100 * r[key]:.0f}% ± {100 * r[f'{key}_ci95']:.0f}"

    cells = [
        [r["scale"], label(r["method"]), r["decisions"], share(r, "as_good"), share(r, "close"),
         share(r, "costly"), f"{r['mean_regret_pct']:.2f}% ± {r['mean_regret_pct_ci95']:.2f}"]
        for r in table
    ]  # fmt: skip
    episodes = _episodes(table)
    note = (
        f"Without noise, each method's own greedy episodes on the first {episodes} test instances of each scale. At "
        "every decision with more than one candidate the teacher (`rollout_nominal`, the exact search) scores its "
        "candidates and the method's choice by a rollout of srpt after each; the choice's regret is its cost over "
        "the best candidate's, minus 1. Shares of decisions and the mean regret are means over episodes (each "
        "episode's own share) ± their 95% CI. This measures how closely a method follows the teacher, not how good "
        "it is: after its choice a policy goes on with its own decisions, not srpt's, so regrets do not add up to "
        "a difference in completion time."
    )
    return _with_note(header, cells, note, command)


SWEEP_SCALE = "20x20"
"""The policies of Figure 4's sweep (20 robots, 25 to 80 groups) are those trained at 20x20, as in the paper."""
SWEEP_REFERENCES = ("srpt", EXTENDED)
"""The sweep pairs each method with ``srpt`` and with the extended policy (the learned policy it would replace)."""


def sweep(
    previous: Sequence[EpisodeRecord], root: str | os.PathLike, workers: int | None = None
) -> list[EpisodeRecord]:
    """Figure 4's sweep: ``srpt``'s and the 20x20 extended policy's rows from ``previous`` (notebook 05's
    ``figure4_strong_episodes.csv``, so nothing is run twice), and the 20x20 DAgger policy (under ``root``) on the
    same episodes: each size's first test instances, as many as ``previous`` holds, noise seed 0, the calibrated
    model."""
    kept = [r for r in previous if r.method in SWEEP_REFERENCES]
    if {r.seed for r in kept} - {0}:
        raise ValueError("the sweep's episodes run with noise seed 0 only")
    found = shipped(SWEEP_SCALE, root)
    if DAGGER not in found:
        return kept
    policy = {DAGGER: PolicySchedulerFactory(found[DAGGER][1], name=DAGGER)}
    rows = list(kept)
    for robots, groups in dict.fromkeys((r.robots, r.groups) for r in kept):
        size = 1 + max(r.instance for r in kept if (r.robots, r.groups) == (robots, groups))
        rows += evaluate(policy, instance_set("test", robots, groups, size=size), workers=workers)
    return rows


def training_curves(
    scale_names: Sequence[str],
    root: str | os.PathLike,
    validation_size: int,
    search_scales: Sequence[str],
    workers: int | None = None,
) -> tuple[dict, dict]:
    """Each DAgger run's log (by run name), and beside it the greedy means of ``srpt`` and, at ``search_scales``,
    of the teacher (``rollout_nominal``) on the first ``validation_size`` instances of the run's validation set, in
    the model the run trained on (each scale and model evaluated once)."""
    curves, references, levels = {}, {}, {}
    for scale in scale_names:
        m, n = parse_scale(scale)
        validation = instance_set("validation", m, n, validation_size)
        for method, (name, path) in shipped(scale, root).items():
            if method == EXTENDED:
                continue
            model = runs.run(name).config.model
            if (scale, model) not in levels:
                chosen = ["srpt", TEACHER] if scale in search_scales else ["srpt"]
                levels[(scale, model)] = {s.method: s.mean for s in summarize(evaluate(chosen, validation, model,
                                                                                      workers=workers))}  # fmt: skip
            curves[name] = read_log(path)
            references[name] = levels[(scale, model)]
    return curves, references


def curve_titles(curves: Mapping[str, object]) -> dict[str, str]:
    """Each run of :func:`training_curves`, by name: its method's label and its scale (a panel's title)."""
    out = {}
    for name in curves:
        run = runs.run(name)
        out[name] = f"{label(run.method) if run.method else name}, {run.scale}"
    return out


def comparison(rows: Sequence[EpisodeRecord], setting: str, references: Sequence[str] = REFERENCES) -> list[dict]:
    """Per scale and method: mean, CI, decision time, and the paired difference to each of ``references`` present
    (in % of its mean, negative: better) with its decision-time ratio."""
    out = []
    for robots, groups in dict.fromkeys((r.robots, r.groups) for r in rows):
        sel = [r for r in rows if (r.robots, r.groups) == (robots, groups)]
        summary = {s.method: s for s in summarize(sel)}
        for method, s in summary.items():
            row: dict = {"setting": setting, "scale": f"{robots}x{groups}", "method": method, "episodes": s.episodes,
                         "mean": s.mean, "ci95": s.ci95, "decision_ms": s.mean_decision_ms}  # fmt: skip
            for reference in references:
                if reference in summary and reference != method:
                    rel, half = relative_difference(sel, method, reference, summary[reference].mean)
                    row[f"vs_{reference}"], row[f"vs_{reference}_ci95"] = rel, half
                    row[f"time_vs_{reference}"] = s.mean_decision_ms / summary[reference].mean_decision_ms
            out.append(row)
    return out


def checkpoints_text(scale_names: Sequence[str], root: str | os.PathLike = runs.CHECKPOINTS) -> str:
    """Each learned method's checkpoint in words (:func:`mrta.replication.checkpoints.describe`), scale by scale."""
    parts = [
        f"{key} {describe(name, root)}" for scale in scale_names for key, (name, _) in shipped(scale, root).items()
    ]
    return "; ".join(parts)


def comparison_markdown(table: Sequence[dict], command: str, checkpoints: str = "") -> str:
    header = ["setting", "scale", "method", "mean ± 95% CI", "vs SRPT", "vs the search", "ms per decision",
              "time / search's"]  # fmt: skip
    cells = [
        [r["setting"], r["scale"], label(r["method"]), f"{r['mean']:.0f} ± {r['ci95']:.0f}",
         versus_text(r, "srpt"), versus_text(r, SEARCH), f"{r['decision_ms']:.3g}",
         f"{r['time_vs_rollout']:.3g}" if "time_vs_rollout" in r else "-"]
        for r in table
    ]  # fmt: skip
    episodes = _episodes(table)
    note = (
        f"Mean average task-group completion time over the {episodes} test episodes of each scale (noise seed 0, the "
        "same instances and noise for every method), ± its 95% CI. Differences are paired per instance, in % of the "
        "reference's mean, with their 95% CI (negative: better). The search is `rollout`: without noise one rollout "
        "of srpt per candidate on the exact copy of the state (the DAgger teacher); with noise 4 candidates x 16 "
        "Monte Carlo samples. The deep search (`rollout_deep`) scores the search's 4 best candidates again by every "
        "candidate of their next decision, each rolled out by srpt, on the nominal copy. srpt's and the search's "
        "episodes are notebook 05's, on the same test sets. Decision times are measured during these evaluations "
        "(two worker processes sharing the machine; a compiled rule's is its episode's time over its decisions)."
    )
    return _with_note(header, cells, note, command, checkpoints)


def sweep_markdown(table: Sequence[dict], command: str, checkpoints: str = "") -> str:
    """The sweep's :func:`comparison` (with :data:`SWEEP_REFERENCES`) as a table, one row per groups and method."""
    header = ["scale", "method", "mean ± 95% CI", "vs SRPT", "vs the extended policy", "ms per decision"]
    cells = [
        [r["scale"], label(r["method"]), f"{r['mean']:.0f} ± {r['ci95']:.0f}",
         versus_text(r, "srpt"), versus_text(r, EXTENDED), f"{r['decision_ms']:.3g}"]
        for r in table
    ]  # fmt: skip
    episodes = _episodes(table)
    note = (
        f"Figure 4's sweep (20 robots, the calibrated model): mean average task-group completion time over the "
        f"{episodes} test episodes of each number of groups (noise seed 0: the instances and noise of Figure 4, the "
        "same for every method), ± its 95% CI. Differences are paired per instance, in % of the reference's mean, "
        "with their 95% CI (negative: better). The policies are those trained at 20x20. SRPT's and the extended "
        "policy's episodes are notebook 05's (`figure4_strong_episodes.csv`). Decision times are measured during "
        "the evaluations (two worker processes sharing the machine)."
    )
    return _with_note(header, cells, note, command, checkpoints)
