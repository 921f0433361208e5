"""The library's figures: the Gantt chart of a schedule, and :func:`save_figure`.

The replication's figures (calibration, training curves, Figure 4, gaps, the ablation) are in
:mod:`mrta.replication.figures`. Nothing here picks a backend: notebooks draw inline, and the
command line selects Agg itself before it writes a chart (``mrta run --gantt``). :func:`save_figure`
writes a figure in each of :data:`FIGURE_FORMATS` (PNG for reading, SVG for papers).
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from mrta.files import atomic_write_bytes
from mrta.sim import SchedulePart

FIGURE_FORMATS = ("png", "svg")
"""What :func:`save_figure` writes for a path without a suffix."""


def group_colour(group: int):
    """A task group's colour in the Gantt chart: the ten strong hues of ``tab20`` first, then their pale twins,
    so that neighbouring groups never get the near-identical pair ``tab20`` puts side by side."""
    cmap = plt.get_cmap("tab20")
    return cmap((2 * group) % 20 + (group // 10) % 2)


def gantt(schedule: Sequence[SchedulePart], num_robots: int, ax: Axes | None = None, title: str = "") -> Axes:
    """Robots as rows; each part a bar coloured by task group, travel drawn hatched and pale; time in the model's
    time units; a legend of the groups and of travel."""
    if ax is None:
        _, ax = plt.subplots(figsize=(10, 0.35 * num_robots + 1.5))
    groups = sorted({p.group for p in schedule})
    travel = {"alpha": 0.3, "hatch": "//", "edgecolor": "grey", "linewidth": 0.3}
    for p in schedule:
        colour = group_colour(p.group)
        if p.work_start > p.transfer_start:
            ax.barh(p.robot, p.work_start - p.transfer_start, left=p.transfer_start, height=0.8, color=colour,
                    **travel)  # fmt: skip
        ax.barh(
            p.robot, p.end - p.work_start, left=p.work_start, height=0.8, color=colour, edgecolor="black", linewidth=0.3
        )
    ax.set_yticks(range(num_robots))
    ax.set_yticklabels([f"robot {r}" for r in range(num_robots)])
    ax.invert_yaxis()
    ax.set_xlabel("time (time units)")
    if title:
        ax.set_title(title)
    handles = [Patch(color=group_colour(g), label=f"group {g}") for g in groups[:20]]
    if len(groups) > 20:
        handles.append(Patch(color="white", label=f"... {len(groups) - 20} more groups"))
    handles.append(Patch(facecolor="lightgrey", label="travel (hatched)", **travel))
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
        fig.savefig(buffer, format=target.suffix.lstrip("."), dpi=120, bbox_inches="tight")  # titles and labels whole
        atomic_write_bytes(target, buffer.getvalue(), replace)
    if close:
        plt.close(fig)
    return targets
