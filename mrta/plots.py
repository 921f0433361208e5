"""Figures: the Gantt chart of an episode's schedule."""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # figures are written to files; no screen is assumed
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from mrta.io import atomic_write_bytes  # noqa: E402
from mrta.sim import SchedulePart  # noqa: E402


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


def save_figure(ax: Axes, path: str | os.PathLike) -> None:
    """Write the axes' figure atomically; the format follows the file's suffix."""
    fig = ax.figure
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format=Path(path).suffix.lstrip(".") or "png", dpi=120)
    plt.close(fig)
    atomic_write_bytes(path, buffer.getvalue())
