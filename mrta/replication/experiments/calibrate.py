"""Fit the simulator's unstated parameters to the paper's baseline columns of Table I.

The paper gives neither ``delta``, nor ``mu``, nor when robots are released or how
often the scheduler is consulted. Its Table I reports Random, GCH and MinInterfere
at four scales: twelve numbers that pin these down. The fit minimises the
root-mean-square log ratio between simulated and reported means over the twelve
cells; the paper's "Ours" column is never used: it is what the learned policy is
tested against.

The search is two-staged: a coarse grid (few instances per scale, both cores),
then Nelder-Mead from the best grid point over the continuous parameters, on the
50-instance test sets. Every evaluation uses the same instances and noise seeds
(common random numbers), so the loss is a deterministic function of the parameters.
"""

from __future__ import annotations

import itertools
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, replace

import numpy as np
from scipy.optimize import minimize

from mrta.evaluate import evaluate
from mrta.execution import ExecutionModel, Release
from mrta.files import atomic_write_text
from mrta.generate import instance_set
from mrta.parallel import parallel_map
from mrta.replication import paper


@dataclass(frozen=True)
class Profile:
    """The unstated parameters that the calibration fits."""

    release: Release = "robot"
    alpha: float = 0.0
    beta: float = 0.0
    noise_std: float = 0.0
    rate: float = 1.0
    decision_interval: float = 0.0
    depot_transfer_time: float = 0.0

    def model(self) -> ExecutionModel:
        return ExecutionModel.with_usl(**asdict(self))


STEPS: dict[str, float] = {
    "alpha": 0.1,
    "beta": 0.01,
    "noise_std": 500.0,
    "rate": 0.1,
    "decision_interval": 250.0,
    "depot_transfer_time": 500.0,
}
"""The parameters Nelder-Mead refines (release stays at the grid's choice) and its initial step in each."""
LOWER_BOUNDS = {"rate": 0.05}
"""Every refined parameter is clipped at 0, ``rate`` at this bound."""

DEFAULT_GRID: dict[str, Sequence] = {
    "release": ["robot", "coalition"],
    "alpha": [0.0, 0.1, 0.3],
    "beta": [0.0, 0.01, 0.05],
    "noise_std": [500.0, 2000.0],
    "rate": [0.8, 1.0],
    "decision_interval": [0.0, 500.0, 1000.0, 2000.0],
}


@dataclass(frozen=True)
class CalibrationPoint:
    profile: Profile
    loss: float
    means: dict[str, list[float]]
    """Simulated mean average-completion time, per baseline and scale (Table I order)."""

    def relative_errors(self) -> dict[str, list[float]]:
        return {
            m: [s / p - 1.0 for s, p in zip(v, paper.TABLE1_AVERAGE_COMPLETION[m], strict=True)]
            for m, v in self.means.items()
        }


def baseline_means(
    model: ExecutionModel, instances_per_scale: int = 50, seeds: Sequence[int] = (0,), workers: int = 1
) -> dict[str, list[float]]:
    """Mean average-completion time of each baseline at each Table I scale."""
    means: dict[str, list[float]] = {m: [] for m in paper.BASELINES}
    for robots, groups in paper.SCALES:
        instances = instance_set("test", robots, groups, instances_per_scale)
        rows = evaluate(list(paper.BASELINES), instances, model, seeds=seeds, workers=workers)
        for m in paper.BASELINES:
            means[m].append(float(np.mean([r.average_completion for r in rows if r.method == m])))
    return means


def fit_loss(means: Mapping[str, Sequence[float]]) -> float:
    """Root-mean-square of ``log(simulated / reported)`` over the baseline cells."""
    logs = [
        math.log(s / p)
        for m in paper.BASELINES
        for s, p in zip(means[m], paper.TABLE1_AVERAGE_COMPLETION[m], strict=True)
    ]
    return math.sqrt(sum(x * x for x in logs) / len(logs))


def evaluate_profile(profile: Profile, instances_per_scale: int = 50, workers: int = 1) -> CalibrationPoint:
    means = baseline_means(profile.model(), instances_per_scale, workers=workers)
    return CalibrationPoint(profile, fit_loss(means), means)


def _grid_point(args: tuple[Profile, int]) -> CalibrationPoint:
    return evaluate_profile(*args)


def grid_search(
    grid: Mapping[str, Sequence] = DEFAULT_GRID,
    instances_per_scale: int = 10,
    workers: int | None = None,
    progress: bool = False,
) -> list[CalibrationPoint]:
    """Every combination of the grid's values, best first (``progress``: a bar on stderr)."""
    names = list(grid)
    profiles = [Profile(**dict(zip(names, values, strict=True))) for values in itertools.product(*grid.values())]
    workers = workers or os.cpu_count() or 1
    jobs = [(p, instances_per_scale) for p in profiles]
    points = parallel_map(_grid_point, jobs, workers, chunksize=4, progress="calibrate: grid" if progress else None)
    return sorted(points, key=lambda p: p.loss)


def refine(
    start: Profile,
    instances_per_scale: int = 50,
    max_evaluations: int = 120,
    workers: int | None = None,
    progress: bool = False,
) -> tuple[CalibrationPoint, list[CalibrationPoint]]:
    """Nelder-Mead over :data:`STEPS` from ``start``; returns the best point and every point tried."""
    from tqdm import tqdm

    bar = tqdm(total=max_evaluations, desc="calibrate: Nelder-Mead", disable=not progress, mininterval=5.0)
    workers = workers or os.cpu_count() or 1
    names = list(STEPS)
    steps = np.array([STEPS[n] for n in names])
    origin = np.array([getattr(start, n) for n in names], dtype=np.float64)
    tried: list[CalibrationPoint] = []

    def objective(u: np.ndarray) -> float:
        values = origin + u * steps
        profile = replace(
            start, **{n: max(LOWER_BOUNDS.get(n, 0.0), float(v)) for n, v in zip(names, values, strict=True)}
        )
        point = evaluate_profile(profile, instances_per_scale, workers)
        tried.append(point)
        bar.update()
        bar.set_postfix(best=f"{min(p.loss for p in tried):.4f}")
        return point.loss

    simplex = np.vstack([np.zeros(len(names)), np.eye(len(names))])
    minimize(
        objective,
        np.zeros(len(names)),
        method="Nelder-Mead",
        options={"maxfev": max_evaluations, "initial_simplex": simplex, "xatol": 1e-2, "fatol": 1e-4},
    )
    bar.close()
    return min(tried, key=lambda p: p.loss), tried


def point_to_dict(point: CalibrationPoint) -> dict:
    return {
        "profile": asdict(point.profile),
        "loss": point.loss,
        "means": point.means,
        "relative_errors": point.relative_errors(),
    }


def point_from_dict(data: Mapping) -> CalibrationPoint:
    return CalibrationPoint(
        Profile(**data["profile"]), float(data["loss"]), {k: list(v) for k, v in data["means"].items()}
    )


@dataclass(frozen=True)
class CalibrationResult:
    grid: list[CalibrationPoint]
    refined: list[CalibrationPoint]
    best: CalibrationPoint
    grid_instances: int
    refine_instances: int

    def to_json(self) -> str:
        return json.dumps(
            {
                "objective": "RMS of log(simulated / reported) over Table I's 12 baseline cells",
                "grid_instances_per_scale": self.grid_instances,
                "refine_instances_per_scale": self.refine_instances,
                "best": point_to_dict(self.best),
                "grid": [point_to_dict(p) for p in self.grid],
                "refined": [point_to_dict(p) for p in self.refined],
            },
            indent=1,
        )

    @classmethod
    def from_json(cls, text: str) -> CalibrationResult:
        data = json.loads(text)
        return cls(
            grid=[point_from_dict(p) for p in data["grid"]],
            refined=[point_from_dict(p) for p in data["refined"]],
            best=point_from_dict(data["best"]),
            grid_instances=data["grid_instances_per_scale"],
            refine_instances=data["refine_instances_per_scale"],
        )


def calibrate(
    grid: Mapping[str, Sequence] = DEFAULT_GRID,
    grid_instances: int = 10,
    refine_instances: int = 50,
    max_evaluations: int = 120,
    workers: int | None = None,
    progress: bool = False,
) -> CalibrationResult:
    """The whole fit: grid, then Nelder-Mead from the best grid point (``progress``: bars on stderr)."""
    points = grid_search(grid, grid_instances, workers, progress)
    best, tried = refine(points[0].profile, refine_instances, max_evaluations, workers, progress)
    return CalibrationResult(points, tried, best, grid_instances, refine_instances)


def write_result(result: CalibrationResult, path: str | os.PathLike, replace: bool = True) -> None:
    atomic_write_text(path, result.to_json() + "\n", replace)
