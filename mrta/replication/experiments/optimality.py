"""How far from optimal (ours, not in the paper): every method against the exact benchmark's best schedules and
proven bounds (:mod:`mrta.exact`), without noise and, in hindsight, under the calibrated noise.

The benchmark files (``results/exact/SCALE.json`` and ``hindsight_SCALE.json``, written by ``make exact``, read by
:func:`mrta.exact.protocol.load`) hold per instance (or episode) the best schedule known and a proven lower bound;
these functions run the methods on the same instances and episodes and read the files, never solving again. Where
a learned policy has no checkpoint of its own scale (3x3, 4x4), the smallest scale it was trained at stands in: its
network takes any size.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from mrta.evaluate import EpisodeRecord, evaluate
from mrta.execution import model_from_dict
from mrta.generate import instance_set, parse_scale
from mrta.replication import paper
from mrta.replication.methods import CLAIRVOYANT, DAGGER, EXTENDED, LABELS, LEARNED, POLICY, SEARCH, scale_name
from mrta.stats import markdown, mean_ci

CLASSICAL: tuple[str, ...] = (*paper.BASELINES, "srpt", "cpath", SEARCH)
METHODS: tuple[str, ...] = (*CLASSICAL, POLICY, EXTENDED, DAGGER)
"""Every method of the gaps' table, in its order."""
HINDSIGHT_METHODS: tuple[str, ...] = (*METHODS, CLAIRVOYANT)
"""Under noise, the legal schedulers and the clairvoyant rollout (an oracle that knows the draws)."""


def limited(data: dict, instances: int) -> dict:
    """A benchmark file's records of its first ``instances`` instances only (a quick run's share)."""
    return {**data, "instances": [r for r in data["instances"] if int(r["instance"]) < instances]}


def shipped(read: Callable[[str], Path], scales: Sequence[str], kind: str, instances: int, prefix: str | None = None
            ) -> dict[str, dict]:  # fmt: skip
    """The benchmark files of ``kind`` at ``scales`` that ``make exact`` wrote (``read``: a notebook's manifest
    reader), each cut to its first ``instances`` instances; a scale with no file is left out, and said so.
    ``prefix``: the files' names before the scale, where not the kind's own (``colgen_exact_``)."""
    from mrta.exact import protocol

    if prefix is None:
        prefix = {protocol.FORMAT: "", protocol.HINDSIGHT_FORMAT: "hindsight_",
                  protocol.PENALIZED_FORMAT: "penalized_", protocol.COLGEN_FORMAT: "colgen_"}[kind]  # fmt: skip
    out = {}
    for scale in scales:
        path = read(f"exact/{prefix}{scale}.json")
        if path.exists():
            out[scale] = limited(protocol.load(path, kind), instances)
        else:
            print(f"{path}: not there (make exact writes it); {scale} is left out")
    return out


def checkpoint_scale(scale: str, trained: Sequence[str] = tuple(scale_name(s) for s in paper.SCALES)) -> str:
    """The scale whose checkpoint a learned policy uses at ``scale``: its own if trained there, else the smallest
    trained scale."""
    return scale if scale in trained else min(trained, key=parse_scale)


def methods_at(scale: str, checkpoints: Mapping[str, Mapping[tuple[int, int], Path]], methods: Sequence[str]) -> dict:
    """``methods`` as :func:`mrta.evaluate.evaluate` takes them at ``scale``: each learned one from its checkpoint
    (``checkpoints[method][scale]``, by :func:`checkpoint_scale`), the clairvoyant rollout as the oracle it is."""
    from mrta.schedulers.clairvoyant import ClairvoyantRollout
    from mrta.training.checkpoint import PolicySchedulerFactory

    out: dict = {}
    for method in methods:
        if method == CLAIRVOYANT:
            out[method] = ClairvoyantRollout
        elif method in LEARNED:
            path = checkpoints[method][parse_scale(checkpoint_scale(scale))]
            out[method] = PolicySchedulerFactory(path, name=method)
        else:
            out[method] = method
    return out


def _solved(data: dict) -> tuple[list, list[int]]:
    robots, groups = parse_scale(data["scale"])
    indices = sorted({int(r["instance"]) for r in data["instances"]})
    return instance_set("test", robots, groups, max(indices) + 1), indices


def benchmark_episodes(
    benchmarks: Mapping[str, dict],
    checkpoints: Mapping[str, Mapping[tuple[int, int], Path]],
    methods: Sequence[str] = METHODS,
    workers: int | None = None,
) -> list[EpisodeRecord]:
    """Every method on each benchmark file's instances under the file's own model, in the file's episodes
    (noise-free: episode 0; hindsight: each instance's seeds)."""
    rows: list[EpisodeRecord] = []
    for scale, data in benchmarks.items():
        instances, indices = _solved(data)
        seeds = sorted({int(r.get("seed", 0)) for r in data["instances"]})
        model = model_from_dict(data["settings"]["model"])
        episodes = {(int(r["instance"]), int(r.get("seed", 0))) for r in data["instances"]}
        found = evaluate(methods_at(scale, checkpoints, methods), instances, model, seeds=seeds, workers=workers)
        rows += [r for r in found if r.instance in indices and (r.instance, r.seed) in episodes]
    return rows


def _by_episode(rows: Sequence[EpisodeRecord], robots: int, groups: int) -> dict[str, dict[tuple[int, int], float]]:
    out: dict[str, dict[tuple[int, int], float]] = {}
    for r in rows:
        if (r.robots, r.groups) == (robots, groups):
            out.setdefault(r.method, {})[(r.instance, r.seed)] = r.average_completion
    return out


def _below_bound(scale: str, values: Mapping[str, Mapping[tuple[int, int], float]],
                 bound: Mapping[tuple[int, int], float]) -> None:  # fmt: skip
    """A ``ValueError`` naming the first method and episode whose value is below that episode's proven bound: no
    schedule may be (the check that every bound holds against every method's schedule)."""
    for method, got in values.items():
        for key, value in got.items():
            if key in bound and value < bound[key] * (1 - 1e-9):
                raise ValueError(
                    f"{scale}: {method} scores {value:.6g} in episode (instance, seed) = {key}, below "
                    f"its bound {bound[key]:.6g}: that bound is wrong, or was found on other draws"
                )


def optimality_table(rows: Sequence[EpisodeRecord], benchmarks: Mapping[str, dict]) -> list[dict]:
    """Per scale of the noise-free benchmark: its instances, how many are proven optimal, the mean remaining gap
    ``(best known - bound) / best known``, how much the best known improves on the search's best incumbent, and
    each method's mean gap ``method / best known - 1`` (95% CI over the instances).

    The best known of an instance is the best of the search's schedule and every method's in ``rows``: where the
    search's budget ends far from the optimum (10x10), a method can find a better schedule than it, and the
    search's own value would then be no yardstick. ``best_from_methods`` counts the instances where one did."""
    out = []
    for scale, data in benchmarks.items():
        robots, groups = parse_scale(scale)
        records = data["instances"]
        values = _by_episode(rows, robots, groups)
        keyed = {(int(r["instance"]), 0): r for r in records}  # the episode key of _by_episode's values
        searched, bound, incumbent = ({k: float(r[name]) for k, r in keyed.items()}
                                      for name in ("objective", "bound", "incumbent"))  # fmt: skip
        _below_bound(scale, values, bound)
        best = {k: min([v, *(got[k] for got in values.values() if k in got)]) for k, v in searched.items()}
        row: dict = {
            "scale": scale,
            "instances": len(records),
            "tasks_mean": float(np.mean([r["tasks"] for r in records])),
        }
        row["optimal"] = sum(r["status"] == "optimal" for r in records)
        row["optimal_share"] = row["optimal"] / len(records)
        row["best_from_methods"] = sum(best[k] < searched[k] for k in best)
        row["bound_gap"], row["bound_gap_ci95"] = mean_ci([(best[k] - bound[k]) / best[k] for k in best])
        row["best_vs_incumbent"], row["best_vs_incumbent_ci95"] = mean_ci([best[k] / incumbent[k] - 1 for k in best])
        row["seconds_mean"] = float(np.mean([r["seconds"] for r in records]))
        row["seconds_max"] = float(np.max([r["seconds"] for r in records]))
        row["nodes"] = int(data["settings"]["nodes"])
        for method in METHODS:
            got = values.get(method, {})
            if got and set(best) <= set(got):
                row[f"{method}_gap"], row[f"{method}_gap_ci95"] = mean_ci([got[k] / best[k] - 1 for k in best])
        out.append(row)
    return out  # fmt: skip


def hindsight_table(rows: Sequence[EpisodeRecord], benchmarks: Mapping[str, dict]) -> list[dict]:
    """Per scale of the hindsight benchmark: its episodes, how many are solved exactly in hindsight, and each
    method's mean ``method / hindsight bound - 1`` (95% CI over the episodes): an upper limit on how far it is from
    the best any scheduler could do in those episodes, knowing the draws."""
    out = []
    for scale, data in benchmarks.items():
        robots, groups = parse_scale(scale)
        records = data["instances"]
        values = _by_episode(rows, robots, groups)
        bound = {(int(r["instance"]), int(r["seed"])): float(r["bound"]) for r in records}
        _below_bound(scale, values, bound)
        row: dict = {"scale": scale, "episodes": len(records), "instances": len({r["instance"] for r in records})}
        row["proven"] = sum(r["proven"] for r in records)
        row["bound_gap"], row["bound_gap_ci95"] = mean_ci([(r["value"] - r["bound"]) / r["value"] for r in records])
        row["seconds_mean"] = float(np.mean([r["seconds"] for r in records]))
        for method in HINDSIGHT_METHODS:
            got = values.get(method, {})
            if got and set(bound) <= set(got):
                row[f"{method}_gap"], row[f"{method}_gap_ci95"] = mean_ci([got[k] / bound[k] - 1 for k in bound])
        out.append(row)
    return out


def colgen_table(bounds: Mapping[str, dict], benchmarks: Mapping[str, dict], pricing: str = "relaxed") -> list[dict]:
    """Per scale of the column-generation files (their ``pricing``: ``relaxed``, or ``exact`` for the files of
    ``--exact-states``): the mean gap ``(upper - bound) / upper`` of the best incumbent (a rule's or the rollout
    search's schedule) to the column-generation bound (95% CI over the instances), and where the exact benchmark
    has the scale, of its best schedule to the column-generation bound and to the search's own bound; the pricing
    rounds, the share converged and the seconds."""
    out = []
    for scale, data in bounds.items():
        records = data["instances"]
        row: dict = {"scale": scale, "pricing": pricing, "instances": len(records),
                     "rounds": int(data["settings"]["rounds"])}  # fmt: skip
        row["gap"], row["gap_ci95"] = mean_ci([(r["upper"] - r["bound"]) / r["upper"] for r in records])
        row["converged"] = sum(r["converged"] for r in records)
        row["rounds_mean"] = float(np.mean([r["rounds"] for r in records]))
        row["seconds_mean"] = float(np.mean([r["seconds"] for r in records]))
        row["seconds_max"] = float(np.max([r["seconds"] for r in records]))
        solved = {int(r["instance"]): r for r in benchmarks.get(scale, {}).get("instances", [])}
        both = [(solved[int(r["instance"])], r) for r in records if int(r["instance"]) in solved]
        if both:
            row["solved"] = len(both)
            row["best_gap"], row["best_gap_ci95"] = mean_ci([(e["objective"] - c["bound"]) / e["objective"]
                                                             for e, c in both])  # fmt: skip
            row["search_gap"], row["search_gap_ci95"] = mean_ci([(e["objective"] - e["bound"]) / e["objective"]
                                                                 for e, c in both])  # fmt: skip
        out.append(row)
    return out


def colgen_markdown(table: Sequence[dict], sweep: dict | None, command: str) -> str:
    def pct(row: dict, key: str) -> str:
        return f"{100 * row[key]:.1f}% ± {100 * row[key + '_ci95']:.1f}" if key in row else "-"

    cells = [
        [r["scale"], r.get("pricing", "relaxed"), r["instances"], pct(r, "gap"), f"{r.get('solved', 0)}",
         pct(r, "best_gap"),
         pct(r, "search_gap"), f"{r['converged']} of {r['instances']}",
         f"{r['rounds_mean']:.0f} (at most {r['rounds']})",
         f"{r['seconds_mean']:.0f} s (at most {r['seconds_max']:.0f})"]
        for r in table
    ]  # fmt: skip
    note = (
        "The column-generation bound without noise (ours, not in the paper; `mrta.bounds.colgen`, `python -m "
        "mrta.exact colgen SCALE`): one schedule per task group, at most `m` robots engaged at each decision tick, "
        "the least sum of completions, its LP solved by HiGHS and its columns priced exactly over a relaxation of "
        "each DAG; the Lagrangian bound of every round is proven. `incumbent to bound` is the best incumbent's (a "
        "rule's or the rollout search's schedule) mean `(upper - bound) / upper`; where the exact benchmark has "
        "solved the instance, `best known to bound` is its best schedule's gap to this bound and `to the search's "
        "bound` to the benchmark's own bound (the search's, the closed form's and this one's, whichever is larger). "
        "`pricing`: `relaxed` prices each group over an in-forest of its DAG with no limit on the robots it engages "
        "at a tick; `exact` (`mrta exact colgen SCALE --exact-states N`, `mrta.bounds.group_dp`) then prices every "
        "edge with at most `m` robots a tick, on the first instances only (it costs minutes an instance)."
    )
    if sweep is not None:
        s = sweep["summary"]
        note += (
            f" Checked against brute force (`mrta exact sweep`, `results/exact/sweep.json`): on "
            f"{s['cases']} tiny cases ({s['noisy']} of them noisy episodes in hindsight), {s['wrong_optimal']} "
            f"wrong optimality verdicts and {s['bound_above']} cases with a bound above the optimum."
        )
    header = ["scale", "pricing", "instances", "incumbent to bound", "solved by the search", "best known to bound",
              "to the search's bound", "converged", "pricing rounds", "seconds"]  # fmt: skip
    return markdown(header, cells) + f"\n\n{note}\n\nMade by: `{command}`\n"


def _cell(row: dict, key: str) -> str:
    if f"{key}_gap" not in row:
        return "-"
    return f"{100 * row[f'{key}_gap']:+.1f}% ± {100 * row[f'{key}_gap_ci95']:.1f}"


def optimality_markdown(table: Sequence[dict], command: str) -> str:
    methods = [m for m in METHODS if any(f"{m}_gap" in r for r in table)]
    cells = [
        [r["scale"], r["instances"], f"{r['tasks_mean']:.0f}", f"{r['nodes']:,}",
         f"{r['optimal']} ({100 * r['optimal_share']:.0f}%)", r["best_from_methods"],
         f"{100 * r['bound_gap']:.2f}% ± {100 * r['bound_gap_ci95']:.2f}",
         f"{100 * r['best_vs_incumbent']:+.1f}%", *(_cell(r, m) for m in methods)]
        for r in table
    ]  # fmt: skip
    seconds = ", ".join(f"{r['scale']} {r['seconds_mean']:.0f} s (at most {r['seconds_max']:.0f})" for r in table)
    note = (
        "How far from optimal without noise (ours, not in the paper). Per scale, the exact benchmark's test "
        "instances (`make exact`: a branch and bound over the simulator's own actions with a budget of nodes per "
        "instance, started from the best of the rules and the rollout search): how many it proved optimal, the "
        "mean remaining gap `(best known - bound) / best known`, and the best known against the best incumbent. "
        "The best known is the best of the search's schedule and every method's below; `best known from a method` "
        "counts the instances where a method's schedule beat the search's. "
        "Each method's column is `method / best known - 1`, mean ± 95% CI over the instances, noise-free: where "
        "the instance is proven, its distance to the optimum. Learned policies at 3x3 and 4x4 use their 5x5 "
        "checkpoints. Mean wall time per instance: "
        f"{seconds}."
    )
    header = ["scale", "instances", "tasks (mean)", "nodes per instance", "proven optimal",
              "best known from a method", "gap to the bound", "best known vs incumbent",
              *(LABELS[m] for m in methods)]  # fmt: skip
    return markdown(header, cells) + f"\n\n{note}\n\nMade by: `{command}`\n"


def hindsight_markdown(table: Sequence[dict], command: str) -> str:
    methods = [m for m in HINDSIGHT_METHODS if any(f"{m}_gap" in r for r in table)]
    cells = [
        [r["scale"], f"{r['episodes']} ({r['instances']} instances)", f"{r['proven']} of {r['episodes']}",
         f"{100 * r['bound_gap']:.1f}% ± {100 * r['bound_gap_ci95']:.1f}", *(_cell(r, m) for m in methods)]
        for r in table
    ]  # fmt: skip
    note = (
        "The hindsight bound under the calibrated noise (ours, not in the paper). Each episode (an instance and a "
        "noise seed) is searched with all its draws known in advance, which no scheduler can know: its bound is "
        "below every scheduler's value in that episode, the clairvoyant rollout's included; where the search ended "
        "(proven) it is the clairvoyant optimum. `gap in hindsight` is the search's own `(best - bound) / best`. "
        "Each method's column is `method / hindsight bound - 1` in the same episodes, mean ± 95% CI: an upper "
        "limit on the room left to it under noise."
    )
    header = ["scale", "episodes", "solved in hindsight", "gap in hindsight", *(LABELS[m] for m in methods)]
    return markdown(header, cells) + f"\n\n{note}\n\nMade by: `{command}`\n"


def penalized_table(rows: Sequence[EpisodeRecord], plain: Mapping[str, dict], penalized: Mapping[str, dict]
                    ) -> list[dict]:  # fmt: skip
    """Per scale of the penalized files (:mod:`mrta.exact.penalty`): the best legal method's mean over the episodes
    (the legal method of least mean in ``rows``; the clairvoyant rollout is no scheduler), and how far below it
    the plain and the penalized hindsight bounds' means lie, ``(best - bound) / best`` of the means with a 95% CI
    paired over the episodes; the penalized searches proven, their weights and seconds."""
    out = []
    for scale, data in penalized.items():
        robots, groups = parse_scale(scale)
        records = {(int(r["instance"]), int(r["seed"])): r for r in data["instances"]}
        values = _by_episode(rows, robots, groups)
        legal = {m: v for m, v in values.items() if m != CLAIRVOYANT and set(records) <= set(v)}
        if not legal:
            continue
        best = min(legal, key=lambda m: np.mean([legal[m][k] for k in records]))
        keys = sorted(records)
        reached = np.array([legal[best][k] for k in keys])
        row: dict = {"scale": scale, "episodes": len(keys), "best_method": best, "best_mean": float(reached.mean())}
        row["proven"] = sum(records[k]["proven"] for k in keys)
        row["weights"] = data["settings"]["penalty"]
        row["seconds_mean"] = float(np.mean([records[k]["seconds"] for k in keys]))
        plain_bounds = {(int(r["instance"]), int(r["seed"])): float(r["bound"]) for r in plain.get(scale, {}).get(
            "instances", [])}  # fmt: skip
        bounds = {"penalized": np.array([float(records[k]["bound"]) for k in keys])}
        if set(keys) <= set(plain_bounds):
            bounds["plain"] = np.array([plain_bounds[k] for k in keys])
        for name, bound in bounds.items():
            gap, ci = mean_ci(list(reached - bound))
            row[f"{name}_bound_mean"] = float(bound.mean())
            row[f"{name}_gap"], row[f"{name}_gap_ci95"] = gap / reached.mean(), ci / reached.mean()
        out.append(row)
    return out


def penalized_markdown(table: Sequence[dict], command: str) -> str:
    def gap(r: dict, name: str) -> str:
        return f"{100 * r[f'{name}_gap']:.1f}% ± {100 * r[f'{name}_gap_ci95']:.1f}" if f"{name}_gap" in r else "-"

    cells = [
        [r["scale"], r["episodes"], f"{LABELS[r['best_method']]}: {r['best_mean']:.0f}", gap(r, "plain"),
         gap(r, "penalized"), f"{r['proven']} of {r['episodes']}",
         f"end {r['weights']['end']:g}, work {r['weights']['work']:g}", f"{r['seconds_mean']:.0f}"]
        for r in table
    ]  # fmt: skip
    note = (
        "The penalized hindsight bound under the calibrated noise (ours, not in the paper; `mrta.exact.penalty`). "
        "Each episode is searched knowing its draws, as for the plain hindsight bound, but each action is charged "
        "for the luck of its own draws against their mean, weighted by `end` (its last part's work) and `work` (its "
        "robot-time). The charges average zero for every scheduler that cannot see the future, so the mean over "
        "the episodes of the penalized bound is below every such scheduler's mean, for any weights; it holds for "
        "the mean, not in each episode. Columns: the best legal method's mean average completion over the "
        "episodes, and how far below it each bound's mean lies, `(best - bound) / best`, ± a 95% CI paired over "
        "the episodes; the penalized searches that ended within their node budget; the weights; seconds per episode."
    )
    header = ["scale", "episodes", "best legal method", "plain bound below it", "penalized bound below it",
              "penalized searches proven", "weights", "seconds"]  # fmt: skip
    return markdown(header, cells) + f"\n\n{note}\n\nMade by: `{command}`\n"


def proven_share(table: Sequence[dict], scale: str) -> float:
    """The share of ``scale``'s instances proven optimal (``nan`` if the scale is not in the table)."""
    row = next((r for r in table if r["scale"] == scale), None)
    return math.nan if row is None else row["optimal_share"]


__all__ = [
    "CLASSICAL",
    "HINDSIGHT_METHODS",
    "METHODS",
    "benchmark_episodes",
    "checkpoint_scale",
    "colgen_markdown",
    "colgen_table",
    "hindsight_markdown",
    "hindsight_table",
    "methods_at",
    "optimality_markdown",
    "optimality_table",
    "penalized_markdown",
    "penalized_table",
    "proven_share",
    "shipped",
    "limited",
]
