"""Beyond the paper (our additions): strong classical schedulers, lower bounds, optimality gaps, sensitivity.

The paper compares its policy only with Random, GCH and MinInterfere, all blind to the
objective. These functions put beside them the schedulers of :mod:`mrta.schedulers`
that aim at it (``srpt``, ``cpath``, ``lookahead``), the lower bounds of
:mod:`mrta.bounds`, and the same comparison under the other semantics the calibration
considered. The paper's methods and the policy are read from Table I's and Figure 4's
per-episode files, so ours run on the same instances and noise seeds (common random
numbers) and nothing is run twice.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from mrta.bounds import closed_form_bound, cpsat_bound
from mrta.evaluate import EpisodeRecord, evaluate
from mrta.execution import ExecutionModel
from mrta.generate import instance_set
from mrta.parallel import parallel_map
from mrta.replication import paper
from mrta.replication.experiments.calibrate import Profile
from mrta.replication.experiments.paper_tables import method_cells
from mrta.replication.methods import EXTENDED, LABELS, POLICY, STRONG_CLASSICAL, parse_scale
from mrta.stats import compared, markdown, mean_ci, relative_difference, summarize, table_csv

OURS: tuple[str, ...] = STRONG_CLASSICAL
COSTLY: tuple[str, ...] = ("lookahead", "rollout")
"""The searches: milliseconds to a second per decision, so run only at the scales a notebook names."""
SWEEP: tuple[str, ...] = ("srpt", "cpath")
"""Ours on Figure 4's 25..80 groups: the lookahead's trials cost grows with the square of the tasks."""
CLASSICAL: tuple[str, ...] = (*paper.BASELINES, *OURS)
LEARNED: tuple[str, ...] = (POLICY, EXTENDED)
"""The learned policies: the paper's network and our extended one."""
METHODS: tuple[str, ...] = (*CLASSICAL, *LEARNED)


def run_on_test_sets(
    scales: Sequence[tuple[int, int]],
    methods: Mapping[str, object] | Sequence[str],
    instances: int,
    model: ExecutionModel | None = None,
    workers: int | None = None,
) -> list[EpisodeRecord]:
    """``methods`` on each scale's fixed test set (noise seed 0), as Table I runs them."""
    rows: list[EpisodeRecord] = []
    for scale in scales:
        rows += evaluate(methods, instance_set("test", *scale, size=instances), model, workers=workers)
    return rows


def _scales(rows: Sequence[EpisodeRecord]) -> list[tuple[int, int]]:
    return list(dict.fromkeys((r.robots, r.groups) for r in rows))


# ------------------------------------------------------------------------------------------- strength
@dataclass(frozen=True)
class StrengthRow:
    """One scale: every method's mean, CI and decision time; each against MinInterfere; each learned policy
    against the strongest classical scheduler."""

    scale: str
    episodes: int
    means: dict[str, float]
    ci95: dict[str, float]
    decision_ms: dict[str, float]
    vs_mininterfere: dict[str, tuple[float, float]]
    """``method / MinInterfere - 1`` from the paired per-episode differences, and its 95% CI half-width."""
    best_classical: str
    learned_vs_best: dict[str, tuple[float, float]]
    """Per learned policy present: ``policy / best classical - 1`` (paired), and its 95% CI half-width."""


def strength_table(rows: Sequence[EpisodeRecord]) -> list[StrengthRow]:
    out = []
    for robots, groups in _scales(rows):
        sel = [r for r in rows if (r.robots, r.groups) == (robots, groups)]
        summary = {s.method: s for s in summarize(sel)}
        reference = summary["mininterfere"].mean
        versus = {m: relative_difference(sel, m, "mininterfere", reference) for m in summary if m != "mininterfere"}
        best = min((m for m in CLASSICAL if m in summary), key=lambda m: summary[m].mean)
        learned = {m: relative_difference(sel, m, best, summary[best].mean) for m in LEARNED if m in summary}
        out.append(
            StrengthRow(
                scale=f"{robots}x{groups}",
                episodes=summary["mininterfere"].episodes,
                means={m: s.mean for m, s in summary.items()},
                ci95={m: s.ci95 for m, s in summary.items()},
                decision_ms={m: s.mean_decision_ms for m, s in summary.items()},
                vs_mininterfere=versus,
                best_classical=best,
                learned_vs_best=learned,
            )
        )
    return out


def _present(rows: Sequence, attribute: str = "means") -> list[str]:
    return [m for m in METHODS if any(m in getattr(r, attribute) for r in rows)]


def strength_csv(table: Sequence[StrengthRow]) -> str:
    """The strength table as CSV: per method its mean, CI, decision time and difference to MinInterfere, then the
    learned policies against the strongest classical scheduler."""
    methods = _present(table)
    records = []
    for r in table:
        record: dict = {"scale": r.scale, "episodes": r.episodes}
        for m in methods:
            rel, half = r.vs_mininterfere.get(m, (None, None))
            record |= {f"{m}_mean": r.means.get(m), f"{m}_ci95": r.ci95.get(m),
                       f"{m}_decision_ms": r.decision_ms.get(m), f"{m}_vs_mininterfere": rel,
                       f"{m}_vs_mininterfere_ci95": half}  # fmt: skip
        record["best_classical"] = r.best_classical
        for m in LEARNED:
            rel, half = r.learned_vs_best.get(m, (None, None))
            record |= {f"{m}_vs_best": rel, f"{m}_vs_best_ci95": half}
        records.append(record)
    return table_csv(records)


def strength_markdown(table: Sequence[StrengthRow], command: str) -> str:
    methods = _present(table)
    learned = [m for m in LEARNED if any(m in r.learned_vs_best for r in table)]
    cells = []
    for r in table:

        def mean(m: str, r: StrengthRow = r) -> str:
            text = f"{r.means[m]:.0f} ± {r.ci95[m]:.0f}"
            if m in r.vs_mininterfere:
                rel, half = r.vs_mininterfere[m]
                text += f" ({100 * rel:+.1f}% ± {100 * half:.1f})"
            return text

        def versus(m: str, r: StrengthRow = r) -> str:
            rel, half = r.learned_vs_best[m]
            return f"{100 * rel:+.1f}% ± {100 * half:.1f} vs {LABELS[r.best_classical]}: **{compared(rel, half)}**"

        cells.append(
            [r.scale, *method_cells(r.means, methods, mean), *method_cells(r.learned_vs_best, learned, versus)]
        )
    header = ["scale", *(LABELS[m] for m in methods), *(f"{LABELS[m]} vs strongest classical" for m in learned)]
    times = " · ".join(
        f"{LABELS[m]} " + "/".join(f"{r.decision_ms[m]:.3g}" for r in table if m in r.decision_ms) for m in methods
    )
    note = (
        f"Mean average task-group completion time over the {table[0].episodes} test episodes of each scale (the "
        "calibrated model, the same instances and noise as Table I), ± its 95% CI; in brackets, the paired "
        "difference to MinInterfere with its 95% CI. Last columns: each learned policy against the classical "
        "scheduler with the lowest mean at that scale (paired 95% CI). Columns marked (ours) are additions to the "
        "paper. "
        "Mean decision time in ms, scale by scale, as measured during these evaluations (worker processes sharing "
        f"the machine, so above Table II's, which times decisions alone and is the figure to quote): {times}."
    )
    return markdown(header, cells) + f"\n\n{note}\n\nMade by: `{command}`\n"


def sweep_points(table: Sequence[StrengthRow]) -> list[dict]:
    """A strength table over Figure 4's sizes, as the rows :func:`mrta.plots.figure4` draws."""
    return [
        {
            "groups": parse_scale(r.scale)[1],
            **{f"{m}_{k}": v for m in r.means for k, v in (("mean", r.means[m]), ("ci95", r.ci95[m]))},
        }
        for r in table
    ]


# ------------------------------------------------------------------------------------------- bounds, gaps
def _instance_bounds(job: tuple) -> dict:
    robots, groups, index, instance, model, cpsat_limit = job
    closed = closed_form_bound(instance, model)
    row = {"robots": robots, "groups": groups, "instance": index, "closed_form": closed.value}
    row.update(cpsat=np.nan, cpsat_status="", cpsat_relaxation_schedule=np.nan, cpsat_seconds=0.0)
    if cpsat_limit:
        exact = cpsat_bound(instance, model, time_limit=cpsat_limit)
        row.update(
            cpsat=exact.value,
            cpsat_status=exact.status,
            cpsat_relaxation_schedule=np.nan if exact.relaxation_schedule is None else exact.relaxation_schedule,
            cpsat_seconds=exact.seconds,
        )
    row["best"] = float(np.nanmax([row["closed_form"], row["cpsat"]]))
    return row


def bounds_on_test_sets(
    scales: Sequence[tuple[int, int]],
    instances: int,
    model: ExecutionModel | None = None,
    cpsat_limits: Mapping[tuple[int, int], float] | None = None,
    workers: int | None = None,
) -> list[dict]:
    """Per test instance: the closed-form bound, CP-SAT's (where ``cpsat_limits`` gives the scale a deterministic
    time limit), and the best of them, under the nominal part of ``model``."""
    model = (model if model is not None else ExecutionModel()).nominal()
    limits = dict(cpsat_limits or {})
    jobs = [
        (*scale, i, inst, model, limits.get(scale, 0.0))
        for scale in scales
        for i, inst in enumerate(instance_set("test", *scale, size=instances))
    ]
    return parallel_map(_instance_bounds, jobs, workers or os.cpu_count() or 1)


def gap_table(noise_free: Sequence[EpisodeRecord], bounds: Sequence[dict]) -> list[dict]:
    """Per scale: the mean best bound, CP-SAT's statuses, and every method's mean gap ``result / bound - 1``
    over the instances (noise-free runs), with its 95% CI."""
    best = {(b["robots"], b["groups"], b["instance"]): b["best"] for b in bounds}
    out = []
    for robots, groups in _scales(noise_free):
        scale_bounds = [b for b in bounds if (b["robots"], b["groups"]) == (robots, groups)]
        row: dict = {"scale": f"{robots}x{groups}", "instances": len(scale_bounds)}
        row["closed_form_mean"] = float(np.mean([b["closed_form"] for b in scale_bounds]))
        row["bound_mean"] = float(np.mean([b["best"] for b in scale_bounds]))
        statuses = [b["cpsat_status"] for b in scale_bounds if b["cpsat_status"]]
        row["cpsat_statuses"] = ", ".join(f"{statuses.count(s)} {s}" for s in sorted(set(statuses))) or "not run"
        lifted = [b["cpsat"] / b["closed_form"] - 1 for b in scale_bounds if b["cpsat_status"]]
        row["cpsat_lift_mean"] = float(np.mean(lifted)) if lifted else ""
        for method in METHODS:
            sel = [r for r in noise_free if (r.method, r.robots, r.groups) == (method, robots, groups)]
            if sel:
                gaps = [r.average_completion / best[(robots, groups, r.instance)] - 1 for r in sel]
                row[f"{method}_mean"] = float(np.mean([r.average_completion for r in sel]))
                row[f"{method}_gap"], row[f"{method}_gap_ci95"] = mean_ci(gaps)
        out.append(row)
    return out


def gap_markdown(table: Sequence[dict], command: str) -> str:
    methods = [m for m in METHODS if any(f"{m}_gap" in r for r in table)]
    cells = []
    for r in table:
        lift = "" if r["cpsat_lift_mean"] == "" else f"; {100 * r['cpsat_lift_mean']:+.2f}% over the closed form"
        gaps = [
            f"{100 * r[f'{m}_gap']:+.0f}% ± {100 * r[f'{m}_gap_ci95']:.0f}" if f"{m}_gap" in r else "-" for m in methods
        ]
        cells.append([r["scale"], f"{r['bound_mean']:.0f}", f"{r['cpsat_statuses']}{lift}", *gaps])
    note = (
        "Noise-free optimality gap (ours, not in the paper): every method run with the execution noise off on the "
        f"{table[0]['instances']} test instances of each scale, as `result / lower bound - 1` per instance, mean ± 95% "
        "CI. The lower bound is the best of the closed-form bound and CP-SAT's proven bound (where run) on the "
        "relaxation of `mrta.bounds`; it ignores travel between groups and idle robots, so the true optimum lies "
        "somewhere between the bound and the best method: a gap is an upper limit on how far a method is from optimal."
    )
    lifts = {r["scale"]: r["cpsat_lift_mean"] for r in table if r["cpsat_lift_mean"] != ""}
    if lifts:
        where = ", ".join(f"{scale} {100 * lift:+.2f}%" for scale, lift in lifts.items())
        contribution = (
            "it adds nothing here: on average its proven bound is not above the closed form"
            if max(lifts.values()) < 5e-5
            else "where it rose above the closed form, the best bound is CP-SAT's"
        )
        note += f" CP-SAT's contribution, its mean lift over the closed-form bound: {where}; {contribution}."
    header = ["scale", "best lower bound", "CP-SAT", *(LABELS[m] for m in methods)]
    return markdown(header, cells) + f"\n\n{note}\n\nMade by: `{command}`\n"


# ------------------------------------------------------------------------------------------- sensitivity
def sensitivity_profiles(calibration: dict) -> dict[str, Profile]:
    """The calibration grid's best event-driven profile with robot release and its best coalition-release
    profile (those the grid holds: a quick calibration's small grid may lack them). The best event-driven point
    of all has coalition release, so asking for robot release keeps the two apart."""
    grid = sorted(calibration["grid"], key=lambda p: p["loss"])
    wanted = {
        "best event-driven robot-release grid point": lambda p: p["decision_interval"] == 0 and p["release"] == "robot",
        "best coalition-release grid point": lambda p: p["release"] == "coalition",
    }
    out = {}
    for name, chosen in wanted.items():
        point = next((p for p in grid if chosen(p["profile"])), None)
        if point is not None:
            out[f"{name} (loss {point['loss']:.2f})"] = Profile(**point["profile"])
    return out


def sensitivity_table(rows_by_profile: Mapping[str, Sequence[EpisodeRecord]]) -> list[dict]:
    """Per profile and scale: the classical schedulers ranked by mean, and the best one against MinInterfere."""
    out = []
    for profile, rows in rows_by_profile.items():
        for robots, groups in _scales(rows):
            sel = [r for r in rows if (r.robots, r.groups) == (robots, groups)]
            summary = {s.method: s.mean for s in summarize(sel)}
            ranking = sorted((m for m in summary if m in CLASSICAL), key=summary.get)
            best = ranking[0]
            margin = (
                (np.nan, np.nan)
                if best == "mininterfere"
                else relative_difference(sel, best, "mininterfere", summary["mininterfere"])
            )
            out.append(
                {
                    "profile": profile,
                    "scale": f"{robots}x{groups}",
                    "ranking": " < ".join(ranking),
                    "best": best,
                    "best_vs_mininterfere": margin[0],
                    "best_vs_mininterfere_ci95": margin[1],
                    **{f"{m}_mean": v for m, v in summary.items()},
                }
            )
    return out


def sensitivity_markdown(table: Sequence[dict], calibrated: Sequence[StrengthRow], command: str) -> str:
    cells = []
    for r in calibrated:
        ranking = sorted((m for m in r.means if m in CLASSICAL), key=r.means.get)
        rel, half = r.vs_mininterfere.get(ranking[0], (np.nan, np.nan))
        cells.append(["calibrated (default)", r.scale, " < ".join(ranking), f"{100 * rel:+.1f}% ± {100 * half:.1f}"])
    for r in table:
        margin = f"{100 * r['best_vs_mininterfere']:+.1f}% ± {100 * r['best_vs_mininterfere_ci95']:.1f}"
        cells.append([r["profile"], r["scale"], r["ranking"], margin])
    note = (
        "The classical schedulers under the semantics the calibration rejected (ours): the calibration grid's best "
        "event-driven and best coalition-release profiles, read from `calibration.json`, on the same test instances "
        "and noise seeds (the lookahead is left out for its cost). The policy is not retrained for them."
    )
    return markdown(["profile", "scale", "ranking (lowest mean first)", "best vs MinInterfere"], cells) + (
        f"\n\n{note}\n\nMade by: `{command}`\n"
    )
