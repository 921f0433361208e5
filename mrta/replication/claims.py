"""The claims, judged once: each of the paper's (C1-C4) and each of ours (O1-O6), from the result files.

Each claim has a stated criterion; the judgement says *reproduced* (ours: *holds*) or not,
with the measured numbers. Nothing here is typed by hand: it is all read from the tables
in ``results/`` (``table1.csv``, ``table2.csv``, ``figure4.csv``, ``strength.csv``, ...).
:mod:`mrta.replication.report` renders them.
"""

from __future__ import annotations

from contextlib import suppress
from dataclasses import dataclass, replace
from pathlib import Path

from mrta.replication import paper, runs
from mrta.replication.artifacts import verdict_path as _read
from mrta.replication.methods import (
    CLAIRVOYANT,
    DAGGER,
    DEEP,
    LABELS,
    NAMES,
    SEARCH,
    STRONG_CLASSICAL,
    TEACHER,
    label,
)
from mrta.stats import compared, read_table

FLAT_TOLERANCE = 0.15
"""C2: a method is flat when its largest mean over the four scales is within 15% of its smallest."""
SCALE_STABLE_RATIO = 1.5
"""C3: decision time "changes little" when 20x20 takes at most 1.5 times as long as 5x5."""
SMALL_MULTIPLE = 10.0
"""C3: "a small multiple" of the heuristics' decision time means at most 10 times the slowest heuristic."""


@dataclass(frozen=True)
class Claim:
    key: str
    statement: str
    reproduced: bool
    evidence: str
    ours: bool = False
    """A claim of our own, not the paper's (worded "holds" rather than "reproduced")."""

    @property
    def status(self) -> str:
        if self.ours:
            return "holds" if self.reproduced else "does not hold"
        return "reproduced" if self.reproduced else "not reproduced"

    def line(self) -> str:
        """The claim as one markdown bullet: what results/README.md and the README both show."""
        return f"- **{self.key}{' (ours)' if self.ours else ''}, {self.status}.** {self.statement} {self.evidence}."


def claim_c1(table1: list[dict]) -> Claim:
    lines, ok = [], bool(table1)
    for row in table1:
        if not row.get("policy_mean"):
            ok = False
            lines.append(f"{row['scale']}: no policy checkpoint")
            continue
        policy = float(row["policy_mean"])
        beaten = [m for m in paper.BASELINES if policy < float(row[f"{m}_mean"])]
        diff, half = float(row["policy_vs_best"]), float(row["policy_vs_best_ci95"])
        significant = diff + half < 0
        ok &= len(beaten) == len(paper.BASELINES) and significant
        lines.append(
            f"{row['scale']}: policy {policy:.0f} vs best baseline {row['best_baseline']} "
            f"{float(row[row['best_baseline'] + '_mean']):.0f}: {100 * diff:+.1f}% ± {100 * half:.1f} "
            f"(paper {100 * float(row['paper_policy_vs_best']):+.1f}%)"
            + ("" if significant else ", CI includes zero or worse")
        )
    return Claim("C1", "The learned policy beats all three baselines at every scale (Table I).", ok, "; ".join(lines))


def claim_c2(table1: list[dict]) -> Claim:
    means = {m: [float(r[f"{m}_mean"]) for r in table1] for m in paper.BASELINES}
    increasing = {m: all(b > a for a, b in zip(v, v[1:], strict=False)) for m, v in means.items()}
    spread = {m: max(v) / min(v) - 1 for m, v in means.items()}
    ok = increasing["random"] and increasing["gch"] and spread["mininterfere"] <= FLAT_TOLERANCE
    evidence = "; ".join(
        f"{m}: {' -> '.join(f'{x:.0f}' for x in v)} ({'rising' if increasing[m] else 'not monotone'}, "
        f"spread {100 * spread[m]:.0f}%)"
        for m, v in means.items()
    )
    return Claim(
        "C2",
        "Random and GCH degrade as the scale grows while MinInterfere stays flat "
        f"(criterion: Random and GCH rise at every step; MinInterfere within {100 * FLAT_TOLERANCE:.0f}%).",
        ok,
        evidence,
    )


def claim_c3(table2: list[dict]) -> Claim:
    ms = {(r["method"], r["scale"]): float(r["mean_decision_ms"]) for r in table2}
    scales = [f"{m}x{n}" for m, n in paper.SCALES]
    if not all(("policy", s) in ms for s in scales):
        return Claim(
            "C3",
            "The policy's decision time changes little with scale and is a small multiple of the heuristics'.",
            False,
            "no policy timing at every scale",
        )
    policy = [ms[("policy", s)] for s in scales]
    growth = policy[-1] / policy[0]
    slowest = max(ms[(m, "20x20")] for m in paper.BASELINES)
    multiple = policy[-1] / slowest
    stable, small = growth <= SCALE_STABLE_RATIO, multiple <= SMALL_MULTIPLE
    evidence = (
        f"policy {' / '.join(f'{x:.2f}' for x in policy)} ms at 5x5..20x20 (20x20 / 5x5 = {growth:.2f}; "
        f"paper 5.9 / 5.0 = 1.18): {'stable' if stable else 'not stable'}; at 20x20 it is {multiple:.0f}x the "
        f"slowest heuristic ({slowest:.3f} ms; paper 5.9 / 1.9 = 3.1x): "
        f"{'a small multiple' if small else 'not a small multiple, because the heuristics here take microseconds'}"
    )
    return Claim(
        "C3",
        "The policy's decision time changes little with scale (criterion: 20x20 within "
        f"{SCALE_STABLE_RATIO}x of 5x5) and is a small multiple (at most {SMALL_MULTIPLE:.0f}x) of the "
        "heuristics' (Table II).",
        stable and small,
        evidence,
    )


def claim_c4(figure4: list[dict]) -> Claim:
    if not figure4 or "policy_minus_best" not in figure4[0]:
        return Claim(
            "C4",
            "The 20x20 policy stays better than the best baseline from 25 to 80 groups (Figure 4).",
            False,
            "no policy results",
        )
    lost = [r for r in figure4 if float(r["policy_minus_best"]) + float(r["policy_minus_best_ci95"]) >= 0]
    worst = max(figure4, key=lambda r: float(r["policy_minus_best"]) / float(r[f"{r['best_baseline']}_mean"]))
    rel = float(worst["policy_minus_best"]) / float(worst[f"{worst['best_baseline']}_mean"])
    evidence = (
        f"better with a 95% CI excluding zero at {len(figure4) - len(lost)} of {len(figure4)} sizes"
        + (f"; not at {', '.join(r['groups'] for r in lost)} groups" if lost else "")
        + f"; weakest point {worst['groups']} groups: {100 * rel:+.1f}% vs {worst['best_baseline']}"
    )
    return Claim(
        "C4",
        "The 20x20 policy stays better than the best baseline from 25 to 80 groups (Figure 4; "
        "criterion: paired 95% CI below zero at every size).",
        not lost,
        evidence,
    )


STRONG_MARGIN = 0.20
"""O2: the strongest classical scheduler is "at least 20% better" than MinInterfere when its paired 95% CI lies
beyond -20%."""


def _learned_beats_classical(key: str, method: str, who: str, strength: list[dict], sweep: list[dict]) -> Claim:
    """A learned policy beats the strongest classical scheduler (paired 95% CI below zero) at Table I's scales,
    with its record on Figure 4's sizes as evidence."""
    statement = (
        f"{who} beats the strongest classical scheduler at every Table I scale (criterion: paired 95% CI of "
        f"{method} - best classical below zero)."
    )
    column = f"{method}_vs_best"
    if not any(row.get(column) for row in strength):
        return Claim(key, statement, False, f"no {method} results")
    lines, won, missed = [], 0, []
    for row in strength:
        if not row.get(column):
            lines.append(f"{row['scale']}: no {method} checkpoint")
            missed.append(row["scale"])
            continue
        rel, half = float(row[column]), float(row[f"{column}_ci95"])
        won += rel + half < 0
        missed += [] if rel + half < 0 else [row["scale"]]
        word = compared(rel, half)
        lines.append(f"{row['scale']}: {100 * rel:+.1f}% ± {100 * half:.1f} vs {row['best_classical']} ({word})")
    evidence = "; ".join(lines)
    if sweep and sweep[0].get(column):
        better = [r for r in sweep if r[column] and float(r[column]) + float(r[f"{column}_ci95"]) < 0]
        worse = [r for r in sweep if r[column] and float(r[column]) - float(r[f"{column}_ci95"]) > 0]
        evidence += (
            f"; at 20 robots and {sweep[0]['scale'].split('x')[1]}..{sweep[-1]['scale'].split('x')[1]} groups: "
            f"better at {len(better)}, worse at {len(worse)} of {len(sweep)} sizes"
        )
    return Claim(key, statement, won == len(strength), evidence + _missed(missed, "the 95% CI reaches zero or above"))


def _missed(scales: list[str], why: str = "") -> str:
    """The evidence's last words where a claim fails: the scales where it does, so that a reader does not take the
    "(better)" of most entries for a pass."""
    if not scales:
        return ""
    return f". Not met at {', '.join(scales)}" + (f": {why}" if why else "")


def claim_o1(strength: list[dict], sweep: list[dict]) -> Claim:
    """Ours: the paper's policy beats the strongest classical scheduler."""
    return _learned_beats_classical("O1", "policy", "The learned policy (the paper's network)", strength, sweep)


def claim_o3(strength: list[dict], sweep: list[dict]) -> Claim:
    """Ours: the extended policy beats the strongest classical scheduler."""
    return _learned_beats_classical("O3", "extended", "The extended policy (ours)", strength, sweep)


def claim_o2(strength: list[dict]) -> Claim:
    """Ours: the strongest classical scheduler is at least 20% better than MinInterfere at every scale."""
    lines, ok = [], bool(strength)
    for row in strength:
        best = min((m for m in STRONG_CLASSICAL if row.get(f"{m}_mean")), key=lambda m: float(row[f"{m}_mean"]))
        rel, half = float(row[f"{best}_vs_mininterfere"]), float(row[f"{best}_vs_mininterfere_ci95"])
        ok &= rel + half <= -STRONG_MARGIN
        lines.append(f"{row['scale']}: {best} {100 * rel:+.1f}% ± {100 * half:.1f}")
    return Claim(
        "O2",
        f"Our strongest classical scheduler is at least {100 * STRONG_MARGIN:.0f}% better than MinInterfere at every "
        f"scale (criterion: the whole paired 95% CI at or beyond -{100 * STRONG_MARGIN:.0f}%).",
        ok,
        "; ".join(lines),
    )


DAGGER_MARGIN = 0.03
"""O4: the margin over ``srpt`` the DAgger policy aims at from 10x10 up (the issue of the learned scheduler)."""


def claim_o4(dagger_rows: list[dict]) -> Claim:
    """Ours: the DAgger policy (after PPO) beats ``srpt`` under the calibrated noise at 5x5, and by at least
    :data:`DAGGER_MARGIN` at the larger scales (``dagger.csv``, notebook 09)."""
    statement = (
        f"The DAgger policy (ours) beats SRPT under the calibrated noise at 5x5 and by at least "
        f"{100 * DAGGER_MARGIN:.0f}% at 10x10, 15x15 and 20x20 (criterion: paired 95% CI below zero at every scale, "
        f"and from 10x10 up a mean difference at or beyond -{100 * DAGGER_MARGIN:.0f}%)."
    )
    rows = [r for r in dagger_rows if r["setting"] == "calibrated noise" and r["method"] == DAGGER and r.get("vs_srpt")]
    if not rows:
        return Claim("O4", statement, False, "no DAgger results")
    lines, present = [], {r["scale"] for r in rows}
    missed = [f"{s} (no result)" for s in ("5x5", "10x10", "15x15", "20x20") if s not in present]
    for row in rows:
        rel, half = float(row["vs_srpt"]), float(row["vs_srpt_ci95"])
        below, margin = rel + half < 0, row["scale"] == "5x5" or rel <= -DAGGER_MARGIN
        if not below or not margin:
            why = "the 95% CI reaches zero" if not below else f"short of -{100 * DAGGER_MARGIN:.0f}%"
            missed.append(f"{row['scale']} ({why})")
        lines.append(f"{row['scale']}: {100 * rel:+.1f}% ± {100 * half:.1f} ({compared(rel, half)})")
    return Claim("O4", statement, not missed, "; ".join(lines) + _missed(missed))


SEARCH_MARGIN = 0.015
"""O5: how close to the rollout search a learned policy must come without noise (the issue of the learned scheduler)."""
SEARCH_TIME_RATIO = 0.1
"""O5: the most of the search's decision time it may take."""
NOT_LEARNED = ("srpt", SEARCH, TEACHER, DEEP, CLAIRVOYANT)
"""The rows of ``dagger.csv`` that are not learned policies."""


def claim_o5(dagger_rows: list[dict]) -> Claim:
    """Ours: without noise, at every scale where the rollout search ran, a learned policy comes within
    :data:`SEARCH_MARGIN` of it in at most :data:`SEARCH_TIME_RATIO` of its decision time (``dagger.csv``). The
    evidence names, per scale, the learned row closest to the search and how many rows it was chosen from: chosen on
    the test set, so a narrow pass deserves a second look."""
    statement = (
        f"Without noise, a learned policy (ours) is within {100 * SEARCH_MARGIN:.1f}% of the rollout search at every "
        f"scale where the search runs, in at most a tenth of its decision time (criterion: mean paired difference at "
        f"or below +{100 * SEARCH_MARGIN:.1f}% and decision-time ratio at or below {SEARCH_TIME_RATIO})."
    )
    rows = [r for r in dagger_rows if r["setting"] == "no noise" and r["method"] not in NOT_LEARNED
            and r.get("vs_rollout")]  # fmt: skip
    if not rows:
        return Claim("O5", statement, False, "no learned policy beside the search")
    lines, ok, missed = [], True, []
    for scale in dict.fromkeys(r["scale"] for r in rows):
        here = [r for r in rows if r["scale"] == scale]
        best = min(here, key=lambda r: float(r["vs_rollout"]))
        rel, half, ratio = (float(best[k]) for k in ("vs_rollout", "vs_rollout_ci95", "time_vs_rollout"))
        ok &= rel <= SEARCH_MARGIN and ratio <= SEARCH_TIME_RATIO
        why = [w for w, bad in (("too far", rel > SEARCH_MARGIN), ("too slow", ratio > SEARCH_TIME_RATIO)) if bad]
        missed += [f"{scale} ({' and '.join(why)})"] if why else []
        name = label(best["method"])
        if best["method"] not in LABELS:  # a stage's label ("that continued ...") reads only after the row above it
            with suppress(KeyError):
                name = f"the run `{runs.run_of(best['method'], scale).name}` (ours)"
        lines.append(f"{scale}: {name} {100 * rel:+.1f}% ± {100 * half:.1f}, time ratio {ratio:.3f} "
                     f"(the closest of {len(here)} learned rows)")  # fmt: skip
    return Claim("O5", statement, ok, "; ".join(lines) + _missed(missed))


DEEP_MARGIN = 0.04
"""O6: the margin over ``srpt`` without noise that the search given the compiled core's budget aims at."""
DEEP_SCALES = ("5x5", "10x10")


def claim_o6(dagger_rows: list[dict]) -> Claim:
    """Ours: without noise, the deep search is at least :data:`DEEP_MARGIN` better than ``srpt`` at 5x5 and 10x10
    (``dagger.csv``, notebook 09)."""
    statement = (
        f"Without noise, the rollout search two decisions deep (ours) is at least {100 * DEEP_MARGIN:.0f}% better than "
        f"SRPT at 5x5 and 10x10 (criterion: mean paired difference at or beyond -{100 * DEEP_MARGIN:.0f}% and its "
        "95% CI below zero at both scales)."
    )
    rows = {r["scale"]: r for r in dagger_rows if r["setting"] == "no noise" and r["method"] == DEEP
            and r.get("vs_srpt")}  # fmt: skip
    if not set(DEEP_SCALES) <= set(rows):
        return Claim("O6", statement, False, f"the deep search ran at {', '.join(rows) or 'no scale'} only")
    lines, missed = [], []
    for scale in DEEP_SCALES:
        rel, half = float(rows[scale]["vs_srpt"]), float(rows[scale]["vs_srpt_ci95"])
        missed += [] if rel <= -DEEP_MARGIN and rel + half < 0 else [scale]
        lines.append(f"{scale}: {100 * rel:+.1f}% ± {100 * half:.1f}, {float(rows[scale]['decision_ms']):.3g} ms per "
                     "decision")  # fmt: skip
    return Claim("O6", statement, not missed, "; ".join(lines) + _missed(missed))


PROVEN_SHARE = 0.90
"""O7: the share of the 3x3 benchmark's instances the exact search must prove optimal."""
BOUND_GAP = 0.05
"""O7: the most the best known schedules may lie above the best bound on average at 5x5."""


def claim_o7(optimality: list[dict], colgen: list[dict] = ()) -> Claim:
    """Ours: the exact benchmark (``optimality.csv``, :mod:`mrta.exact`) proves at least :data:`PROVEN_SHARE` of
    the 3x3 instances optimal, and at 5x5 its best schedules are within :data:`BOUND_GAP` of its best bounds on
    average. The evidence gives every scale's share proven and gap, and the learned policies' distance to the best
    known schedule. Where the search has not solved 5x5, the column-generation file's (``colgen.csv``) best
    incumbent and bound stand for it: its gap is then the best known schedule's to that bound."""
    statement = (
        f"Without noise, the exact benchmark (ours) proves at least {100 * PROVEN_SHARE:.0f}% of the 3x3 instances "
        f"optimal, and at 5x5 the best schedules known are on average within {100 * BOUND_GAP:.0f}% of the best "
        "bound (criterion: the share proven, and the mean of `(best - bound) / best`)."
    )
    rows = {r["scale"]: r for r in optimality}
    bounded: dict[str, dict] = {}  # per scale the search has not solved, the tightest column-generation row
    for r in colgen:
        tighter = r["scale"] not in bounded or float(r["gap"]) < float(bounded[r["scale"]]["gap"])
        if r["scale"] not in rows and tighter:
            bounded[r["scale"]] = r
    if "3x3" not in rows or ("5x5" not in rows and "5x5" not in bounded):
        return Claim("O7", statement, False, f"the benchmark has {', '.join(rows) or 'no scale'} only")
    gap_5x5 = float(rows["5x5"]["bound_gap"]) if "5x5" in rows else float(bounded["5x5"]["gap"])
    missed = [f"3x3 (the share proven below {100 * PROVEN_SHARE:.0f}%)"] * (
        float(rows["3x3"]["optimal_share"]) < PROVEN_SHARE
    )
    missed += [f"5x5 (the gap above {100 * BOUND_GAP:.0f}%)"] * (gap_5x5 > BOUND_GAP)
    lines = []
    for scale, r in rows.items():
        learned = ", ".join(f"{NAMES[m]} {100 * float(r[f'{m}_gap']):+.1f}%" for m in NAMES if r.get(f"{m}_gap"))
        search = f"rollout search {100 * float(r['rollout_gap']):+.1f}%" if r.get("rollout_gap") else ""
        distances = ", ".join(filter(None, [search, learned]))
        lines.append(f"{scale}: {r['optimal']} of {r['instances']} proven, gap to the bound "
                     f"{100 * float(r['bound_gap']):.1f}%; to the best known: {distances}")  # fmt: skip
    for scale, r in bounded.items():
        lines.append(f"{scale} (not solved by the search): the best incumbent {100 * float(r['gap']):.1f}% above the "
                     "column-generation bound")  # fmt: skip
    return Claim("O7", statement, not missed, "; ".join(lines) + _missed(missed))


def our_claims(results: Path) -> list[Claim]:
    """The claims of our own (not the paper's), where notebook 05's files exist."""
    if not _read(results, "strength.csv").exists():
        return []
    strength = read_table(_read(results, "strength.csv"))
    sweep = (
        read_table(_read(results, "figure4_strength.csv")) if _read(results, "figure4_strength.csv").exists() else []
    )
    found = [claim_o1(strength, sweep), claim_o2(strength), claim_o3(strength, sweep)]
    if _read(results, "dagger.csv").exists():
        dagger_rows = read_table(_read(results, "dagger.csv"))
        found += [claim_o4(dagger_rows), claim_o5(dagger_rows), claim_o6(dagger_rows)]
    if _read(results, "optimality.csv").exists():
        colgen = read_table(_read(results, "colgen.csv")) if _read(results, "colgen.csv").exists() else []
        found.append(claim_o7(read_table(_read(results, "optimality.csv")), colgen))
    return [replace(c, ours=True) for c in found]


def claims(results: Path) -> list[Claim]:
    table1 = read_table(_read(results, "table1.csv"))
    return [
        claim_c1(table1),
        claim_c2(table1),
        claim_c3(read_table(_read(results, "table2.csv"))),
        claim_c4(read_table(_read(results, "figure4.csv"))),
    ]
