"""Figures of the project: Gantt charts, calibration, training curves, Figure 4, gaps to the bounds.

Nothing here picks a backend: notebooks draw inline, and the command line selects
Agg itself before it writes a chart (:func:`mrta.cli._run`). Every method has one
colour in every figure (:data:`METHOD_COLOURS`). :func:`save_figure` writes a
figure in each of :data:`FIGURE_FORMATS` (PNG for reading, SVG for papers).
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from mrta.files import atomic_write_bytes
from mrta.sim import SchedulePart

FIGURE_FORMATS = ("png", "svg")
"""What :func:`save_figure` writes for a path without a suffix."""

METHOD_COLOURS = {
    "random": "C0",
    "gch": "C1",
    "mininterfere": "C2",
    "policy": "C3",
    "srpt": "C4",
    "cpath": "C5",
    "lookahead": "C6",
    "extended": "C8",
}
"""One colour per method in every figure."""


def method_colour(method: str) -> str:
    return METHOD_COLOURS.get(method, "C7")


def gantt(schedule: Sequence[SchedulePart], num_robots: int, ax: Axes | None = None, title: str = "") -> Axes:
    """Robots as rows; each part a bar coloured by task group, travel drawn hatched and pale."""
    if ax is None:
        _, ax = plt.subplots(figsize=(10, 0.35 * num_robots + 1.5))
    cmap = plt.get_cmap("tab20")
    groups = sorted({p.group for p in schedule})
    for p in schedule:
        colour = cmap(p.group % 20)
        if p.work_start > p.transfer_start:
            ax.barh(
                p.robot,
                p.work_start - p.transfer_start,
                left=p.transfer_start,
                height=0.8,
                color=colour,
                alpha=0.3,
                hatch="//",
                edgecolor="grey",
                linewidth=0.3,
            )
        ax.barh(
            p.robot, p.end - p.work_start, left=p.work_start, height=0.8, color=colour, edgecolor="black", linewidth=0.3
        )
    ax.set_yticks(range(num_robots))
    ax.set_yticklabels([f"robot {r}" for r in range(num_robots)])
    ax.invert_yaxis()
    ax.set_xlabel("time")
    if title:
        ax.set_title(title)
    if len(groups) <= 20:
        handles = [Patch(color=cmap(g % 20), label=f"group {g}") for g in groups]
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize="small")
    return ax


def save_figure(
    figure: Axes | Figure, path: str | os.PathLike, close: bool = False, replace: bool = True
) -> list[Path]:
    """Write a figure (or the figure of axes) atomically and return the files written.

    A path with a suffix gets that one format; a path without one gets a file per
    :data:`FIGURE_FORMATS`. The figure stays open (a notebook then shows it) unless ``close``. ``replace=False``:
    never over an existing file."""
    fig = figure.figure if isinstance(figure, Axes) else figure
    fig.tight_layout()
    path = Path(path)
    targets = [path] if path.suffix else [path.with_suffix(f".{f}") for f in FIGURE_FORMATS]
    for target in targets:
        buffer = io.BytesIO()
        fig.savefig(buffer, format=target.suffix.lstrip("."), dpi=120)
        atomic_write_bytes(target, buffer.getvalue(), replace)
    if close:
        plt.close(fig)
    return targets


def calibration_fit(
    means: dict[str, list[float]], reported: dict[str, tuple[float, ...]], scales: Sequence[str], ax: Axes | None = None
) -> Axes:
    """Simulated (bars) against reported (markers) baseline means per scale."""
    if ax is None:
        _, ax = plt.subplots(figsize=(8, 4))
    width = 0.8 / len(means)
    for i, (method, values) in enumerate(means.items()):
        x = [j + (i - (len(means) - 1) / 2) * width for j in range(len(scales))]
        ax.bar(x, values, width=width, alpha=0.6, label=f"{method} (simulated)", color=f"C{i}")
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


def training_curves(logs: dict[str, list[dict]], references: dict[str, dict[str, float]] | None = None, axes=None):
    """Per scale: training episodes' average completion (smoothed) and greedy validation, with baselines."""
    if axes is None:
        _, axes = plt.subplots(1, len(logs), figsize=(4 * len(logs), 3.5), squeeze=False)
        axes = axes[0]
    for ax, (scale, rows) in zip(axes, logs.items(), strict=True):
        it = np.array([int(r["iteration"]) for r in rows])
        train = np.array([float(r["train/average_completion"]) for r in rows])
        window = max(1, len(train) // 20)
        smooth = np.convolve(train, np.ones(window) / window, mode="valid")
        ax.plot(it[window - 1 :], smooth, label="training episodes (moving mean)", alpha=0.7)
        val = [
            (int(r["iteration"]), float(r["validation/average_completion"]))
            for r in rows
            if r["validation/average_completion"] not in ("", None)
        ]
        if val:
            ax.plot(*zip(*val, strict=True), "o-", label="greedy, validation set")
        imitation = [int(r["iteration"]) for r in rows if r.get("train/phase") == "imitation"]
        if imitation:
            ax.axvspan(0, max(imitation), color="grey", alpha=0.15, label="imitation warm start")
        for k, (method, value) in enumerate((references or {}).get(scale, {}).items()):
            ax.axhline(value, ls="--", color=f"C{k + 2}", label=f"{method}, validation set")
        ax.set_title(scale)
        ax.set_xlabel("iteration")
    axes[0].set_ylabel("average group completion time")
    axes[0].legend(fontsize="x-small")
    return axes


def figure4(summary: Sequence[dict], methods: Sequence[str], labels: dict[str, str], ax: Axes | None = None) -> Axes:
    """Mean average completion time against the number of groups, with 95% CI bands."""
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
    ax.set_ylabel("average group completion time")
    ax.legend()
    return ax


def gap_figure(table: Sequence[dict], methods: Sequence[str], labels: dict[str, str], ax: Axes | None = None) -> Axes:
    """Each method's noise-free average completion relative to the lower bound, per scale (mean, 95% CI)."""
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4.5))
    scales = [row["scale"] for row in table]
    present = [m for m in methods if any(f"{m}_gap" in row for row in table)]
    width = 0.8 / max(1, len(present))
    for i, method in enumerate(present):
        x = [j + (i - (len(present) - 1) / 2) * width for j, row in enumerate(table) if f"{method}_gap" in row]
        ratio = [1 + row[f"{method}_gap"] for row in table if f"{method}_gap" in row]
        half = [row[f"{method}_gap_ci95"] for row in table if f"{method}_gap" in row]
        ax.bar(x, ratio, width=width, yerr=half, color=method_colour(method), label=labels.get(method, method))
    ax.axhline(1.0, color="k", lw=1, label="lower bound")
    ax.set_xticks(range(len(scales)))
    ax.set_xticklabels(scales)
    ax.set_ylabel("noise-free average completion / lower bound")
    ax.set_ylim(bottom=0.9)
    ax.legend(fontsize="small", ncol=2)
    return ax


def ablation_figure(rows: Sequence[dict], ax: Axes | None = None) -> Axes:
    """Each ablation variant's paired difference to the strongest classical scheduler (95% CI), top to bottom."""
    present = [r for r in rows if "vs_best_classical" in r]
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 0.45 * len(present) + 1.2))
    y = np.arange(len(present))
    rel = np.array([100 * r["vs_best_classical"] for r in present])
    half = np.array([100 * r["vs_best_classical_ci95"] for r in present])
    colours = [method_colour("extended" if r["variant"] == "extended" else "policy") for r in present]
    ax.barh(y, rel, xerr=half, color=colours, alpha=0.8)
    ax.axvline(0.0, color="k", lw=1)
    ax.set_yticks(y)
    ax.set_yticklabels([r["change"] for r in present], fontsize="small")
    ax.invert_yaxis()
    best = present[0]["best_classical"] if present else "best classical"
    ax.set_xlabel(f"% difference to {best} (paired, 95% CI); below 0 is better")
    return ax
