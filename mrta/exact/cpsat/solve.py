"""The CP-SAT formulation of the noise-free problem (:mod:`mrta.exact.cpsat.model`) solved, as a second, independent
method beside the branch and bound of :mod:`mrta.exact.search`.

CP-SAT with a fixed number of workers, interleaved, and a limit in deterministic seconds, so that a solve gives
the same answer on every machine. Its solution becomes a schedule only through :func:`mrta.exact.cpsat.replay.replay`;
its status is ``optimal`` only when CP-SAT proved it and the solution replayed to the same objective. The tests
check it against brute force and against the branch and bound on tiny instances; on the 3x3 benchmark it proves
much less than the search in far more time (``docs/exact.md``), which is why the protocol uses the search.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from mrta.bounds.relaxation import Relaxation, closed_form_bound, interruptible_solve
from mrta.exact.cpsat.model import SCALE, Durations, EpisodeModel, build_model
from mrta.exact.cpsat.replay import Assignment, assignments_of, replay
from mrta.exact.solve import Status, incumbents
from mrta.execution import ExecutionModel
from mrta.instance import Instance
from mrta.observation import EpisodeResult


@dataclass(frozen=True)
class CpSatResult:
    """One instance solved by CP-SAT."""

    status: Status
    objective: float
    """The best schedule's average group completion time, replayed in the simulator."""
    bound: float
    """The best lower bound on the average group completion time."""
    seconds: float
    """Wall time of the whole solve (incumbents, model, search, replay)."""
    schedule: tuple[Assignment, ...] = field(repr=False)
    """The best schedule."""
    source: str
    """Where the best schedule came from: ``cp-sat`` or an incumbent's method."""
    solver_status: str
    """CP-SAT's own answer (``OPTIMAL``, ``FEASIBLE``, ``UNKNOWN``)."""
    replayed: bool
    """Whether CP-SAT's last solution replayed to its own objective (false: the model chose robots the
    simulator's rule does not take, so its value was only a bound)."""
    exact_bound: float
    """CP-SAT's proven bound on the exact model (average completion)."""
    relaxation_bound: float
    """:func:`mrta.bounds.cpsat_bound`'s (the closed form's where the exact model was proven optimal)."""
    closed_form: float
    """:func:`mrta.bounds.closed_form_bound`'s."""

    @property
    def gap(self) -> float:
        """``(objective - bound) / objective``."""
        return (self.objective - self.bound) / self.objective


def _hint(em: EpisodeModel, result: EpisodeResult, interval: float) -> None:
    """Hint a simulator schedule to CP-SAT: ticks, sizes, members and routes, the robots renamed in the order of
    their first tasks (the model's symmetry breaking)."""
    cp = em.cp
    routes: dict[int, list[int]] = {}
    ticks: dict[int, int] = {}
    for part in sorted(result.schedule, key=lambda p: (p.transfer_start, p.task)):
        routes.setdefault(part.robot, []).append(part.task)
        ticks[part.task] = int(round(part.transfer_start / interval))
    for t, tick in ticks.items():
        cp.add_hint(em.start[t], tick)
    sizes = {t: sum(1 for r in routes.values() if t in r) for t in range(em.instance.num_tasks)}
    for t, k in sizes.items():
        for size, lit in em.size[t].items():
            cp.add_hint(lit, size == k)
    unused = [[] for _ in range(len(em.arcs) - len(routes))]  # first: the model orders unused robots first
    ordered = unused + sorted(routes.values(), key=lambda route: route[0])
    for r, arcs in enumerate(em.arcs):
        route = ordered[r]
        for u in range(em.instance.num_tasks):
            cp.add_hint(em.member[u][r], u in route)
        nodes = [0] + [u + 1 for u in route] + [0]
        used = set(zip(nodes[:-1], nodes[1:], strict=True)) if route else {(0, 0)}
        for arc, lit in arcs.items():
            if arc[0] != arc[1] or arc[0] == 0:  # a member's self-loop is hinted through its member literal
                cp.add_hint(lit, arc in used)


@dataclass(frozen=True)
class CpSatSettings:
    """CP-SAT's settings under the protocol: fixed, stated, and the same for every instance."""

    time_limit: float = 20.0
    """CP-SAT's *deterministic* seconds for each of the two models (the exact one, then the relaxation of
    :func:`mrta.bounds.cpsat_bound`): the same search on every machine, whatever its speed."""
    workers: int = 8
    """CP-SAT's workers, interleaved in one thread (``interleave_search``), which keeps the search deterministic
    with a portfolio of strategies (its lower-bound workers among them)."""
    seed: int = 0
    rollout: bool = True
    """Whether the rollout search's schedule is an incumbent (the compiled rules' always are)."""

    def to_dict(self) -> dict:
        return {"time_limit": self.time_limit, "workers": self.workers, "seed": self.seed, "rollout": self.rollout}


def _solver(settings: CpSatSettings, log: bool):
    from ortools.sat.python import cp_model

    solver = cp_model.CpSolver()
    params = solver.parameters
    params.max_deterministic_time = float(settings.time_limit)
    params.num_workers = int(settings.workers)
    params.interleave_search = settings.workers > 1
    params.random_seed = int(settings.seed)
    params.log_search_progress = log
    params.log_to_stdout = log
    return solver


def solve_cp_sat(
    instance: Instance,
    model: ExecutionModel | None = None,
    settings: CpSatSettings = CpSatSettings(),
    log: bool = False,
) -> CpSatResult:
    """Solve ``instance`` noise-free (``model`` made nominal) under the protocol (module docstring)."""
    from ortools.sat.python import cp_model

    from mrta.bounds import cpsat_bound

    started = time.perf_counter()
    model = (model if model is not None else ExecutionModel()).nominal()
    found = incumbents(instance, model, settings.rollout)
    best_name = min(found, key=lambda n: found[n].average_completion)
    best = found[best_name]
    best_schedule = assignments_of(instance, model, best)
    n_groups = instance.num_groups
    closed = closed_form_bound(instance, model).value
    group_bounds = Relaxation.of(instance, model).critical_paths(instance)
    durations = Durations.nominal(instance, model)
    em = build_model(instance, model, durations, best.average_completion * n_groups, group_bounds,
                     completion_cuts(instance, model))  # fmt: skip
    _hint(em, best, model.decision_interval)

    solver = _solver(settings, log)
    code = interruptible_solve(solver, em.cp)
    if code == cp_model.INFEASIBLE or code == cp_model.MODEL_INVALID:
        raise RuntimeError(f"the exact model answered {solver.status_name(code)}: the incumbent should be feasible")
    exact_bound = max(float(solver.best_objective_bound), 0.0) / SCALE / n_groups
    objective, schedule, source, replayed = best.average_completion, best_schedule, best_name, False
    if code in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        solution = solution_assignments(em, solver)
        episode = replay(instance, model, solution)
        value = episode.result.average_completion
        model_value = solver.objective_value / SCALE / n_groups
        replayed = episode.matched and abs(value - model_value) <= 1.0 / SCALE + 1e-9 * value
        if value < objective - 1e-9 * objective:
            objective = value
            schedule = assignments_of(instance, model, episode.result)
            source = "cp-sat"
    proven = code == cp_model.OPTIMAL and (replayed or objective <= exact_bound + 1.0 / SCALE)
    relaxation = closed
    if not proven:
        relaxed = cpsat_bound(
            instance, model, settings.time_limit, settings.workers, settings.seed, interleave=settings.workers > 1
        )
        relaxation = relaxed.value
    bound = objective if proven else min(max(closed, exact_bound, relaxation), objective)
    status: Status = "optimal" if proven else ("feasible" if bound > closed + 1e-9 * closed else "unknown")
    return CpSatResult(status, objective, bound, time.perf_counter() - started, tuple(schedule), source,
                       solver.status_name(code), replayed, exact_bound, relaxation, closed)  # fmt: skip


def completion_cuts(instance: Instance, model: ExecutionModel) -> tuple[tuple[float, tuple[int, ...]], ...]:
    """Valid cuts on sums of group completions: the closed form's on all groups, and on every pair (the pair's
    own closed form: the two groups alone)."""
    from mrta.bounds.relaxation import sorted_completion_bounds

    relax = Relaxation.of(instance, model)
    out = [(float(sorted_completion_bounds(relax, instance).sum()), tuple(range(instance.num_groups)))]
    for g in range(instance.num_groups):
        for h in range(g + 1, instance.num_groups):
            pair = Instance(instance.num_robots, (instance.groups[g], instance.groups[h]))
            out.append((float(sorted_completion_bounds(Relaxation.of(pair, model), pair).sum()), (g, h)))
    return tuple(out)


def solution_assignments(em: EpisodeModel, solver) -> list[Assignment]:
    """CP-SAT's solution as assignments: each robot's route followed from the depot gives its origins."""
    instance = em.instance
    groups = instance.task_group
    origins: dict[int, list[int]] = {u: [] for u in range(instance.num_tasks)}
    for arcs in em.arcs:
        nxt = {v: w for (v, w), lit in arcs.items() if v != w and solver.boolean_value(lit)}
        node, where = 0, -1
        while node in nxt and nxt[node] != 0:
            node = nxt[node]
            origins[node - 1].append(where)
            where = int(groups[node - 1])
    out = []
    for u in range(instance.num_tasks):
        k = next(k for k, lit in em.size[u].items() if solver.boolean_value(lit))
        out.append(Assignment(int(solver.value(em.start[u])), u, k, tuple(sorted(origins[u]))))
    return sorted(out, key=lambda a: (a.tick, a.task))


__all__ = ["CpSatResult", "CpSatSettings", "completion_cuts", "solution_assignments",
           "solve_cp_sat"]  # fmt: skip
