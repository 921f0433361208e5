"""The verdict on each claim of the paper, computed from the result files.

Each claim has a stated criterion; the verdict says *reproduced* or *not
reproduced* with the measured numbers. Nothing here is typed by hand: it is all
read from ``table1.csv``, ``table2.csv``, ``figure4.csv`` and ``calibration.json``.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

from mrta.replication import paper
from mrta.replication.beyond import METHODS, OURS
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


def claim_c1(table1: list[dict]) -> Claim:
    lines, ok = [], bool(table1)
    for row in table1:
        if not row.get("policy_mean"):
            ok = False
            lines.append(f"{row['scale']}: no policy checkpoint")
            continue
        policy = float(row["policy_mean"])
        beaten = [m for m in paper.BASELINES if policy < float(row[f"{m}_mean"])]
        imp, half = float(row["improvement"]), float(row["improvement_ci95"])
        significant = imp - half > 0
        ok &= len(beaten) == len(paper.BASELINES) and significant
        lines.append(
            f"{row['scale']}: policy {policy:.0f} vs best baseline {row['best_baseline']} "
            f"{float(row[row['best_baseline'] + '_mean']):.0f}: {100 * imp:+.1f}% ± {100 * half:.1f} "
            f"(paper {100 * float(row['paper_improvement']):+.1f}%)"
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
    lines, won = [], 0
    for row in strength:
        if not row.get(column):
            lines.append(f"{row['scale']}: no {method} checkpoint")
            continue
        rel, half = float(row[column]), float(row[f"{column}_ci95"])
        won += rel + half < 0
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
    return Claim(key, statement, won == len(strength), evidence)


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
        best = min((m for m in OURS if row.get(f"{m}_mean")), key=lambda m: float(row[f"{m}_mean"]))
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


def seed_summary(rows: list[dict]) -> str:
    """Ours: the spread of each learned policy over its training seeds (``seeds_SCALE.csv``), and how many of
    its seeds beat the strongest classical scheduler."""
    parts = []
    for row in rows:
        if row["seed"] != "all":
            continue
        parts.append(
            f"{row['policy']} {float(row['mean']):.0f} ± {float(row['ci95']):.0f} (std {float(row['std']):.0f}; "
            f"{100 * float(row['vs_best']):+.1f}% vs {row['best_classical']}, {row['seeds_better']} of "
            f"{row['seeds']} seeds better)"
        )
    if not parts:
        return "fewer than two training seeds of any policy."
    scale = rows[0]["scale"]
    return f"at {scale}, the mean over training seeds with a 95% t-interval over seeds: " + "; ".join(parts) + "."


def gap_summary(gaps: list[dict]) -> str:
    """Ours: how far the best method and the policy are from the lower bound without noise, per scale."""
    parts = []
    for row in gaps:
        present = [m for m in METHODS if row.get(f"{m}_gap")]
        best = min(present, key=lambda m: float(row[f"{m}_gap"]))
        text = f"{row['scale']}: best {best} {100 * float(row[f'{best}_gap']):+.0f}%"
        for learned in ("policy", "extended"):
            if row.get(f"{learned}_gap") and learned != best:
                text += f", {learned} {100 * float(row[f'{learned}_gap']):+.0f}%"
        parts.append(text + f" (CP-SAT: {row['cpsat_statuses']})")
    return (
        "Noise-free gap to the best lower bound, `result / bound - 1` (an upper limit on the distance to optimal): "
        + "; ".join(parts)
        + "."
    )


def our_claims(results: Path) -> list[Claim]:
    """The claims of our own (not the paper's), where notebook 06's files exist."""
    if not (results / "strength.csv").exists():
        return []
    strength = read_table(results / "strength.csv")
    sweep = read_table(results / "figure4_strength.csv") if (results / "figure4_strength.csv").exists() else []
    return [claim_o1(strength, sweep), claim_o2(strength), claim_o3(strength, sweep)]


def claims(results: Path) -> list[Claim]:
    table1 = read_table(results / "table1.csv")
    return [
        claim_c1(table1),
        claim_c2(table1),
        claim_c3(read_table(results / "table2.csv")),
        claim_c4(read_table(results / "figure4.csv")),
    ]


def calibration_summary(results: Path) -> str:
    data = json.loads((results / "calibration.json").read_text())
    best = data["best"]
    profile = ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in best["profile"].items())
    cells = "; ".join(
        f"{m}: " + " / ".join(f"{100 * e:+.1f}%" for e in errors) for m, errors in best["relative_errors"].items()
    )
    return (
        f"Best fit (RMS log ratio {best['loss']:.4f} over the 12 baseline cells of Table I): {profile}. "
        f"Relative error per cell (5x5 / 10x10 / 15x15 / 20x20): {cells}."
    )


def training_summary(checkpoints: Path) -> str:
    """One line per shipped checkpoint, paper policy then extended: iterations, phases, training time."""
    lines = []
    for label, folder in (("paper policy", checkpoints), ("extended policy (ours)", checkpoints / "extended")):
        for m, n in paper.SCALES:
            log = folder / f"{m}x{n}.csv"
            if not log.exists():
                lines.append(f"- {label} {m}x{n}: no checkpoint")
                continue
            rows = read_table(log)
            hours = sum(float(r["time/seconds"]) for r in rows) / 3600
            phases = {p: sum(r.get("train/phase") == p for r in rows) for p in ("imitation", "reinforce", "ppo")}
            spent = ", ".join(f"{k} {v}" for k, v in phases.items() if v)
            validated = [float(r["validation/average_completion"]) for r in rows if r["validation/average_completion"]]
            config = folder / f"{m}x{n}.config.json"
            start = json.loads(config.read_text()).get("init_from", "") if config.exists() else ""
            lines.append(
                f"- {label} {m}x{n}: {len(rows)} iterations ({spent}; the paper: {paper.TRAINING_ITERATIONS} "
                f"REINFORCE), {hours:.2f} h on this machine's CPU"
                + (f" after starting from {start}" if start else "")
                + f", best greedy validation {min(validated):.0f}"
            )
    return "\n".join(lines)


def _verdict_lines(results: Path) -> list[str]:
    lines = []
    for claim in claims(results):
        status = "reproduced" if claim.reproduced else "not reproduced"
        lines += [f"- **{claim.key}, {status}.** {claim.statement} {claim.evidence}.", ""]
    ours = our_claims(results)
    if ours:
        lines += ["Claims of our own, not the paper's:", ""]
        for claim in ours:
            lines += [
                f"- **{claim.key} (ours), {'holds' if claim.reproduced else 'does not hold'}.** "
                f"{claim.statement} {claim.evidence}.",
                "",
            ]
        if (results / "gaps.csv").exists():
            lines += [f"- **Gap to the bound (ours).** {gap_summary(read_table(results / 'gaps.csv'))}", ""]
        if (results / SEEDS_FILE).exists():
            lines += [f"- **Training variance (ours).** {seed_summary(read_table(results / SEEDS_FILE))}", ""]
    return lines


SEEDS_FILE = "seeds_20x20.csv"
"""Notebook 07's training-seed table, summarized in the verdict."""


SECTIONS = (
    ("Table I", "table1.md", None),
    ("Table II", "table2.md", None),
    ("Figure 4", "figure4.md", "figure4.png"),
    ("Beyond the paper (ours): Table I with strong classical schedulers", "strength.md", None),
    ("Beyond the paper (ours): optimality gaps without noise", "gaps.md", "gaps.png"),
    (
        "Beyond the paper (ours): Figure 4's sizes with strong classical schedulers",
        "figure4_strength.md",
        "figure4_strength.png",
    ),
    ("Beyond the paper (ours): other semantics", "sensitivity.md", None),
    ("Beyond the paper (ours): ablation at 10x10", "ablation_10x10.md", "ablation_10x10.png"),
    ("Beyond the paper (ours): ablation at 20x20", "ablation_20x20.md", "ablation_20x20.png"),
    ("Beyond the paper (ours): three training seeds at 20x20", "seeds_20x20.md", None),
)
"""The result files shown in ``results/README.md``, in order, each with its figure."""


def markdown(results: Path, command: str, checkpoints: Path) -> str:
    lines = [
        "# Results: the verdict on the paper's claims",
        "",
        f"Generated by `{command}` from the files in this folder.",
        "",
        *_verdict_lines(results),
    ]
    lines += ["## Calibration", "", calibration_summary(results), ""]
    lines += ["## Training", "", training_summary(checkpoints), ""]
    for title, table, figure in SECTIONS:
        if (results / table).exists():
            lines += [f"## {title}", "", (results / table).read_text(), ""]
        if figure and (results / figure).exists():
            lines += [f"![{title}]({figure})", ""]
    return "\n".join(lines)


README_BEGIN = "<!-- results:begin -->"
README_END = "<!-- results:end -->"


def update_readme(readme: Path, block: str) -> None:
    """Replace the generated block of the project README (between the two markers) with ``block``."""
    text = readme.read_text()
    pattern = re.compile(re.escape(README_BEGIN) + ".*?" + re.escape(README_END), re.S)
    if not pattern.search(text):
        raise ValueError(f"{readme}: no {README_BEGIN} ... {README_END} block to update")
    from mrta.files import atomic_write_text

    atomic_write_text(readme, pattern.sub(lambda _: f"{README_BEGIN}\n{block}\n{README_END}", text))


def headline(results: Path, checkpoints: Path) -> str:
    """The README's first-screen summary: Table I, the strong classical schedulers, one line per claim."""
    parts = [(results / "table1.md").read_text(), ""]
    if (results / "strength.md").exists():
        parts += ["Beyond the paper (ours): the same episodes with classical schedulers aimed at the objective.", ""]
        parts += [(results / "strength.md").read_text(), ""]
    for claim in claims(results):
        why = "" if claim.reproduced else f" Measured: {claim.evidence}."
        parts.append(f"- {claim.key}: {'reproduced' if claim.reproduced else 'not reproduced'}. {claim.statement}{why}")
    for claim in our_claims(results):
        parts.append(
            f"- {claim.key} (ours): {'holds' if claim.reproduced else 'does not hold'}. {claim.statement} "
            f"Measured: {claim.evidence}."
        )
    if (results / "gaps.csv").exists():
        parts.append(f"- Gap to the bound (ours): {gap_summary(read_table(results / 'gaps.csv'))}")
    if (results / SEEDS_FILE).exists():
        parts.append(f"- Training variance (ours): {seed_summary(read_table(results / SEEDS_FILE))}")
    parts += [
        "",
        f"Simulator calibration: {calibration_summary(results)}",
        "",
        "Checkpoints:",
        training_summary(checkpoints),
        "",
        "Details, Table II, Figure 4, the optimality gaps, the other semantics, the ablation and the seeds: "
        "[results/README.md](results/README.md).",
    ]
    return "\n".join(parts)
