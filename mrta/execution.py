"""The execution model: how long a coalition takes, with congestion, noise and transfers.

The paper says only that each robot of coalition ``C`` on task ``t`` takes a time
drawn from ``N(delta(d_t, |C|), mu)`` (its eq. 9), where ``delta`` is a
deterministic estimate that may *rise* with ``|C|`` when robots congest. It does
not give ``delta``, ``mu``, the release of robots or the transfer from the
depot. Every one of these is a parameter here; the defaults are the project's
documented choices (see the README and the calibration notebook).

Duration law (pluggable, :class:`DurationModel`). The default is the universal
scalability law (Gunther), a standard model of contention and coherency delay
in parallel work::

    delta(d, k) = d / (rate * k) * (1 + c * alpha * (k - 1) + c * beta * k * (k - 1))

``alpha`` is contention (serial fraction), ``beta`` crosstalk between robots;
for ``beta > 0`` the time first falls, reaches its minimum near
``k* = sqrt((1 - alpha) / beta)``, then rises: congestion. ``c`` is a per-task
congestion factor, the "characteristics of the task itself" that the paper says
the scheduler cannot know: drawn per task at reset, lognormal with mean one and
log-standard deviation ``congestion_spread``, and never shown to schedulers.
Schedulers see the nominal law (``c = 1``).

Noise. ``noise_std`` is the paper's ``mu``, read as a standard deviation in time
units, the same for every task. The draw is a normal *truncated* below at
``min_time_fraction * delta`` (so every time is positive), sampled exactly by the
inverse CDF from a uniform number. The uniforms are drawn per (task, coalition
slot) at reset, which gives common random numbers across schedulers: the same
task and slot get the same uniform whatever the coalition size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal, Protocol, runtime_checkable

import numpy as np

Release = Literal["robot", "coalition"]
DEPOT = -1
"""Location of a robot before its first task: no group (negative, as :func:`mrta.core.laws.travel` reads it)."""


TIME_LIMIT = 1e12
"""The largest travel time, noise standard deviation or decision interval a model accepts (time units)."""
SHORTEST_INTERVAL = 1e-6
"""The shortest periodic decision interval (0, event-driven, is also accepted): below it a float clock of
ordinary episode lengths could not tell one tick from the next."""
USL_LIMITS = {"alpha": (0.0, 1e3), "beta": (0.0, 1e3), "rate": (1e-6, 1e6)}
"""The USL parameters' accepted ranges: with workloads of at most ``MAX_WORKLOAD`` every duration stays finite."""
CONGESTION_SPREAD_LIMIT = 3.0
"""The largest log-standard deviation of the hidden congestion factor (``exp(3 z)`` is still finite for any draw)."""


def _finite(name: str, value: object, low: float = -math.inf, high: float = math.inf) -> float:
    """``value`` as a float: a real number (not a bool or a string), finite, in ``[low, high]``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a number, got {value!r}")
    if not np.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    if not low <= value <= high:
        raise ValueError(f"{name} must lie in [{low:g}, {high:g}], got {value:g}")
    return float(value)


def check_duration(value, workload, k):
    """``value`` (a time, or an array of times) if every one is usable (finite and positive), else a
    ``ValueError`` that says where it came from: a custom :class:`DurationModel` is checked where its
    times are used."""
    if type(value) is float:  # the common case, per decision: no numpy call
        if 0.0 < value < math.inf:  # NaN fails too
            return value
    elif np.all((np.asarray(value) > 0) & (np.asarray(value) < math.inf)):
        return value
    raise ValueError(
        f"the duration model gave {value!r} for workload {workload!r} with {k!r} robot(s): "
        "a duration must be finite and positive"
    )


@runtime_checkable
class DurationModel(Protocol):
    """``delta``: the mean time each robot of a ``k``-robot coalition spends on a task."""

    def mean_time(self, workload: float, k: int, congestion: float = 1.0) -> float:
        """Mean per-robot time for ``workload`` with ``k`` robots and task factor ``congestion``."""
        ...


@dataclass(frozen=True)
class USLDuration:
    """Universal scalability law: ``d / (rate k) * (1 + c alpha (k-1) + c beta k (k-1))``."""

    alpha: float = 0.0
    """Contention: the share of the work that does not parallelize."""
    beta: float = 0.0
    """Crosstalk: the pairwise interference that makes large coalitions slower."""
    rate: float = 1.0
    """Workload one robot completes per time unit."""

    def __post_init__(self) -> None:
        for name, (low, high) in USL_LIMITS.items():
            object.__setattr__(self, name, _finite(name, getattr(self, name), low, high))

    def mean_time(self, workload: float, k: int, congestion: float = 1.0) -> float:
        penalty = 1.0 + congestion * (self.alpha * (k - 1) + self.beta * k * (k - 1))
        return workload / (self.rate * k) * penalty

    def best_coalition_size(self) -> float:
        """The real-valued ``k`` that minimises the per-task time (``inf`` without crosstalk)."""
        return float(np.sqrt((1.0 - self.alpha) / self.beta)) if self.beta > 0 else float("inf")


CALIBRATED_DURATION = USLDuration(alpha=0.0, beta=0.0512, rate=0.937)
"""The duration law fitted to the paper's Table I baselines (``python -m mrta.replication calibrate``; see README)."""


@dataclass(frozen=True)
class ExecutionModel:
    """Every parameter of execution that the paper leaves open, in one place.

    The defaults are the profile fitted to the paper's Table I baseline columns
    (``python -m mrta.replication calibrate``, rounded to three or four significant digits), except
    ``transfer_time``, which the paper states, and ``congestion_spread`` and
    ``min_time_fraction``, which the paper's numbers cannot identify.

    Every parameter is checked here, once, so the library, the CLI and the Gymnasium env refuse
    the same values with the same message: times (``noise_std``, the transfers, the interval)
    lie in ``[0, TIME_LIMIT]``, a periodic interval is at least ``SHORTEST_INTERVAL``,
    ``congestion_spread`` lies in ``[0, CONGESTION_SPREAD_LIMIT]``, the USL's parameters in
    ``USL_LIMITS``. Within them every duration is finite; a custom duration law's times are
    checked where they are computed (:func:`check_duration`)."""

    duration: DurationModel = CALIBRATED_DURATION
    """``delta(d, k)``: the coalition's mean per-robot time (default: the calibrated USL)."""
    noise_std: float = 1961.0
    """The paper's ``mu``: standard deviation of each robot's time, in time units."""
    transfer_time: float = 1000.0
    """Travel time between tasks of different groups (paper: 1000)."""
    depot_transfer_time: float = 539.0
    """Travel time from the depot to a robot's first task (not given by the paper)."""
    release: Release = "robot"
    """``robot``: a robot is free when its own part ends (the paper's wording);
    ``coalition``: all robots of a task are freed together when it completes."""
    congestion_spread: float = 0.0
    """Log-standard deviation of the hidden per-task congestion factor (0: every task nominal)."""
    min_time_fraction: float = 0.05
    """Lower truncation point of the noisy time, as a fraction of its mean."""
    decision_interval: float = 972.0
    """0: the scheduler is asked as soon as a robot is free and a task executable (event-driven).
    ``> 0``: it is asked only at multiples of this period (periodic replanning); robots freed in
    between wait for the next tick."""

    def __post_init__(self) -> None:
        if not isinstance(self.duration, DurationModel):
            raise TypeError("duration must provide mean_time(workload, k, congestion)")
        for name in ("noise_std", "transfer_time", "depot_transfer_time", "decision_interval"):
            object.__setattr__(self, name, _finite(name, getattr(self, name), 0.0, TIME_LIMIT))
        object.__setattr__(
            self,
            "congestion_spread",
            _finite("congestion_spread", self.congestion_spread, 0.0, CONGESTION_SPREAD_LIMIT),
        )
        if 0.0 < self.decision_interval < SHORTEST_INTERVAL:
            raise ValueError(
                f"decision_interval must be 0 (event-driven) or at least {SHORTEST_INTERVAL:g}, "
                f"got {self.decision_interval:g}"
            )
        if self.release not in ("robot", "coalition"):
            raise ValueError(f"release must be 'robot' or 'coalition', not {self.release!r}")
        fraction = _finite("min_time_fraction", self.min_time_fraction)
        if not 0.0 < fraction < 1.0:
            raise ValueError(f"min_time_fraction must lie in (0, 1), got {fraction:g}")
        object.__setattr__(self, "min_time_fraction", fraction)

    @classmethod
    def with_usl(cls, alpha: float, beta: float, rate: float = 1.0, **fields) -> ExecutionModel:
        """A model whose duration law is ``USLDuration(alpha, beta, rate)``; other fields by name."""
        return cls(duration=USLDuration(alpha, beta, rate), **fields)

    def nominal(self) -> ExecutionModel:
        """The scheduler-visible model: this one without noise and without hidden congestion."""
        return replace(self, noise_std=0.0, congestion_spread=0.0)

    @property
    def is_nominal(self) -> bool:
        """Whether the model has neither noise nor hidden congestion (it is its own :meth:`nominal` copy): an
        episode under it is the noise-free problem."""
        return self.noise_std == 0.0 and self.congestion_spread == 0.0

    def nominal_time(self, workload: float, k: int) -> float:
        """The scheduler-visible estimate ``delta(d, k)`` (no hidden factor, no noise)."""
        return check_duration(self.duration.mean_time(workload, k, 1.0), workload, k)

    def mean_time(self, workload: float, k: int, congestion: float) -> float:
        """The mean per-robot time with the task's hidden factor ``congestion`` (checked)."""
        return check_duration(self.duration.mean_time(workload, k, congestion), workload, k)

    def transfer(self, origin: int, group: int) -> float:
        """Travel time from location ``origin`` (a group, or :data:`DEPOT`) to a task of ``group``: the simulator's
        rule, written once (:func:`mrta.core.laws.travel`)."""
        from mrta.core.laws import travel

        return float(travel(int(origin), int(group), self.transfer_time, self.depot_transfer_time))

    def transfer_times(self, origins: np.ndarray, groups: np.ndarray) -> np.ndarray:
        """:meth:`transfer`, broadcast over arrays of origins and destination groups."""
        from mrta.core.laws import travel_times

        return travel_times(origins, groups, self.transfer_time, self.depot_transfer_time)

    def sample_congestion(self, rng: np.random.Generator, num_tasks: int) -> np.ndarray:
        """Hidden per-task congestion factors, lognormal with mean one."""
        if self.congestion_spread == 0.0:
            return np.ones(num_tasks)
        s = self.congestion_spread
        return np.exp(s * rng.standard_normal(num_tasks) - 0.5 * s * s)

    def robot_times(self, mean: float, uniforms: np.ndarray) -> np.ndarray:
        """Each robot's time: ``N(mean, noise_std)`` truncated below at ``min_time_fraction * mean``, by inverse CDF
        of the given uniforms (one per robot). The law is the simulator's own, written once
        (:func:`mrta.core.laws.truncated_time`). A subclass may give another law; the simulator then reads it."""
        from mrta.core.laws import robot_time

        uniforms = np.asarray(uniforms, dtype=np.float64)
        law = (robot_time(float(mean), float(u), self.noise_std, self.min_time_fraction) for u in uniforms.flat)
        return np.fromiter(law, np.float64, uniforms.size).reshape(uniforms.shape)

    def time_given_elapsed(self, mean: float, elapsed: float, uniform: float) -> float:
        """A robot's work time under :meth:`robot_times`'s law with mean ``mean``, given that it has lasted
        ``elapsed`` already (its work has not ended): the same truncated normal, also truncated below at
        ``elapsed``, by inverse CDF of ``uniform``. Without noise, ``mean``."""
        from mrta.core.laws import time_given_elapsed

        return float(time_given_elapsed(float(mean), float(elapsed), float(uniform), self.noise_std,
                                        self.min_time_fraction))  # fmt: skip


def model_to_dict(model: ExecutionModel) -> dict:
    """A JSON-able description of a model whose duration law is the USL."""
    if not isinstance(model.duration, USLDuration):
        raise TypeError("only models with a USLDuration law can be written out")
    out = {f: getattr(model, f) for f in model.__dataclass_fields__ if f != "duration"}
    out["duration"] = {"alpha": model.duration.alpha, "beta": model.duration.beta, "rate": model.duration.rate}
    return out


def model_from_dict(data: dict) -> ExecutionModel:
    data = dict(data)
    return ExecutionModel.with_usl(**data.pop("duration"), **data)
