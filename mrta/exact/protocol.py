"""The exact-schedule benchmark: fixed instance sets, one settings record, one resumable file per scale.

``mrta exact solve 3x3 --out results/exact`` solves the test instances of a scale noise-free under the
protocol of :mod:`mrta.exact.solve` (the branch and bound of :mod:`mrta.exact.search`) and writes
``results/exact/3x3.json`` after every instance (atomically), so an interrupted run resumes where it stopped; a file
written under other settings is refused, never mixed with.

The instance sets are the project's test sets (:func:`mrta.generate.instance_set`, seeds in
:mod:`mrta.generate`): 50 instances at 3x3, 4x4 and 5x5, and the first 10 at 10x10.

The file (``"format": "mrta-exact"``, version 3): ``settings`` (:class:`SolverSettings` and the execution model),
``scale`` and ``instances``, one record per instance: ``instance`` (its index in the test set), ``tasks``,
``status`` (``optimal``, ``feasible``, ``unknown``), ``objective`` (the best schedule's average group completion
time), ``bound`` (the best lower bound), ``seconds`` (wall), ``nodes`` (searched), ``source`` (where the best
schedule came from), ``incumbent`` (the best incumbent's value), ``closed_form``, ``actions`` (the best
schedule as ``[task, robots]`` pairs in the order ``MRTAEnv`` takes them: :func:`mrta.exact.solve.play` replays
them) and ``colgen`` (the column-generation bound at the root: ``bound``, ``master``, ``rounds``, ``converged``,
``seconds``; :mod:`mrta.bounds.colgen`).

``mrta exact hindsight`` writes ``hindsight_SCALE.json`` (``"format": "mrta-hindsight"``, version 4)
the same way, one record per episode (:func:`hindsight_set`), and ``mrta exact penalized`` writes
``penalized_SCALE.json`` (``"format": "mrta-penalized"``, version 1) with the penalized search
(:mod:`mrta.exact.penalty`) on the same episodes. Episode ``seed`` of instance ``instance`` is the
evaluation harness's (:func:`mrta.evaluate.episode_seed`): the draws every method meets there.

Older versions are refused: ``mrta-exact`` 2 and ``mrta-hindsight`` 3 were written by a search whose
transpositions merged states that differ only by which robot stands where (unsound: the simulator breaks ties by
robot id, see :func:`mrta.exact.search.state_key`), and ``mrta-hindsight`` 2 searched other draws than the
methods meet.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path

from mrta.evaluate import episode_seed
from mrta.exact.penalty import PenaltyWeights
from mrta.exact.search import DEPTH_FIRST_SHARE
from mrta.exact.solve import ExactResult, RootBound, SolverSettings, hindsight, penalized_hindsight, solve
from mrta.execution import ExecutionModel, model_to_dict
from mrta.files import atomic_write_text, read_bounded
from mrta.generate import instance_set, parse_scale

FORMAT, VERSION = "mrta-exact", 3
SETS: dict[str, int] = {"3x3": 50, "4x4": 50, "5x5": 50, "10x10": 10}
"""Each scale of the benchmark and how many of its test instances it solves."""
NODES: dict[str, tuple[int, float]] = {"3x3": (8_000_000, 0.875), "10x10": (200_000, DEPTH_FIRST_SHARE)}
"""A scale's node budget and its share searched depth first where they are not :class:`SolverSettings`'s. At 3x3
a node is cheap (microseconds) and several instances left open by 2,000,000 nodes close by 4,000,000: the budget
is raised there, its best-first part kept at 1,000,000 nodes (best first keeps every node it expands: 4,000,000
of them took more than 23 GB). A node at 10x10 costs many times one at 5x5 (the bound's program runs over
``2^10`` subsets of groups), and the budget is cut to keep each instance to minutes (the wall times are in each
file)."""

HINDSIGHT_FORMAT = "mrta-hindsight"
PENALIZED_FORMAT = "mrta-penalized"
COLGEN_FORMAT = "mrta-colgen"
VERSIONS = {FORMAT: VERSION, HINDSIGHT_FORMAT: 4, PENALIZED_FORMAT: 1, COLGEN_FORMAT: 1}
"""Each format's version: a file of another version is refused."""
HINDSIGHT_SETS: dict[str, tuple[int, int]] = {"3x3": (10, 3), "4x4": (10, 3), "5x5": (10, 3)}
"""Each scale of the hindsight benchmark: its first test instances, and the episodes (seeds ``0..``) of each."""


HINDSIGHT_NODES: dict[str, tuple[int, float]] = {}
"""A scale's node budget per episode of the hindsight and penalized benchmarks where it is not
:class:`SolverSettings`'s (thirty episodes a scale: the noise-free budget of 3x3 would cost hours there)."""


def settings_for(scale: str, nodes: int | None = None, budgets: dict[str, tuple[int, float]] = NODES
                 ) -> SolverSettings:  # fmt: skip
    """The protocol's settings at ``scale``: the scale's budget and depth-first share in ``budgets`` (:data:`NODES`;
    the hindsight benchmarks' :data:`HINDSIGHT_NODES`), its budget ``nodes`` if given."""
    default = SolverSettings()
    budget, share = budgets.get(scale, (default.nodes, default.depth_first))
    return SolverSettings(nodes=nodes if nodes is not None else budget, depth_first=share)


def record(index: int, tasks: int, result: ExactResult) -> dict:
    out = asdict(result)
    out["actions"] = [list(a) for a in result.actions]
    return {"instance": index, "tasks": tasks, **out}


def result_of(data: dict) -> ExactResult:
    fields = {k: v for k, v in data.items() if k not in ("instance", "tasks")}
    fields["actions"] = tuple((int(t), int(k)) for t, k in data["actions"])
    fields["colgen"] = RootBound(**data["colgen"]) if data.get("colgen") else None
    return ExactResult(**fields)


def header(scale: str, settings: SolverSettings, model: ExecutionModel, kind: str = FORMAT) -> dict:
    return {"format": kind, "version": VERSIONS[kind], "scale": scale,
            "settings": {**settings.to_dict(), "model": model_to_dict(model)}}  # fmt: skip


def _resume(path: Path, head: dict, kind: str) -> dict:
    """The file at ``path`` if it was written under ``head``'s settings (refused otherwise), else a new one."""
    if not path.exists():
        return {**head, "instances": []}
    data = load(path, kind)
    if {k: data.get(k) for k in head} != head:
        raise ValueError(f"{path}: written under other settings ({data.get('settings')}); move it away to "
                         "solve again")  # fmt: skip
    return data


def _add(path: Path, data: dict, row: dict) -> None:
    """``row`` into the file's records, in the order of instance (and episode), the file rewritten atomically."""
    data["instances"].append(row)
    data["instances"].sort(key=lambda r: (r["instance"], r.get("seed", 0)))
    atomic_write_text(path, json.dumps(data, indent=1) + "\n")


def _in_chunks(jobs: list, function: Callable, record: Callable, workers: int | None) -> None:
    """``function`` over ``jobs``, ``workers`` at a time (default: one locally; with ``MRTA_BACKEND=ray``, as
    ``make exact BACKEND=ray`` sets it, the Ray cluster's CPUs), each chunk's results recorded (``record(job,
    result)``) before the next starts, so that an interrupted run keeps every finished chunk. Each result is its
    job's alone (a node budget, not seconds), so the files are the same however the jobs were spread."""
    from mrta.parallel import backend_name, default_workers, parallel_map

    workers = workers or (default_workers() if backend_name() == "ray" else 1)
    for start in range(0, len(jobs), workers):
        chunk = jobs[start : start + workers]
        for job, result in zip(chunk, parallel_map(function, chunk, workers), strict=True):
            record(job, result)


def _solve_job(job: tuple) -> ExactResult:
    _, instance, model, settings = job
    return solve(instance, model, settings)


def _hindsight_job(job: tuple):
    index, seed, instance, model, settings, weights = job
    if weights is None:
        return hindsight(instance, model, episode_seed(seed, index), settings)
    return penalized_hindsight(instance, model, episode_seed(seed, index), settings, weights)


def load(path: str | Path, kind: str = FORMAT) -> dict:
    """A benchmark file of ``kind`` (:data:`FORMAT` or :data:`HINDSIGHT_FORMAT`), checked (one line naming the
    file and the problem otherwise)."""
    try:
        data = json.loads(read_bounded(path, 64 * 2**20))
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: not a readable {kind} file ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != kind or data.get("version") != VERSIONS[kind]:
        raise ValueError(f"{path}: not an {kind} file of version {VERSIONS[kind]}")
    if not isinstance(data.get("instances"), list):
        raise ValueError(f"{path}: no list of instances")
    return data


def solve_set(
    scale: str,
    out_dir: str | Path,
    settings: SolverSettings = SolverSettings(),
    model: ExecutionModel | None = None,
    count: int | None = None,
    progress: Callable[[str], None] = print,
    workers: int | None = None,
) -> Path:
    """Solve the first ``count`` (default :data:`SETS`) test instances of ``scale``, resuming ``out_dir/SCALE.json``."""
    robots, groups = parse_scale(scale)
    model = (model if model is not None else ExecutionModel()).nominal()
    count = SETS.get(scale, 10) if count is None else count
    path = Path(out_dir) / f"{scale}.json"
    data = _resume(path, header(scale, settings, model), FORMAT)
    done = {int(r["instance"]) for r in data["instances"]}
    jobs = [(i, x, model, settings) for i, x in enumerate(instance_set("test", robots, groups, count)) if i not in done]

    def write(job: tuple, result: ExactResult) -> None:
        index, instance = job[0], job[1]
        _add(path, data, record(index, instance.num_tasks, result))
        progress(f"{scale} #{index}: {instance.num_tasks} tasks, {result.status}, objective {result.objective:.1f}, "
                 f"bound {result.bound:.1f} ({100 * result.gap:.1f}% gap; column generation "
                 f"{result.colgen.bound if result.colgen else math.nan:.1f}), {result.nodes} nodes, "
                 f"{result.seconds:.0f} s")  # fmt: skip

    _in_chunks(jobs, _solve_job, write, workers)
    return path


def hindsight_set(
    scale: str,
    out_dir: str | Path,
    settings: SolverSettings = SolverSettings(),
    model: ExecutionModel | None = None,
    count: int | None = None,
    seeds: int | None = None,
    progress: Callable[[str], None] = print,
    workers: int | None = None,
    weights: PenaltyWeights | None = None,
) -> Path:
    """Search the episodes ``0..seeds-1`` of the first ``count`` test instances of ``scale`` under ``model``'s noise
    (default the calibrated model; the harness's episodes, :func:`mrta.evaluate.episode_seed`) in hindsight
    (:func:`mrta.exact.solve.hindsight`), resuming ``out_dir/hindsight_SCALE.json``: per episode ``instance``,
    ``seed``, ``value`` (the best schedule knowing the draws), ``bound`` (below every scheduler's value in that
    episode), ``proven``, ``nodes`` and ``seconds``. With ``weights``, the penalized search
    (:func:`mrta.exact.solve.penalized_hindsight`) into ``penalized_SCALE.json`` (``"format": "mrta-penalized"``,
    the weights in its settings): ``value`` and ``bound`` are then of the average completion plus the charges,
    and the bound holds for the mean over the episodes."""
    robots, groups = parse_scale(scale)
    model = model if model is not None else ExecutionModel()
    default_count, default_seeds = HINDSIGHT_SETS.get(scale, (10, 3))
    count, seeds = count or default_count, seeds or default_seeds
    name, kind = ("hindsight", HINDSIGHT_FORMAT) if weights is None else ("penalized", PENALIZED_FORMAT)
    path = Path(out_dir) / f"{name}_{scale}.json"
    head = header(scale, settings, model, kind)
    if weights is not None:
        head["settings"]["penalty"] = asdict(weights)
    data = _resume(path, head, kind)
    done = {(int(r["instance"]), int(r["seed"])) for r in data["instances"]}
    jobs = [(index, seed, instance, model, settings, weights)
            for index, instance in enumerate(instance_set("test", robots, groups, count))
            for seed in range(seeds) if (index, seed) not in done]  # fmt: skip

    def write(job: tuple, found) -> None:
        index, seed, instance = job[0], job[1], job[2]
        _add(path, data, {"instance": index, "seed": seed, "tasks": instance.num_tasks, **asdict(found)})
        status = "proven" if found.proven else "not proven"
        progress(f"{name} {scale} #{index} seed {seed}: value {found.value:.1f}, bound {found.bound:.1f}, "
                 f"{status}, {found.nodes} nodes, {found.seconds:.0f} s")  # fmt: skip

    _in_chunks(jobs, _hindsight_job, write, workers)
    return path


def colgen_set(
    scale: str,
    out_dir: str | Path,
    settings: SolverSettings = SolverSettings(),
    model: ExecutionModel | None = None,
    count: int | None = None,
    progress: Callable[[str], None] = print,
    exact_states: int = 0,
) -> Path:
    """The column-generation bound alone (no search) of the first ``count`` test instances of ``scale``,
    noise-free, resuming ``out_dir/colgen_SCALE.json`` (``colgen_exact_SCALE.json`` with the exact pricing of up
    to ``exact_states`` states a tick): per instance ``upper`` (the best incumbent's average completion, a
    schedule's) and its ``source``, and the bound's ``bound``, ``master``, ``rounds``, ``converged`` and
    ``seconds``. Cheap beside the search, so it reaches scales the search cannot finish."""
    from mrta.bounds.colgen import column_generation_bound
    from mrta.exact.solve import incumbents

    robots, groups = parse_scale(scale)
    model = (model if model is not None else ExecutionModel()).nominal()
    count = SETS.get(scale, 10) if count is None else count  # the exact benchmark's instances
    path = Path(out_dir) / (f"colgen_exact_{scale}.json" if exact_states else f"colgen_{scale}.json")
    options = {"rounds": settings.colgen_rounds, "rollout": settings.rollout, "model": model_to_dict(model)}
    if exact_states:
        options["exact_states"] = exact_states
    head = {"format": COLGEN_FORMAT, "version": VERSIONS[COLGEN_FORMAT], "scale": scale, "settings": options}
    data = _resume(path, head, COLGEN_FORMAT)
    done = {int(r["instance"]) for r in data["instances"]}
    for index, instance in enumerate(instance_set("test", robots, groups, count)):
        if index in done:
            continue
        found = incumbents(instance, model, settings.rollout)
        source = min(found, key=lambda n: found[n].average_completion)
        upper = found[source].average_completion
        cg = column_generation_bound(instance, model, 0, upper, rounds=settings.colgen_rounds,
                                     exact_states=exact_states)  # fmt: skip
        if cg is None:
            raise ValueError(f"{scale}: the column-generation bound needs periodic decisions and a bounded horizon")
        row = {"instance": index, "tasks": instance.num_tasks, "upper": upper, "source": source, "bound": cg.bound,
               "master": cg.master, "rounds": cg.rounds, "converged": cg.converged, "seconds": cg.seconds}  # fmt: skip
        _add(path, data, row)
        progress(f"colgen {scale} #{index}: upper {upper:.1f} ({source}), bound {cg.bound:.1f} "
                 f"({100 * (upper - cg.bound) / upper:.1f}% gap), {cg.rounds} rounds, {cg.seconds:.0f} s")  # fmt: skip
    return path
