"""Lower bounds on the average group completion time of an instance (our addition to the paper).

All bounds are for the **nominal model**: no execution noise and no hidden congestion,
so that every robot of a ``k``-robot coalition on task ``t`` takes exactly
``delta(d_t, k)``. Run a scheduler with ``noise_std=0`` (and ``congestion_spread=0``)
to compare it with them; the ratio is its optimality gap.

Why they hold for every schedule the simulator can produce. Each comes from a
*relaxation* that keeps only facts true of every simulator schedule:

1. a task runs once, on one coalition of ``k`` robots, each busy ``delta(d, k)``;
2. a task is assigned after all its predecessors have ended, and at most ``m`` robots
   are engaged at once;
3. no work starts before ``r = depot_transfer_time``: every robot starts at the depot;
4. with periodic decisions (``decision_interval = D > 0``) a task is assigned only at a
   multiple of ``D``, so a robot whose part ends at ``e`` is engaged until the first
   tick at or after ``e``: a part assigned at a tick occupies its robot for at least
   ``q D`` with ``q = ceil(delta / D)``, and a part assigned at time 0 for at least
   ``ceil((r + delta) / D) D``.

Travel between groups, robots idling while a task waits, and the release rule are all
dropped; dropping them can only lower the objective. With ``D = 0`` read ``q D`` as
``delta``.

* :func:`closed_form_bound`. Sort the groups by completion time in any schedule. The
  ``j``-th to finish, ``C_(j)``, comes after every task of ``j`` groups has ended: their
  robots were engaged at least ``sum k q D`` (``k delta`` for a group's last tasks,
  whose robots may be freed after ``C_(j)``), and also did ``sum k delta`` of work after
  ``r``; at most ``m`` robots are engaged at once. So ``C_(j)`` is at least the larger
  of ``(j smallest engaged robot-times) / m`` and ``r + (j smallest works) / m`` (the
  work bounds, shortest work first; a task's robot-time is its least over ``k``). And
  the ``j`` groups done by then include one whose critical path, each task at its
  fastest coalition, is at least the ``j``-th smallest (the critical-path bound).
  ``C_(j)`` is at least the largest of these; the bound is their mean over ``j``.
* :func:`cpsat_bound`. A CP-SAT model of the relaxation, in ticks of ``D`` (or time
  units when ``D = 0``): per task an assignment tick and a choice of ``k`` among
  optional intervals of ``q`` ticks and demand ``k`` (``k`` up to the fastest size: a
  larger coalition is slower *and* needs more robots, so it is dominated), the robots
  as a cumulative resource of capacity ``m``, successors assigned from the tick their
  predecessors free their robots, and the objective ``sum_g C_g`` with every end at
  least ``floor(D) tick + floor(delta)`` and ``floor(r + delta)``. Rounding down only
  relaxes further. The closed-form bounds are added as redundant constraints (each
  ``C_g`` at least its critical path, the sum at least the closed-form sum, and the
  pairwise work cuts ``C_g + C_h >= 2 r + (W_g + W_h + min(W_g, W_h)) / m``), each
  lowered by the rounding of ``C_g`` to an integer. The solver's proven bound is a lower
  bound. The relaxation's best schedule is an upper bound on the *relaxation's* optimum
  only, never on the real problem: it is reported apart, as ``relaxation_schedule``.

  With a decision interval below one time unit, ticks are finer than the model's integer
  time, so CP-SAT solves the event-driven relaxation instead (decisions at any time): every
  periodic schedule is also a schedule of it, so its bound still holds, only weaker. CP-SAT
  takes instances of at most :data:`CPSAT_MAX_TASKS` tasks and :data:`CPSAT_MAX_GROUPS`
  groups (the closed form takes any instance), and at most :data:`CPSAT_MAX_WORKERS` search
  workers. Ctrl-C (or SIGTERM through the CLI) stops the search at once and is raised as
  ``KeyboardInterrupt``: no bound is reported from an interrupted search.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from mrta.execution import ExecutionModel
from mrta.instance import Instance

CPSAT_MAX_TASKS = 10_000
"""The most tasks of an instance given to CP-SAT (its model has an interval per task and coalition size)."""
CPSAT_MAX_GROUPS = 1_000
"""The most groups of an instance given to CP-SAT (its model has a cut per pair of groups)."""
CPSAT_MAX_WORKERS = 256
"""The most CP-SAT search workers."""
_CPSAT_MAX_HORIZON = 2**50
"""CP-SAT's integer variables and sums must stay well inside int64."""

Status = Literal["closed-form", "optimal", "feasible", "bound only"]
_EPS = 1e-9  # a duration that is a whole number of ticks up to rounding counts as whole


@dataclass(frozen=True)
class Bound:
    """A lower bound on the average group completion time of one instance under the nominal model."""

    method: str
    """``closed-form`` or ``cp-sat``."""
    value: float
    """The lower bound on the average group completion time."""
    status: Status
    """``closed-form``; for CP-SAT ``optimal`` (the relaxation solved: ``value`` is its optimum),
    ``feasible`` (a bound and a relaxation schedule) or ``bound only`` (no schedule found in time)."""
    relaxation_schedule: float | None = None
    """Average completion of the best relaxation schedule found (CP-SAT): an upper bound on the
    relaxation's optimum, *not* a bound on the real problem."""
    seconds: float = 0.0
    """Wall time spent."""


@dataclass(frozen=True, eq=False)
class Relaxation:
    """The per-task quantities of the relaxation, for modes ``k = 1..modes[t]`` (up to the fastest size)."""

    delta: list[np.ndarray]
    """``delta(d_t, k)``."""
    ticks: list[np.ndarray]
    """``q``: ticks a part assigned at a tick engages its robot (``D = 0``: ``delta`` itself)."""
    first_ticks: list[np.ndarray]
    """Ticks a part assigned at time 0 engages its robot (the depot travel included)."""
    tick: float
    """``D``, or 1 when decisions are event-driven."""
    release: float
    """``r``, the depot travel before any work."""
    periodic: bool
    """Whether decisions happen only at ticks (``decision_interval > 0``)."""
    has_successors: np.ndarray

    @classmethod
    def of(cls, instance: Instance, model: ExecutionModel) -> Relaxation:
        m, r, interval = instance.num_robots, model.depot_transfer_time, model.decision_interval
        delta, ticks, first = [], [], []
        for d in instance.workloads:
            times = np.array([model.nominal_time(float(d), k) for k in range(1, m + 1)])
            times = times[: int(times.argmin()) + 1]  # past the fastest size, k only adds robots and time
            delta.append(times)
            if interval > 0:
                ticks.append(np.ceil(times / interval - _EPS))
                first.append(np.ceil((r + times) / interval - _EPS))
            else:
                ticks.append(times)
                first.append(r + times)
        has_successors = np.array([len(s) > 0 for g in instance.groups for s in g.successors])
        return cls(delta, ticks, first, interval if interval > 0 else 1.0, r, interval > 0, has_successors)

    def engaged_time(self, t: int) -> np.ndarray:
        """Per ``k``, the least time each robot is engaged by a part of task ``t`` that is not a group's last."""
        return np.minimum(self.ticks[t], self.first_ticks[t]) * self.tick

    def robot_time(self) -> tuple[np.ndarray, np.ndarray]:
        """Per task, the least engaged robot-time (``k delta`` for tasks without successors) and least work."""
        ks = [np.arange(1, len(x) + 1) for x in self.delta]
        work = np.array([(k * x).min() for k, x in zip(ks, self.delta, strict=True)])
        engaged = np.array(
            [(k * (self.engaged_time(t) if self.has_successors[t] else self.delta[t])).min() for t, k in enumerate(ks)]
        )
        return engaged, work

    def critical_paths(self, instance: Instance) -> np.ndarray:
        """Per group, the least time to its completion along its longest path (fastest coalitions)."""
        out = np.zeros(instance.num_groups)
        for g, (offset, group) in enumerate(zip(instance.group_offsets[:-1], instance.groups, strict=True)):
            to_end: dict[int, float] = {}  # least time from a task's assignment to its group's end, through it
            for t in reversed(group.topological_order):
                task = int(offset) + t
                if not group.successors[t]:
                    to_end[t] = float(self.delta[task].min())
                    through = self.release + to_end[t]  # its work starts after r
                else:
                    after = max(to_end[s] for s in group.successors[t])
                    to_end[t] = float(self.ticks[task].min()) * self.tick + after
                    if self.periodic:  # assigned at 0 it engages its robots first_ticks; later, 1 + q ticks on
                        through = float(np.minimum(self.first_ticks[task], 1 + self.ticks[task]).min()) * self.tick
                    else:
                        through = self.release + float(self.delta[task].min())
                    through += after
                if not group.predecessors[t]:
                    out[g] = max(out[g], through)
        return out


def sorted_completion_bounds(relax: Relaxation, instance: Instance) -> np.ndarray:
    """Lower bound on ``C_(j)``, the ``j``-th group completion in time order, for ``j = 1..n``."""
    engaged, work = relax.robot_time()
    m = instance.num_robots
    offsets = instance.group_offsets[:-1]
    by_engaged = np.cumsum(np.sort(np.add.reduceat(engaged, offsets))) / m
    by_work = relax.release + np.cumsum(np.sort(np.add.reduceat(work, offsets))) / m
    return np.maximum.reduce([by_engaged, by_work, np.sort(relax.critical_paths(instance))])


def closed_form_bound(instance: Instance, model: ExecutionModel | None = None) -> Bound:
    """The work and critical-path bound (module docstring); milliseconds to compute."""
    started = time.perf_counter()
    relax = Relaxation.of(instance, model if model is not None else ExecutionModel())
    value = float(sorted_completion_bounds(relax, instance).mean())
    return Bound("closed-form", value, "closed-form", seconds=time.perf_counter() - started)


def check_cpsat_size(instance: Instance) -> None:
    """Refuse (``ValueError``) an instance larger than CP-SAT takes here (:data:`CPSAT_MAX_TASKS`, ...)."""
    if instance.num_tasks > CPSAT_MAX_TASKS or instance.num_groups > CPSAT_MAX_GROUPS:
        raise ValueError(
            f"{instance.num_tasks} tasks in {instance.num_groups} groups; CP-SAT takes at most {CPSAT_MAX_TASKS} "
            f"tasks and {CPSAT_MAX_GROUPS} groups"
        )


def interruptible_solve(solver, cp) -> int:
    """``solver.solve(cp)``, stopped at once by Ctrl-C. CP-SAT's own SIGINT handler would end the search and
    return its best bound as if the time limit had come (the command would go on and exit 0), and Python's
    handlers do not run while the main thread is inside the solver: so the solver runs in a thread, the main
    thread waits where signals reach it, and an interrupt stops the search and is raised."""
    import threading

    solver.parameters.catch_sigint_signal = False
    answer: list = []
    failure: list = []

    def solve() -> None:
        try:
            answer.append(solver.solve(cp))
        except BaseException as exc:  # re-raised in the caller's thread
            failure.append(exc)

    worker = threading.Thread(target=solve, name="cp-sat", daemon=True)
    worker.start()
    try:
        while worker.is_alive():
            worker.join(0.05)
    except BaseException:
        solver.stop_search()
        worker.join()
        raise
    if failure:
        raise failure[0]
    return answer[0]


def cpsat_bound(
    instance: Instance,
    model: ExecutionModel | None = None,
    time_limit: float = 2.0,
    workers: int = 1,
    seed: int = 0,
    deterministic: bool = True,
    interleave: bool = False,
) -> Bound:
    """CP-SAT on the relaxation (module docstring).

    ``time_limit`` is in CP-SAT's *deterministic* seconds when ``deterministic`` (the
    default: the same bound on every machine for one worker; a deterministic second is
    several wall seconds here), else in wall seconds. ``workers`` is CP-SAT's number of
    search workers; ``interleave`` runs them interleaved in one thread, which keeps a portfolio of workers
    deterministic."""
    from ortools.sat.python import cp_model

    started = time.perf_counter()
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or not 1 <= workers <= CPSAT_MAX_WORKERS:
        raise ValueError(f"cp-sat workers must be an integer from 1 to {CPSAT_MAX_WORKERS}, got {workers!r}")
    if isinstance(time_limit, bool) or not isinstance(time_limit, (int, float)) or not 0 < time_limit < math.inf:
        raise ValueError(f"cp-sat time_limit must be a positive number of seconds, got {time_limit!r}")
    check_cpsat_size(instance)
    model = model if model is not None else ExecutionModel()
    if 0 < model.decision_interval < 1:  # ticks finer than integer time: the event-driven relaxation (docstring)
        model = replace(model, decision_interval=0.0)
    relax = Relaxation.of(instance, model)
    m, n_groups = instance.num_robots, instance.num_groups
    tick, release = relax.tick, relax.release
    periodic = relax.periodic
    unit = math.floor(tick) if periodic else 1  # time units per tick in the objective, rounded down
    # Integer tick counts: exact for D > 0 (already whole), rounded down for D = 0.
    ticks = [np.floor(q + _EPS).astype(np.int64) for q in relax.ticks]
    first = [np.floor(q + _EPS).astype(np.int64) for q in relax.first_ticks]
    earliest = 0 if periodic else math.floor(release)
    horizon = earliest + int(sum(int(max(q[0], f[0])) for q, f in zip(ticks, first, strict=True))) + 1
    time_horizon = unit * horizon + math.ceil(release) + int(max(float(x.max()) for x in relax.delta)) + 1
    if time_horizon * n_groups > _CPSAT_MAX_HORIZON:
        raise ValueError(
            f"cp-sat: this instance's time horizon ({time_horizon:.3g} time units over {n_groups} groups) is too long "
            "for CP-SAT's integers (use the closed form alone)"
        )

    cp = cp_model.CpModel()
    assigned, freed, ends, intervals, demands = [], [], [], [], []
    for t in range(instance.num_tasks):
        start = cp.new_int_var(earliest, horizon, f"a{t}")
        free = cp.new_int_var(earliest, horizon, f"f{t}")
        end = cp.new_int_var(0, time_horizon, f"e{t}")
        choices = []
        for k in range(1, len(relax.delta[t]) + 1):
            chosen = cp.new_bool_var(f"k{t}_{k}")
            q, q0, d = int(ticks[t][k - 1]), int(first[t][k - 1]), relax.delta[t][k - 1]
            intervals.append(cp.new_optional_fixed_size_interval_var(start, q, chosen, f"i{t}_{k}"))
            demands.append(k)
            cp.add(free >= start + q).only_enforce_if(chosen)
            cp.add(free >= q0).only_enforce_if(chosen)
            cp.add(end >= unit * start + math.floor(d)).only_enforce_if(chosen)
            cp.add(end >= math.floor(release + d)).only_enforce_if(chosen)
            choices.append(chosen)
        cp.add_exactly_one(choices)
        assigned.append(start)
        freed.append(free)
        ends.append(end)
    cp.add_cumulative(intervals, demands, m)
    for u, v in instance.edge_index.T.tolist():
        cp.add(assigned[v] >= freed[u])

    paths = relax.critical_paths(instance)
    engaged, work = relax.robot_time()
    group_work = np.add.reduceat(work, instance.group_offsets[:-1])
    completion = []
    for g in range(n_groups):
        lo, hi = int(instance.group_offsets[g]), int(instance.group_offsets[g + 1])
        c = cp.new_int_var(math.floor(paths[g]), time_horizon, f"C{g}")
        for t in range(lo, hi):
            cp.add(c >= ends[t])
        completion.append(c)
    # Redundant constraints, each lowered by the rounding of C_g down to an integer (a schedule's image has
    # C_g = floor of its real completion).
    closed = float(sorted_completion_bounds(relax, instance).sum())
    cp.add(sum(completion) >= math.floor(closed) - n_groups)
    for g in range(n_groups):
        for h in range(g + 1, n_groups):
            low, high = sorted((group_work[g], group_work[h]))
            cp.add(completion[g] + completion[h] >= math.floor(2 * release + (2 * low + high) / m) - 2)
    cp.minimize(sum(completion))

    solver = cp_model.CpSolver()
    if deterministic:
        solver.parameters.max_deterministic_time = time_limit
    else:
        solver.parameters.max_time_in_seconds = time_limit
    solver.parameters.num_workers = int(workers)
    solver.parameters.interleave_search = bool(interleave)
    solver.parameters.random_seed = seed
    code = interruptible_solve(solver, cp)
    if code == cp_model.OPTIMAL:
        status: Status = "optimal"
    elif code == cp_model.FEASIBLE:
        status = "feasible"
    elif code == cp_model.UNKNOWN:
        status = "bound only"
    else:  # the relaxation always has a schedule; anything else is a modelling error
        raise RuntimeError(f"CP-SAT answered {solver.status_name(code)} on the relaxation")
    value = max(float(solver.best_objective_bound), 0.0) / n_groups
    schedule = float(solver.objective_value) / n_groups if status in ("optimal", "feasible") else None
    return Bound("cp-sat", value, status, schedule, time.perf_counter() - started)
