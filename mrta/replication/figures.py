"""The replication's figures: calibration, training curves, Figure 4, the gaps to the bounds, the ablation.

Every method keeps its one colour (:func:`mrta.replication.methods.colour`); :func:`mrta.plots.save_figure` writes them.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from mrta.replication.methods import COLOURS, DAGGER, POLICY
from mrta.replication.methods import colour as method_colour
from mrta.stats import paired_difference


def calibration_fit(
    means: dict[str, list[float]], reported: dict[str, tuple[float, ...]], scales: Sequence[str], ax: Axes | None = None
) -> Axes:
    """Simulated (bars) against reported (markers) baseline means per scale."""
    if ax is None:
        _, ax = plt.subplots(figsize=(8, 4))
    width = 0.8 / len(means)
    for i, (method, values) in enumerate(means.items()):
        x = [j + (i - (len(means) - 1) / 2) * width for j in range(len(scales))]
        ax.bar(x, values, width=width, alpha=0.6, label=f"{method} (simulated)", color=method_colour(method))
        ax.plot(x, reported[method], "k_", markersize=18, markeredgewidth=2)
    ax.plot([], [], "k_", markersize=12, markeredgewidth=2, label="paper (Table I)")
    ax.set_xticks(range(len(scales)))
    ax.set_xticklabels(scales)
    ax.set_ylabel("average group completion time")
    ax.legend(fontsize="small")
    return ax


def loss_landscape(points, x: str, y: str, ax: Axes | None = None) -> Axes:
    """Best loss over every other parameter, on the grid of two parameters."""
    xs = sorted({getattr(p.profile, x) for p in points})
    ys = sorted({getattr(p.profile, y) for p in points})
    grid = np.full((len(ys), len(xs)), np.nan)
    for p in points:
        i, j = ys.index(getattr(p.profile, y)), xs.index(getattr(p.profile, x))
        grid[i, j] = np.nanmin([grid[i, j], p.loss])
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 4))
    image = ax.imshow(grid, origin="lower", cmap="viridis_r", aspect="auto")
    ax.set_xticks(range(len(xs)))
    ax.set_xticklabels([f"{v:g}" for v in xs])
    ax.set_yticks(range(len(ys)))
    ax.set_yticklabels([f"{v:g}" for v in ys])
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    for i in range(len(ys)):
        for j in range(len(xs)):
            ax.text(j, i, f"{grid[i, j]:.2f}", ha="center", va="center", fontsize=7, color="white")
    ax.figure.colorbar(image, ax=ax, label="RMS log error (best over other parameters)")
    return ax


def panels(count: int, columns: int, width: float, height: float) -> list[Axes]:
    """``count`` panels of ``width`` x ``height`` inches, ``columns`` a row (a figure stays readable at a page's
    width however many there are); the last row's spare cells removed."""
    columns = max(1, min(columns, count))
    rows = -(-count // columns)
    fig, grid = plt.subplots(rows, columns, figsize=(width * columns, height * rows), squeeze=False)
    axes = list(grid.flat)
    for spare in axes[count:]:
        fig.delaxes(spare)
    return axes[:count]


def loss_landscapes(points, pairs: Sequence[tuple[str, str]], columns: int = 2) -> list[Axes]:
    """:func:`loss_landscape` of each pair of parameters, ``columns`` a row."""
    axes = panels(len(pairs), columns, 5.5, 4)
    for ax, (x, y) in zip(axes, pairs, strict=True):
        loss_landscape(points, x, y, ax=ax)
    return axes


def training_curves(
    logs: dict,
    references: dict[str, dict[str, float]] | None = None,
    axes=None,
    columns: int = 4,
    titles: dict[str, str] | None = None,
) -> list[Axes]:
    """Per run (``name: read_log(checkpoint)``), a panel titled ``titles[name]`` (default: the name): training
    episodes' average completion (smoothed) and greedy validation, with the reference methods' validation means in
    their colours; ``columns`` panels a row, so that many runs stay readable at a page's width, and one legend for
    all of them below the panels, where it covers no curve."""
    if axes is None:
        axes = panels(len(logs), columns, 4, 3.5)
    for ax, (scale, log) in zip(axes, logs.items(), strict=True):
        it = log["iteration"].to_numpy()
        train = log["train/average_completion"].to_numpy(dtype=float)
        window = max(1, len(train) // 20)
        smooth = np.convolve(train, np.ones(window) / window, mode="valid")
        ax.plot(it[window - 1 :], smooth, label="training episodes (moving mean)", alpha=0.7)
        validated = log.dropna(subset=["validation/average_completion"])
        if len(validated):
            ax.plot(validated["iteration"], validated["validation/average_completion"], "o-", color="k",
                    label="greedy, validation set")  # fmt: skip
        imitation = log.loc[log["train/phase"] == "imitation", "iteration"]
        if len(imitation):
            ax.axvspan(0, imitation.max(), color="grey", alpha=0.15, label="imitation (cloning or DAgger)")
        for method, value in (references or {}).get(scale, {}).items():
            ax.axhline(value, ls="--", color=method_colour(method), label=f"{method}, validation set")
        # wrapped to the panel's width: a long title in the last column would widen the whole figure
        ax.set_title(textwrap.fill((titles or {}).get(scale, scale), 44), fontsize="medium")
        ax.set_xlabel("iteration")
    for ax in axes[::columns]:
        ax.set_ylabel("average group completion time\n(time units)")
    shown: dict[str, object] = {}
    for ax in axes:
        for handle, text in zip(*ax.get_legend_handles_labels(), strict=True):
            shown.setdefault(text, handle)
    figure = axes[0].figure
    figure.tight_layout()
    figure.legend(list(shown.values()), list(shown), loc="upper center", bbox_to_anchor=(0.5, 0.0),
                  ncol=min(3, len(shown)), fontsize="small", frameon=False)  # fmt: skip
    return axes


def budget_curves(logs: dict, references: dict[str, dict[str, float]] | None = None, blown_up: float = 1e3):
    """Per scale (a column), from a long run's log: the greedy validation with the references' validation means,
    the gradient norm before clipping (log scale; overflowed updates at the top), and both heads' normalized
    entropy (2 is uniform)."""
    fig, axes = plt.subplots(3, len(logs), figsize=(4.5 * len(logs), 8), sharex="col", squeeze=False)
    for column, (scale, log) in enumerate(logs.items()):
        top, middle, bottom = axes[:, column]
        validated = log.dropna(subset=["validation/average_completion"])
        top.plot(validated["iteration"], validated["validation/average_completion"], color="k", lw=0.8,
                 label="greedy, validation set")  # fmt: skip
        for method, value in (references or {}).get(scale, {}).items():
            top.axhline(value, ls="--", color=method_colour(method), label=f"{method}, validation set")
        top.set_title(scale)
        grad = log["train/grad_norm"].to_numpy(dtype=float)
        finite = np.isfinite(grad)
        ceiling = np.nanmax(grad[finite]) * 10 if finite.any() else 1.0
        middle.semilogy(log["iteration"][finite], grad[finite], ",", color="C0", alpha=0.5)
        if not finite.all():
            middle.semilogy(log["iteration"][~finite], np.full((~finite).sum(), ceiling), "|", color="C3",
                            label="overflowed (update skipped)")  # fmt: skip
            middle.legend(fontsize="x-small")
        middle.axhline(blown_up, ls=":", color="grey")
        bottom.plot(log["iteration"], log["train/entropy"].rolling(50, min_periods=1).mean(), color="C2")
        bottom.set_ylim(0, 2)
        bottom.set_xlabel("iteration")
    axes[0, 0].set_ylabel("average group completion time")
    axes[1, 0].set_ylabel("gradient norm before clipping")
    axes[2, 0].set_ylabel("entropy (moving mean; 2: uniform)")
    axes[0, 0].legend(fontsize="x-small")
    return fig


PAPER_FIGURE4 = (
    "The paper gives no values for Figure 4, only its claim: the 20x20 policy stays ahead of the best "
    "baseline at every size (reported.json); every curve here is ours."
)
"""What the paper says of Figure 4, written under the reproduced figure."""


def figure4(summary: Sequence[dict], methods: Sequence[str], labels: dict[str, str], ax: Axes | None = None,
            paper_note: str = "") -> Axes:  # fmt: skip
    """Mean average completion time against the number of groups, with 95% CI bands; ``paper_note`` under it (the
    paper's own figure: :data:`PAPER_FIGURE4`)."""
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4.5))
    groups = np.array([row["groups"] for row in summary])
    for method in methods:
        if f"{method}_mean" not in summary[0]:
            continue
        mean = np.array([row[f"{method}_mean"] for row in summary])
        half = np.array([row[f"{method}_ci95"] for row in summary])
        ax.plot(groups, mean, "o-", color=method_colour(method), label=labels.get(method, method))
        ax.fill_between(groups, mean - half, mean + half, color=method_colour(method), alpha=0.2)
    ax.set_xlabel("task groups (20 robots)")
    ax.set_ylabel("average group completion time (time units)")
    ax.legend()
    if paper_note:
        ax.annotate(paper_note, (0.0, -0.16), xycoords="axes fraction", fontsize="x-small", va="top", wrap=True)
    return ax


def gap_figure(
    table: Sequence[dict],
    methods: Sequence[str],
    labels: dict[str, str],
    ax: Axes | None = None,
    reference: str = "lower bound",
    clip_factor: float = 1.6,
) -> Axes:
    """Each method's noise-free distance above ``reference`` (the lower bound, or the best known schedule) in %,
    per scale (mean, 95% CI), on a linear axis scaled to the methods within ``clip_factor`` times the median
    method's largest gap: a weak method's far taller bar (Random's thousands of %) is clipped at the top and its
    value written on it, so that the few % between the strong methods stay readable."""
    if ax is None:
        _, ax = plt.subplots(figsize=(8, 4.5))
    scales = [row["scale"] for row in table]
    present = [m for m in methods if any(f"{m}_gap" in row for row in table)]
    width = 0.8 / max(1, len(present))
    largest = {m: max(100 * (row[f"{m}_gap"] + row[f"{m}_gap_ci95"]) for row in table if f"{m}_gap" in row)
               for m in present}  # fmt: skip
    top = clip_factor * float(np.median(list(largest.values()))) if largest else 1.0
    top = max(top, 1.0)
    for i, method in enumerate(present):
        here = [(j, row) for j, row in enumerate(table) if f"{method}_gap" in row]
        x = np.array([j + (i - (len(present) - 1) / 2) * width for j, _ in here])
        gap = np.array([100 * row[f"{method}_gap"] for _, row in here])
        half = np.array([100 * row[f"{method}_gap_ci95"] for _, row in here])
        shown = np.minimum(gap, top)
        ax.bar(x, shown, width=width, yerr=np.where(gap > top, 0.0, half), color=method_colour(method),
               label=labels.get(method, method))  # fmt: skip
        for xi, g in zip(x[gap > top], gap[gap > top], strict=True):
            ax.text(xi, top, f"{g:.0f}%", rotation=90, ha="center", va="top", fontsize="x-small", color="white")
    ax.set_ylim(0.0, top * 1.02)
    ax.set_xticks(range(len(scales)))
    ax.set_xticklabels(scales)
    ax.set_xlabel("scale (robots x task groups)")
    ax.set_ylabel(f"above the {reference}, noise-free (%; bars past the top clipped, value written)")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize="small", ncol=2, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return ax


def versus_figure(
    rows: Sequence, methods: Sequence[str], reference: str, labels: dict[str, str], ax: Axes | None = None
) -> Axes:
    """Each method's paired difference to ``reference`` (% of its mean, 95% CI band) against the number of groups:
    what the absolute curves, lying on top of each other, cannot show."""
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4.5))
    groups = sorted({r.groups for r in rows})
    for method in methods:
        points = []
        for g in groups:
            sel = [r for r in rows if r.groups == g]
            base = [r.average_completion for r in sel if r.method == reference]
            if base and any(r.method == method for r in sel):
                diff, half = paired_difference(sel, method, reference)
                points.append((g, 100 * diff / np.mean(base), 100 * half / np.mean(base)))
        if points:
            g, rel, half = map(np.array, zip(*points, strict=True))
            ax.plot(g, rel, "o-", color=method_colour(method), label=labels.get(method, method))
            ax.fill_between(g, rel - half, rel + half, color=method_colour(method), alpha=0.2)
    ax.axhline(0.0, color=method_colour(reference), lw=1.5, label=f"{labels.get(reference, reference)} (reference)")
    ax.set_xlabel("task groups (20 robots)")
    ax.set_ylabel(f"paired difference to {labels.get(reference, reference)} (%; below 0: better)")
    ax.legend(fontsize="small")
    return ax


def _ablation_colour(variant: str) -> str:
    """The method whose colour an ablation row takes: the extended policy's, the DAgger policy's, else the paper's."""
    if variant == "extended":
        return "extended"
    return DAGGER if variant.startswith("dagger") else POLICY


def ablation_figure(rows: Sequence[dict], ax: Axes | None = None) -> Axes:
    """Each ablation variant's paired difference to the strongest classical scheduler (95% CI), top to bottom."""
    present = [r for r in rows if "vs_best_classical" in r]
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 0.45 * len(present) + 1.2))
    y = np.arange(len(present))
    rel = np.array([100 * r["vs_best_classical"] for r in present])
    half = np.array([100 * r["vs_best_classical_ci95"] for r in present])
    colours = [method_colour(_ablation_colour(r["variant"])) for r in present]
    ax.barh(y, rel, xerr=half, color=colours, alpha=0.8)
    ax.axvline(0.0, color="k", lw=1)
    ax.set_yticks(y)
    ax.set_yticklabels([r["change"] for r in present], fontsize="small")
    ax.invert_yaxis()
    best = present[0]["best_classical"] if present else "best classical"
    ax.set_xlabel(f"% difference to {best} (paired, 95% CI); below 0 is better")
    return ax


def gap_bars(table: Sequence[dict], labels: dict[str, str], value: str, axis_label: str, columns: int = 2
             ) -> list[Axes]:  # fmt: skip
    """One panel per scale of a long table (rows of ``scale``, ``method``, ``value`` and ``value_ci95``, fractions):
    each method a horizontal bar in %, its 95% CI as the error bar, the methods in the table's order from the top,
    labelled in full (``labels``, wrapped so that the bars keep most of the panel) so that no legend is needed, and
    each value written beside its bar (a bar near zero stays readable)."""
    scales = list(dict.fromkeys(r["scale"] for r in table))
    axes = panels(len(scales), min(columns, len(scales)), 7, 0.6 * max(4, max(
        sum(r["scale"] == s for r in table) for s in scales)))  # fmt: skip
    for ax, scale in zip(axes, scales, strict=True):
        rows = [r for r in table if r["scale"] == scale][::-1]
        y = np.arange(len(rows))
        colours = [method_colour(r["method"]) if r["method"] in COLOURS else f"C{len(rows) - i}"
                   for i, r in enumerate(rows)]  # fmt: skip
        ax.barh(y, [100 * r[value] for r in rows], xerr=[100 * r[f"{value}_ci95"] for r in rows], color=colours,
                alpha=0.85)  # fmt: skip
        for i, r in enumerate(rows):
            ax.annotate(f"{100 * r[value]:+.1f}%", (max(0.0, 100 * (r[value] + r[f"{value}_ci95"])), i),
                        xytext=(3, 0), textcoords="offset points", va="center", fontsize="x-small")  # fmt: skip
        ax.set_yticks(y)
        ax.set_yticklabels([textwrap.fill(labels.get(r["method"], r["method"]), 34) for r in rows], fontsize="x-small")
        ax.margins(x=0.15)
        ax.axvline(0.0, color="k", lw=1)
        ax.set_title(scale)
        ax.set_xlabel(axis_label)
        ax.grid(axis="x", alpha=0.3)
    axes[0].figure.tight_layout()
    return axes
