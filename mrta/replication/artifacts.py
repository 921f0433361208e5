"""The manifest of the result files: each file once, with the notebook that writes it, the files each notebook reads,
and the results page's sections.

Notebooks publish through :func:`path` (which refuses a file the manifest does not give to that notebook) and read
through :func:`read_path` (which refuses a file the manifest does not list among its reads); the verdict and the
results page read the same names. The Makefile's order of the notebooks comes from here too
(:func:`makefile_rules`, written to ``notebooks/dependencies.mk``; a test keeps the two equal), so any notebook target
first builds the notebooks whose files it reads.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

from mrta.files import atomic_write_text

FIGURE = ("png", "svg")
VERDICT_NOTEBOOK = "11_verdict"
"""The notebook that judges the claims and renders the results pages, last."""


def repository_root(start: str | os.PathLike | None = None) -> Path:
    """The checkout the notebooks belong to: the first folder at or above ``start`` (default: the working
    directory) that holds ``pyproject.toml`` and ``notebooks/``, else the one above the imported package."""
    here = Path(start if start is not None else os.getcwd()).resolve()
    for folder in (here, *here.parents, Path(__file__).resolve().parents[2]):
        if (folder / "pyproject.toml").is_file() and (folder / "notebooks").is_dir():
            return folder
    raise FileNotFoundError(f"{here}: no mrta checkout here or above (a folder with pyproject.toml and notebooks/)")


def use_repository_root() -> Path:
    """Work from the repository's root, so that a notebook's relative paths (``results``, ``.quick``, the
    checkpoints) name the repository's files whichever folder Jupyter started it in (``notebooks/``, as ``make
    lab`` and ``jupyter nbconvert --execute`` do, or the root, as ``make reproduce`` does)."""
    root = repository_root()
    os.chdir(root)
    return root


def _matches(pattern: str, name: str) -> bool:
    """Whether file ``name`` is one of ``pattern``'s (its ``{scale}`` and ``{setting}`` fields filled in)."""
    regex = re.escape(pattern).replace(r"\{scale\}", r"\d+x\d+").replace(r"\{setting\}", r"[a-z_]+")
    return re.fullmatch(regex, name) is not None


@dataclass(frozen=True)
class Artifact:
    """One result file (or one per value of its ``{scale}`` or ``{setting}`` field), and who writes it."""

    name: str
    """Its name in the results folder, with ``{scale}``/``{setting}`` fields where there is one file per value."""
    notebook: str
    """The notebook that writes it (``make`` for one no notebook writes: :data:`BY_TARGETS`)."""
    what: str
    section: str | None = None
    """For a table: its section's title on the results page."""
    figure: str | None = None
    """For a table: the figure shown beside it there."""

    def matches(self, name: str) -> bool:
        return _matches(self.name, name)


def _figure(stem: str, notebook: str, what: str) -> list[Artifact]:
    return [Artifact(f"{stem}.{suffix}", notebook, what) for suffix in FIGURE]


def _table(
    stem: str, notebook: str, what: str, section: str | None = None, figure: str | None = None, draws: bool = True
) -> list[Artifact]:
    """A table as CSV (its numbers) and Markdown (as shown), and its figure if any (drawn with it unless ``draws``
    is false: a figure of its own entry)."""
    made = [Artifact(f"{stem}.csv", notebook, what), Artifact(f"{stem}.md", notebook, what, section, figure)]
    return made + (_figure(figure.removesuffix(".png"), notebook, what) if figure and draws else [])  # fmt: skip


OURS = "Beyond the paper (ours): "
ARTIFACTS: tuple[Artifact, ...] = (
    Artifact("calibration.json", "00_calibration", "the execution model fitted to the paper's baseline columns"),
    *_figure("calibration_fit", "00_calibration", "the fitted baselines beside the paper's"),
    *_figure("calibration_landscape", "00_calibration", "the fit's loss over pairs of parameters"),
    *_figure("training_curves", "01_training", "the paper policy's training curves"),
    *_figure("training_curves_extended", "01_training", "the extended policy's training curves"),
    *_figure("paper_budget_curves", "01_training", "the paper policy's curves to the paper's 12000 iterations"),
    Artifact("paper_budget_episodes.csv", "01_training", "the paper-budget checkpoints' test episodes"),
    Artifact("runs.md", "01_training", "every registry run: status, iterations, best validation, note"),
    Artifact("table1_episodes.csv", "02_table1", "Table I's episodes"),
    *_table("table1", "02_table1", "Table I beside the paper's", "Table I"),
    *_table("table2", "03_table2", "Table II: decision times", "Table II"),
    Artifact("figure4_episodes.csv", "04_figure4", "Figure 4's episodes"),
    *_table("figure4", "04_figure4", "Figure 4: the 20x20 policy on 25..80 groups", "Figure 4", "figure4.png"),
    Artifact("strong_episodes.csv", "05_baselines", "the strong classical schedulers' episodes on Table I's sets"),
    *_table("strength", "05_baselines", "Table I with the strong classical schedulers",
            OURS + "Table I with strong classical schedulers"),
    Artifact("noise_free_episodes.csv", "05_baselines", "every method's episodes without noise"),
    Artifact("bounds.csv", "05_baselines", "the lower bounds of the test instances"),
    *_table("gaps", "05_baselines", "each method's gap to the lower bound without noise",
            OURS + "optimality gaps without noise", "gaps.png"),
    Artifact("figure4_strong_episodes.csv", "05_baselines", "the strong schedulers' episodes on Figure 4's sweep"),
    *_table("figure4_strength", "05_baselines", "Figure 4's sweep with the strong schedulers",
            OURS + "Figure 4's sizes with strong classical schedulers", "figure4_strength.png"),
    *_table("sensitivity", "05_baselines", "the classical schedulers under other semantics",
            OURS + "other semantics"),
    *_table("ablation_{scale}", "06_ablation", "one change at a time from the paper policy to ours",
            OURS + "ablation at {scale}", "ablation_{scale}.png"),
    *_table("seeds_{scale}", "06_ablation", "three training seeds of each learned policy",
            OURS + "three training seeds at {scale}"),
    *_table("paper_budget", "01_training", "500 iterations against the paper's 12000",
            OURS + "the paper policy at the paper's 12000 iterations", "paper_budget_curves.png", draws=False),
    *_table("coalition_sizes", "06_ablation", "robots per task, and the paper policy's robot head",
            OURS + "robots per task, and the paper policy's robot head"),
    Artifact("client_episodes.csv", "07_client", "MaskablePPO's episodes"),
    *_table("client", "07_client", "the Gymnasium env's reference client",
            OURS + "the Gymnasium env's reference client, MaskablePPO"),
    *_table("generalization", "08_generalization", "the learned policies in settings they were not trained on",
            OURS + "the learned policies in settings they were not trained on"),
    Artifact("dagger_episodes_{setting}.csv", "09_dagger", "the DAgger runs' and the search's episodes"),
    *_table("dagger", "09_dagger", "the DAgger policies against the search",
            OURS + "DAgger, a learned policy taught by the search", "dagger_curves.png", draws=False),
    *_figure("dagger_curves", "09_dagger", "the DAgger runs' training curves"),
    Artifact("dagger_figure4_episodes.csv", "09_dagger", "the DAgger policy's episodes on Figure 4's sweep"),
    *_table("dagger_figure4", "09_dagger", "the DAgger policy along Figure 4's sweep",
            OURS + "the DAgger policy along Figure 4's sweep", "dagger_figure4.png"),
    Artifact("search_samples_episodes.csv", "make", "the Monte Carlo search by samples and candidates"),
    *_table("search_samples", "09_dagger", "the search by samples and candidates under noise",
            OURS + "the rollout search by samples and candidates under noise", "search_samples.png"),
    *_table("dagger_regret", "09_dagger", "how closely the learned policies follow the search",
            OURS + "how closely the learned policies follow the search"),
    Artifact("exact/{scale}.json", "make", "the exact benchmark: best schedules and proven bounds, noise-free"),
    Artifact("exact/hindsight_{scale}.json", "make", "the hindsight benchmark: episodes searched knowing their draws"),
    Artifact("exact/penalized_{scale}.json", "make", "the hindsight episodes, each action charged for its luck"),
    Artifact("exact/colgen_{scale}.json", "make", "the column-generation bound of the test instances, noise-free"),
    Artifact("exact/colgen_exact_{scale}.json", "make", "the column-generation bound with exact group pricing"),
    Artifact("exact/sweep.json", "make", "the exact search and its bounds checked against brute force"),
    Artifact("optimality_episodes.csv", "10_optimality", "every method's episodes on the exact benchmark"),
    *_table("optimality", "10_optimality", "every method's gap to the best known schedule without noise",
            OURS + "how far from optimal without noise", "optimality.png"),
    Artifact("hindsight_episodes.csv", "10_optimality", "every method's episodes on the hindsight benchmark"),
    *_table("hindsight", "10_optimality", "every method against the hindsight bound under noise",
            OURS + "the hindsight bound under noise"),
    *_table("penalized", "10_optimality", "the plain and the penalized hindsight bounds below the best legal method",
            OURS + "the penalized hindsight bound under noise"),
    *_table("colgen", "10_optimality", "the column-generation bound against the best schedules known",
            OURS + "the column-generation bound"),
    Artifact("searched_noise_free_episodes.csv", "make", "the searches over the learned policies, noise-free"),
    Artifact("searched_noisy_episodes.csv", "make", "the searches over the learned policies under noise"),
    Artifact("self_improvement_episodes.csv", "12_self_improvement", "the self-improved policies' noise-free episodes"),
    *_table("self_improvement", "12_self_improvement", "the learned policies and the searches over them, noise-free",
            OURS + "a learned scheduler near the optimum, without noise", "self_improvement.png"),
    Artifact("self_improvement_noisy_episodes.csv", "12_self_improvement", "the self-improved policies under noise"),
    *_table("self_improvement_noisy", "12_self_improvement", "the self-improved policies against srpt under noise",
            OURS + "a learned scheduler near the optimum, under noise"),
    *_table("self_improvement_losses", "12_self_improvement", "where the greedy policies lose against the optimum",
            OURS + "where the learned policies lose against the optimum, decision by decision"),
    *_table("self_improvement_seeds", "12_self_improvement", "the self-labeling recipe's three training seeds",
            OURS + "the spread of self-labeling's training seeds"),
    *_table("self_improvement_training", "12_self_improvement", "the self-improvement runs' cost",
            OURS + "what self-improvement cost"),
    Artifact("README.md", "11_verdict", "the verdict per claim and every table"),
)  # fmt: skip
"""Every result file, in the order of the results page."""

BY_TARGETS = {
    "search_samples_episodes.csv": "make search-samples",
    "searched_noise_free_episodes.csv": "make searched-policies",
    "searched_noisy_episodes.csv": "make searched-policies",
    "exact/{scale}.json": "make exact",
    "exact/hindsight_{scale}.json": "make exact",
    "exact/penalized_{scale}.json": "make exact",
    "exact/colgen_{scale}.json": "make exact",
    "exact/colgen_exact_{scale}.json": "make exact",
    "exact/sweep.json": "make exact",
}
"""The files no notebook writes, with the target that does (``make reproduce`` reads them)."""

VERDICT_READS = ("calibration.json", "table1.csv", "table2.csv", "figure4.csv", "strength.csv", "figure4_strength.csv",
                 "gaps.csv", "dagger.csv", "seeds_{scale}.csv", "table1_episodes.csv", "strong_episodes.csv",
                 "dagger_episodes_{setting}.csv", "optimality.csv", "colgen.csv")  # fmt: skip
"""The files the verdict's claims and summaries read (:mod:`.claims`, :mod:`.report`)."""
READS: dict[str, tuple[str, ...]] = {
    "05_baselines": ("table1_episodes.csv", "figure4_episodes.csv", "calibration.json"),
    "07_client": ("table1_episodes.csv", "strong_episodes.csv"),
    "08_generalization": ("calibration.json",),
    "09_dagger": ("noise_free_episodes.csv", "strong_episodes.csv", "figure4_strong_episodes.csv",
                  "search_samples_episodes.csv"),
    "10_optimality": ("exact/{scale}.json", "exact/hindsight_{scale}.json", "exact/penalized_{scale}.json",
                      "exact/colgen_{scale}.json", "exact/colgen_exact_{scale}.json",
                      "exact/sweep.json"),
    "12_self_improvement": ("exact/{scale}.json", "exact/colgen_{scale}.json", "strong_episodes.csv",
                            "searched_noise_free_episodes.csv", "searched_noisy_episodes.csv"),
    "11_verdict": (*VERDICT_READS, *(a.name for a in ARTIFACTS if a.section),
                   *(a.figure for a in ARTIFACTS if a.figure)),
}  # fmt: skip
"""The files each notebook reads, beside the checkpoints (a notebook not listed reads none)."""


TRAINS: dict[str, tuple[str, ...]] = {"01_training": ("paper", "extended"), "06_ablation": ("ablation", "seeds")}
"""The registry's groups a notebook trains with ``retrain=True`` (``make reproduce RETRAIN=1``); the others come
from their own targets (``make train-dagger``, ``make train-paper-budget``)."""
CHECKPOINTS_READ: dict[str, tuple[str, ...]] = {
    "02_table1": ("paper", "paper-budget"),
    "03_table2": ("paper",),
    "04_figure4": ("paper",),
    "05_baselines": ("paper", "extended"),
    "06_ablation": ("paper", "extended", "ablation", "seeds", "paper-budget", "dagger"),
    "08_generalization": ("paper", "extended", "dagger"),
    "09_dagger": ("extended", "dagger"),
    "11_verdict": ("paper", "paper-budget", "extended", "dagger"),
    "12_self_improvement": ("dagger", "slim"),
}
"""The groups whose checkpoints each notebook reads: it comes after the notebook that trains them (:data:`TRAINS`)."""


class ManifestError(KeyError):
    def __str__(self) -> str:
        return str(self.args[0])


def artifact(name: str) -> Artifact:
    """The manifest's entry for result file ``name``; a :class:`ManifestError` if it has none."""
    for a in ARTIFACTS:
        if a.name == name or a.matches(name):
            return a
    raise ManifestError(f"{name}: not a result file of the manifest (mrta/replication/artifacts.py)")


def path(out_dir: str | os.PathLike, notebook: str, name: str) -> Path:
    """Where ``notebook`` writes result file ``name`` under ``out_dir``; refused unless the manifest gives the file
    to that notebook."""
    writer = artifact(name).notebook
    if writer != notebook:
        raise ManifestError(f"{name}: written by {writer}, not {notebook} (mrta/replication/artifacts.py)")
    return Path(out_dir) / name


def read_path(out_dir: str | os.PathLike, notebook: str, name: str) -> Path:
    """Where ``notebook`` reads result file ``name`` under ``out_dir``; refused unless the manifest lists the file
    among its reads."""
    artifact(name)
    if not any(_matches(r, name) for r in READS.get(notebook, ())):
        raise ManifestError(f"{name}: not among {notebook}'s reads (mrta/replication/artifacts.py)")
    return Path(out_dir) / name


def verdict_path(results: str | os.PathLike, name: str) -> Path:
    """Where the verdict (:mod:`.claims`, :mod:`.report`) reads result file ``name`` (:func:`read_path`)."""
    return read_path(results, VERDICT_NOTEBOOK, name)


def publish(out_dir: str | os.PathLike, notebook: str, name: str, text: str) -> Path:
    """Write result file ``name`` of ``notebook`` atomically (:func:`path`)."""
    target = path(out_dir, notebook, name)
    target.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(target, text)
    return target


@dataclass(frozen=True)
class NotebookFiles:
    """One notebook's result files under ``out_dir``: ``files(name)`` where it writes ``name``, :meth:`read` where
    it reads one, :meth:`write` a text, :meth:`figure` a figure's stem (:func:`mrta.plots.save_figure`)."""

    out_dir: str | os.PathLike
    notebook: str

    def __call__(self, name: str) -> Path:
        return path(self.out_dir, self.notebook, name)

    def read(self, name: str) -> Path:
        return read_path(self.out_dir, self.notebook, name)

    def write(self, name: str, text: str) -> Path:
        return publish(self.out_dir, self.notebook, name, text)

    def figure(self, stem: str) -> Path:
        for suffix in FIGURE:
            self(f"{stem}.{suffix}")
        return Path(self.out_dir) / stem


def found(results: Path, name: str) -> list[Path]:
    """The files of entry ``name`` in ``results`` (one per value of its field, if it has one), by name."""
    entry = artifact(name)
    if "{" not in entry.name:
        return [results / name] if (results / name).exists() else []
    return sorted(p for p in results.iterdir() if entry.matches(p.name))


def writers(notebook: str) -> list[str]:
    """The notebooks whose files ``notebook`` reads, or that train the checkpoints it reads, in order."""
    out = {artifact(r).notebook for r in READS.get(notebook, ())}
    groups = set(CHECKPOINTS_READ.get(notebook, ()))
    out |= {trainer for trainer, trained in TRAINS.items() if groups & set(trained)}
    return sorted(out - {"make", notebook})


def makefile_rules() -> str:
    """The Makefile's prerequisites between the executed notebooks (``notebooks/dependencies.mk``)."""
    lines = [
        "# Made by `python -m mrta.replication dependencies` from mrta/replication/artifacts.py: do not edit.",
        "# Each executed notebook after those whose files it reads or that train the checkpoints it reads.",
    ]
    notebooks = sorted({a.notebook for a in ARTIFACTS} - {"make"})
    for nb in notebooks:
        needed = writers(nb)
        if needed:
            lines.append(f"$(OUT)/{nb}.ipynb: " + " ".join(f"$(OUT)/{w}.ipynb" for w in needed))
    return "\n".join(lines) + "\n"


def sections(results: Path) -> list[tuple[str, str, str | None]]:
    """The results page's sections present or expected: (title, table, figure), one per file of a ``{scale}``
    entry found in ``results`` (an entry with none found keeps its one section, for the page to say it is missing)."""
    out = []
    for entry in ARTIFACTS:
        if entry.section is None:
            continue
        files = found(results, entry.name) if "{" in entry.name else []
        if not files:
            out.append((entry.section, entry.name, entry.figure))
        for f in files:
            scale = re.search(r"\d+x\d+", f.name).group(0)
            figure = entry.figure.format(scale=scale) if entry.figure else None
            out.append((entry.section.format(scale=scale), f.name, figure))
    return out
