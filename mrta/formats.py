"""The field's project-scheduling files as instances: PSPLIB, Patterson, MPLIB and the other formats ``psplib`` reads.

The files are parsed by the ``psplib`` package (the parser of PyJobShop's authors); this module maps what it reads
onto the model of task groups and homogeneous robots:

* each **project** becomes a task group (a single-project file, PSPLIB's or Patterson's, becomes one group);
* each **activity** becomes a task whose **workload** is its duration (its first mode's) times
  ``workload_per_period`` (default 1000: PSPLIB's durations of 1 to 10 periods become the paper's workloads of 1000
  to 10000);
* the **precedence relations** become the group's edges. Activities of zero duration (PSPLIB's and Patterson's
  dummy source and sink, or any other) are dropped, each predecessor of a dropped activity linked to each of its
  successors, so that no precedence between the kept activities is lost;
* **robots**: the files have none, the caller gives their number.

What the model drops, for it has no place for it: the **resources** (capacities and demands: the robots are
homogeneous and a coalition of any size may serve any task, its time set by the execution model), every **mode**
but the first (multi-mode files), the projects' **release dates** (every group is released at time 0), and the
**time lags** of RCPSP/max (an edge with a lag is kept as a plain precedence). A relation between activities of
two projects has no place either and is refused.
"""

from __future__ import annotations

import os
from pathlib import Path

from mrta.instance import Instance, InstanceError, TaskGroup

FORMATS: dict[str, tuple[str, ...]] = {
    "psplib": (".sm", ".mm", ".bas"),
    "patterson": (".rcp", ".dat"),
    "mplib": (".rcmp",),
    "rcpsp_max": (".sch",),
    "rcpsp_ps": (),
    "aslib": (),
    "mslib": (".msrcp",),
}
"""Each format ``psplib`` reads, with the file endings that name it when no format is given."""
WORKLOAD_PER_PERIOD = 1000.0
"""A task's workload per period of its activity's duration, by default."""


def format_of(path: str | os.PathLike) -> str:
    """The format a file's ending names (:data:`FORMATS`); an :class:`InstanceError` naming the file if none."""
    suffix = Path(path).suffix.lower()
    for name, endings in FORMATS.items():
        if suffix in endings:
            return name
    known = ", ".join(f"{e} ({name})" for name, endings in FORMATS.items() for e in endings)
    raise InstanceError(f"{path}: no format is known by the ending {suffix or '(none)'!r}; name one ({known})")


def read_project_file(
    path: str | os.PathLike,
    robots: int,
    instance_format: str | None = None,
    workload_per_period: float = WORKLOAD_PER_PERIOD,
) -> Instance:
    """The instance of a project-scheduling file with ``robots`` robots (see the module's mapping).

    ``instance_format``: one of :data:`FORMATS`, else the one the file's ending names. A file that cannot be read or
    parsed, or whose projects make no valid instance, is an :class:`InstanceError` naming the file."""
    import psplib

    name = instance_format or format_of(path)
    if name not in FORMATS:
        raise InstanceError(f"{path}: unknown format {name!r} (formats: {', '.join(FORMATS)})")
    if not 0 < workload_per_period < float("inf"):
        raise InstanceError(f"workload per period: must be positive and finite, got {workload_per_period!r}")
    try:
        project = psplib.parse(path, instance_format=name)
    except OSError as exc:
        raise InstanceError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    except Exception as exc:  # the parser's own errors (StopIteration, ValueError, IndexError...) on a bad file
        raise InstanceError(f"{path}: not a valid {name} file ({type(exc).__name__}: {exc})") from None
    try:
        groups = _groups(project, workload_per_period)
    except InstanceError as exc:
        raise InstanceError(f"{path}: {exc}") from None
    return Instance(robots, groups, name=Path(path).stem)


def _groups(project, workload_per_period: float) -> list[TaskGroup]:
    """One task group per project of a parsed file, its zero-duration activities dropped (their precedences kept
    through them)."""
    activities = project.activities
    projects = project.projects or []
    if not projects:
        raise InstanceError("the file holds no project")
    owner = {}
    for p, members in enumerate(projects):
        for a in members.activities:
            owner[a] = p
    duration = [a.modes[0].duration if a.modes else 0 for a in activities]
    successors = [list(a.successors) for a in activities]
    for a, after in enumerate(successors):
        for b in after:
            if owner.get(a) != owner.get(b):
                raise InstanceError(f"activity {a + 1} precedes activity {b + 1} of another project")
    kept_after = [_kept_successors(a, successors, duration) for a in range(len(activities))]
    groups = []
    for p, members in enumerate(projects):
        kept = [a for a in members.activities if duration[a] > 0]
        if not kept:
            raise InstanceError(f"project {p + 1} has no activity of positive duration")
        index = {a: i for i, a in enumerate(kept)}
        edges = sorted({(index[a], index[b]) for a in kept for b in kept_after[a]})
        workloads = tuple(duration[a] * workload_per_period for a in kept)
        try:
            groups.append(TaskGroup(workloads, tuple(edges), name=f"project {p + 1}"))
        except InstanceError as exc:
            raise InstanceError(f"project {p + 1}: {exc}") from None
    return groups


def _kept_successors(activity: int, successors: list[list[int]], duration: list[int]) -> set[int]:
    """The positive-duration activities reached from ``activity`` through zero-duration ones only."""
    found: set[int] = set()
    stack = list(successors[activity])
    seen: set[int] = set()
    while stack:
        b = stack.pop()
        if b in seen:
            continue
        seen.add(b)
        if duration[b] > 0:
            found.add(b)
        else:
            stack.extend(successors[b])
    return found
