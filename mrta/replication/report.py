"""The report: ``results/README.md`` and the README's results block, rendered from the judged claims.

Both show the same claims in the same words (:meth:`~mrta.replication.claims.Claim.line`); the
results page adds every table and figure (:func:`mrta.replication.artifacts.sections`), the calibration and the training
of each shipped checkpoint (from the registry, :mod:`mrta.replication.runs`).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from mrta.replication import paper, runs
from mrta.replication.artifacts import VERDICT_NOTEBOOK, found, sections
from mrta.replication.artifacts import verdict_path as _read
from mrta.replication.checkpoints import checkpoint_path
from mrta.replication.claims import claims, our_claims
from mrta.replication.methods import DAGGER, EXTENDED, LEARNED, NAMES, POLICY, SEARCH, label, scale_name
from mrta.stats import markdown as table_markdown
from mrta.stats import read_episodes, read_table, relative_difference, summarize
from mrta.training.checkpoint import config_path, log_path, read_log


def seed_summary(rows: list[dict]) -> str:
    """Ours: the spread of each learned policy over its training seeds (``seeds_SCALE.csv``), and how many of
    its seeds beat the strongest classical scheduler."""
    parts = []
    for row in rows:
        if row["seed"] != "all":
            continue
        name = NAMES.get(row["policy"], row["policy"])
        parts.append(
            f"{name} {float(row['mean']):.0f} ± {float(row['ci95']):.0f} (std {float(row['std']):.0f}; "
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
        present = [k.removesuffix("_gap") for k, v in row.items() if k.endswith("_gap") and v]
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


def provenance(notebook: str, made_by: str, **parameters: object) -> str:
    """How a notebook's results were made, for their "Made by" line: ``made_by`` (the Makefile passes
    ``make reproduce ...``) or, when empty, a manual papermill run; with the parameters that shaped them."""
    given = ", ".join(f"{k}={v}" for k, v in parameters.items())
    if made_by:
        return (
            f"{made_by} (notebooks/{notebook}.ipynb, {given})" if given else f"{made_by} (notebooks/{notebook}.ipynb)"
        )
    return f"papermill notebooks/{notebook}.ipynb, run by hand with {given or 'its default parameters'}"


def calibration_summary(results: Path) -> str:
    data = json.loads(_read(results, "calibration.json").read_text())
    best = data["best"]
    profile = ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in best["profile"].items())
    cells = "; ".join(
        f"{m}: " + " / ".join(f"{100 * e:+.1f}%" for e in errors) for m, errors in best["relative_errors"].items()
    )
    return (
        f"Best fit (RMS log ratio {best['loss']:.4f} over the 12 baseline cells of Table I): {profile}. "
        f"Relative error per cell (5x5 / 10x10 / 15x15 / 20x20): {cells}."
    )


def _summarized() -> list[str]:
    """The runs :func:`training_summary` shows, each once, a run after the runs it continues."""
    names: list[str] = []
    for method in LEARNED:
        for scale in runs.SCALES:
            for r in runs.selected([runs.run_of(method, scale).name]):
                if r.name not in names:
                    names.append(r.name)
        if method == POLICY:
            names += [r.name for r in runs.RUNS.values() if r.group == "paper-budget"]
    return names


def training_summary(checkpoints: Path) -> str:
    """One line per checkpoint of each learned policy's shipped runs (:func:`~mrta.replication.runs.run_of`)
    and of the runs they continue, with the paper policy's at the paper's budget: iterations, phases, training
    time."""
    lines = []
    for name in _summarized():
        run, path = runs.run(name), checkpoint_path(name, checkpoints)
        kind = "paper policy at the paper's budget (ours)" if run.group == "paper-budget" else label(run.method)
        if not log_path(path).exists():
            lines.append(f"- {kind} {run.scale}: no checkpoint")
            continue
        log = read_log(path)
        hours = log["time/seconds"].sum() / 3600
        phases = log["train/phase"].value_counts()
        spent = ", ".join(f"{p} {phases[p]}" for p in ("imitation", "reinforce", "ppo") if p in phases)
        planned = run.config.iterations
        done = f"{len(log)} iterations" if len(log) >= planned else f"{len(log)} of {planned} iterations"
        config = config_path(path)
        start = json.loads(config.read_text()).get("init_from", "") if config.exists() else ""
        lines.append(
            f"- {kind} {run.scale}: {done} ({spent}; the paper: {paper.TRAINING_ITERATIONS} "
            f"REINFORCE), {hours:.2f} h on this machine's CPU"
            + (f" after starting from {start}" if start else "")
            + f", best greedy validation {log['validation/average_completion'].min():.0f}"
            + (" (without noise)" if run.config.model.noise_std == 0 else "")
        )
    return "\n".join(lines)


def notebook_times(results: Path) -> str:
    """How long each executed notebook in ``results`` took (papermill's own duration in its metadata), and their
    sum: the reproduction's time on the machine that made them."""
    times = {}
    for path in sorted(results.glob("[0-9][0-9]_*.ipynb")):
        if path.stem == VERDICT_NOTEBOOK:
            continue
        duration = json.loads(path.read_text()).get("metadata", {}).get("papermill", {}).get("duration")
        if duration is not None:
            times[path.stem] = float(duration)
    if not times:
        return "*No executed notebook here.*"
    cells = ", ".join(f"{name} {seconds:.0f} s" for name, seconds in times.items())
    return (f"{cells}; {sum(times.values()) / 60:.0f} min in all, {VERDICT_NOTEBOOK} not counted (papermill's "
            "durations, recorded in each executed notebook)")  # fmt: skip


def _claim_lines(results: Path) -> list[str]:
    """Every judged claim, the paper's then ours, and our summaries of the gaps and the training seeds."""
    lines = [c.line() for c in claims(results)]
    ours = our_claims(results)
    if ours:
        lines += ["", "Claims of our own, not the paper's:", "", *(c.line() for c in ours)]
        if _read(results, "gaps.csv").exists():
            lines.append(f"- **Gap to the bound (ours).** {gap_summary(read_table(_read(results, 'gaps.csv')))}")
        for seeds in found(results, "seeds_{scale}.csv"):  # one per scale notebook 06 ran its seeds at
            lines.append(f"- **Training variance (ours).** {seed_summary(read_table(seeds))}")
    return lines


def markdown(results: Path, command: str, checkpoints: Path) -> str:
    lines = [
        "# Results: the verdict on the paper's claims",
        "",
        f"Generated by `{command}` from the files in this folder.",
        "",
        CONVENTION,
        "",
        *_claim_lines(results),
        "",
    ]
    lines += ["## Calibration", "", calibration_summary(results), ""]
    lines += ["## The reproduction's time", "", notebook_times(results), ""]
    lines += ["## Training", "", training_summary(checkpoints), ""]
    for title, table, figure in sections(results):  # a missing file is said, never dropped
        lines += [f"## {title}", ""]
        lines += [
            (results / table).read_text() if (results / table).exists() else f"*Not made by this run: no {table}.*"
        ]
        if figure:
            lines += [
                "",
                f"![{title}]({figure})" if (results / figure).exists() else f"*Not made by this run: no {figure}.*",
            ]
        lines += [""]
    return "\n".join(lines)


CONVENTION = (
    "Every comparison below is a paired difference, `method - reference`, in % of the reference's mean: negative "
    'means the method is better (lower completion time). The paper\'s "improvement" of Ours over its best '
    "baseline is quoted in the same convention (its +5.1% at 5x5 is -5.1% here)."
)
"""The one sign convention, stated once on each page that shows comparisons."""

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


STRONGEST = ("mininterfere", "srpt", SEARCH, POLICY, EXTENDED, DAGGER)
"""The headline's methods: the paper's best baseline, ours (classical, the search) and the three learned policies."""
EPISODE_FILES = ("table1_episodes.csv", "strong_episodes.csv", "dagger_episodes_calibrated.csv")
"""Where their episodes are: the same test instances and noise seeds under the calibrated model."""


def strongest_markdown(results: Path) -> str:
    """Per scale of Table I, the strongest methods of each kind: mean ± 95% CI over the same test episodes under the
    calibrated noise, and each one's paired difference to SRPT, the strongest classical rule."""
    rows: dict = {}
    for name in EPISODE_FILES:
        if _read(results, name).exists():
            for r in read_episodes(_read(results, name)):
                if r.method in STRONGEST:
                    rows.setdefault((r.method, r.robots, r.groups, r.instance, r.seed), r)
    episodes = list(rows.values())
    cells = []
    for scale in paper.SCALES:
        here = [r for r in episodes if (r.robots, r.groups) == scale]
        summary = {s.method: s for s in summarize(here)}
        row = [scale_name(scale)]
        for m in STRONGEST:
            if m not in summary:
                row.append("-")
                continue
            text = f"{summary[m].mean:.0f} ± {summary[m].ci95:.0f}"
            if m != "srpt" and "srpt" in summary:
                rel, half = relative_difference(here, m, "srpt", summary["srpt"].mean)
                text += f" ({100 * rel:+.1f}% ± {100 * half:.1f})"
            row.append(text)
        cells.append(row)
    note = (
        "Mean average completion time over the 50 test episodes of each scale under the calibrated noise (the same "
        "instances and noise seeds as Table I), ± its 95% CI; in brackets the paired difference to SRPT in % of its "
        "mean (negative: better). MinInterfere is the paper's best baseline; the other columns are ours except "
        "Policy, the paper's network."
    )
    return table_markdown(["scale", *(label(m) for m in STRONGEST)], cells) + f"\n\n{note}\n"


def headline(results: Path, checkpoints: Path) -> str:
    """The README's first-screen summary: Table I beside the paper's, the strongest methods per scale, one line per
    claim."""
    parts = [CONVENTION, "", _read(results, "table1.md").read_text(), ""]
    parts += ["Beyond the paper (ours): the strongest methods of each kind on the same episodes.", ""]
    parts += [strongest_markdown(results), ""]
    parts += _claim_lines(results)
    parts += [
        "",
        "Every table, the calibration, each checkpoint's training and each notebook's time: "
        "[results/README.md](results/README.md).",
    ]
    return "\n".join(parts)
