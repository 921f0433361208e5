"""Solving one instance exactly, and one episode in hindsight: incumbents, the branch and bound, the status.

The protocol of PyJobShop's benchmark, with a node budget instead of a time limit: per instance the status, the
best objective, the best lower bound, the nodes searched and the wall time. A budget of nodes gives the same
answer on every machine (the wall time is measured and written beside it). A status is

* ``optimal``: the search ended within its budget, or a bound reached its best schedule, so that schedule is
  optimal (to a relative :data:`mrta.exact.search.TOLERANCE`);
* ``feasible``: the budget ran out, with a bound above the closed form;
* ``unknown``: the budget ran out with no bound above the closed form.

The search starts from the best of the incumbents (the compiled rules' noise-free schedules and, unless turned
off, the rollout search's), so its schedule is never worse than theirs; the bound is the largest of the search's,
the column-generation bound's at the root (:mod:`mrta.bounds.colgen`, with a budget of pricing rounds, not
seconds, so that it is the same on every machine) and :func:`mrta.bounds.closed_form_bound`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Literal

from mrta.bounds import closed_form_bound
from mrta.exact.penalty import PenaltyWeights
from mrta.exact.search import DEPTH_FIRST_SHARE, TOLERANCE, SearchResult, Seed, branch_and_bound
from mrta.execution import ExecutionModel
from mrta.instance import Instance
from mrta.observation import Assign, EpisodeResult

Status = Literal["optimal", "feasible", "unknown"]
INCUMBENT_RULES = ("srpt", "cpath", "mininterfere", "gch")
"""The compiled rules whose schedules are incumbents."""
Action = tuple[int, int]
"""``(task, robots)``: an ``Assign`` of the simulator."""


@dataclass(frozen=True)
class SolverSettings:
    """The protocol's settings: fixed, stated, and the same for every instance of a benchmark file."""

    nodes: int = 2_000_000
    """The branch and bound's budget of searched nodes: the same search on every machine, whatever its speed."""
    rollout: bool = True
    """Whether the rollout search's schedule is an incumbent (the compiled rules' always are)."""
    colgen_rounds: int = 300
    """The column-generation bound's budget of pricing rounds (0: not computed)."""
    depth_first: float = DEPTH_FIRST_SHARE
    """The share of the budget searched depth first (the rest best first, which keeps every node it expands in
    memory: a large budget gives it a smaller share)."""

    def to_dict(self) -> dict:
        return {"nodes": self.nodes, "rollout": self.rollout, "depth_first_share": self.depth_first,
                "colgen_rounds": self.colgen_rounds}  # fmt: skip


@dataclass(frozen=True)
class ExactResult:
    """One instance solved under the protocol."""

    status: Status
    objective: float
    """The best schedule's average group completion time."""
    bound: float
    """The best lower bound on the average group completion time (the objective when ``optimal``)."""
    seconds: float
    """Wall time of the whole solve (incumbents and search)."""
    nodes: int
    """Nodes the search took."""
    source: str
    """Where the best schedule came from: ``search`` or an incumbent's method."""
    incumbent: float
    """The best incumbent's average completion (the search's starting point)."""
    closed_form: float
    """:func:`mrta.bounds.closed_form_bound`'s."""
    actions: tuple[Action, ...] = field(repr=False)
    """The best schedule, as the actions ``MRTAEnv`` takes in order."""
    colgen: RootBound | None = None
    """The column-generation bound at the root (``None``: not computed, or decisions event-driven)."""

    @property
    def gap(self) -> float:
        """``(objective - bound) / objective``."""
        return (self.objective - self.bound) / self.objective


def actions_of(result: EpisodeResult) -> tuple[Action, ...]:
    """A recorded episode's actions in the order taken (the schedule's parts are logged as assigned, a
    coalition's parts one after another)."""
    out: list[list[int]] = []
    for part in result.schedule:
        if out and out[-1][0] == part.task:
            out[-1][1] += 1
        else:
            out.append([part.task, 1])
    return tuple((t, k) for t, k in out)


def play(instance: Instance, model: ExecutionModel, actions, seed: Seed = 0) -> EpisodeResult:
    """Episode ``seed`` under ``model`` with ``actions`` taken in order (a ``ValueError`` if one is refused)."""
    from mrta.sim import MRTAEnv

    env = MRTAEnv(instance, model)
    env.reset(seed=seed)
    for task, k in actions:
        if env.done:
            raise ValueError("the episode ended before the last action")
        env.step(Assign(int(task), int(k)))
    if not env.done:
        raise ValueError("the actions end before the episode does")
    return env.result()


def incumbents(
    instance: Instance, model: ExecutionModel, rollout: bool = True, seed: Seed = 0
) -> dict[str, EpisodeResult]:
    """The compiled rules' schedules (and the rollout search's) in episode ``seed`` under ``model``, by method."""
    from mrta.evaluate import run_episode
    from mrta.schedulers import make_scheduler

    names = INCUMBENT_RULES + (("rollout",) if rollout else ())
    return {name: run_episode(instance, make_scheduler(name), model, seed=seed)[0] for name in names}


@dataclass(frozen=True)
class RootBound:
    """The column-generation bound of an instance or episode (:func:`mrta.bounds.colgen.column_generation_bound`)."""

    bound: float
    master: float
    rounds: int
    converged: bool
    seconds: float


def _best_incumbent(instance: Instance, model: ExecutionModel, settings: SolverSettings, seed: Seed
                    ) -> tuple[str, EpisodeResult]:  # fmt: skip
    """The incumbent of least average completion (:func:`incumbents`) and its name."""
    found = incumbents(instance, model, settings.rollout, seed)
    name = min(found, key=lambda n: found[n].average_completion)
    return name, found[name]


def _search_from_incumbents(
    instance: Instance, model: ExecutionModel, settings: SolverSettings, seed: Seed
) -> tuple[SearchResult, str, float, RootBound | None]:
    from mrta.bounds.colgen import column_generation_bound

    name, best = _best_incumbent(instance, model, settings, seed)
    upper = best.average_completion
    root = None
    if settings.colgen_rounds > 0:
        cg = column_generation_bound(instance, model, seed, upper, rounds=settings.colgen_rounds)
        if cg is not None:
            root = RootBound(cg.bound, cg.master, cg.rounds, cg.converged, cg.seconds)
    result = branch_and_bound(instance, model, seed, (upper, actions_of(best)), settings.nodes, settings.depth_first)
    return result, "search" if result.objective < upper else name, upper, root


def _status_and_bound(result: SearchResult, others: list[float], closed: float) -> tuple[Status, float, bool]:
    """The status, the best bound (capped at the objective) and whether the objective is proven optimal: by the
    search's end, or by a bound that reaches it."""
    bound = max([result.bound, *others])
    proven = result.proven or bound >= result.objective * (1 - TOLERANCE)
    bound = result.objective if proven else min(bound, result.objective)
    status: Status = "optimal" if proven else ("feasible" if bound > closed * (1 + 1e-12) else "unknown")
    return status, bound, proven


def solve(instance: Instance, model: ExecutionModel | None = None, settings: SolverSettings = SolverSettings()
          ) -> ExactResult:  # fmt: skip
    """Solve ``instance`` noise-free (``model`` made nominal) under the protocol (module docstring)."""
    started = time.perf_counter()
    model = (model if model is not None else ExecutionModel()).nominal()
    result, source, upper, root = _search_from_incumbents(instance, model, settings, 0)
    closed = closed_form_bound(instance, model).value
    status, bound, _ = _status_and_bound(result, [closed] + ([root.bound] if root else []), closed)
    return ExactResult(status, result.objective, bound, time.perf_counter() - started, result.nodes, source, upper,
                       closed, result.actions, root)  # fmt: skip


@dataclass(frozen=True)
class Hindsight:
    """One episode searched with its durations known in advance."""

    value: float
    """The best schedule's average completion in the episode (the clairvoyant optimum when ``proven``)."""
    bound: float
    """A lower bound on every scheduler's average completion in the episode."""
    proven: bool
    nodes: int
    seconds: float
    colgen: RootBound | None = None
    """The column-generation bound of the episode's realized times (``None``: not computed)."""
    actions: tuple[Action, ...] = field(default=(), repr=False)
    """The best schedule found knowing the draws (it is this episode's only)."""


def hindsight(
    instance: Instance, model: ExecutionModel | None = None, seed: Seed = 0, settings: SolverSettings = SolverSettings()
) -> Hindsight:
    """The episode ``MRTAEnv.reset(seed)`` draws under ``model``'s noise, searched with every draw known (as no
    scheduler knows them): its bound holds for every scheduler in that episode, the clairvoyant ones included. The
    evaluation harness's episode ``s`` of a set's ``i``-th instance is ``seed=mrta.evaluate.episode_seed(s, i)``."""
    started = time.perf_counter()
    model = model if model is not None else ExecutionModel()
    result, _, _, root = _search_from_incumbents(instance, model, settings, seed)
    _, bound, proven = _status_and_bound(result, [root.bound] if root else [], 0.0)
    return Hindsight(result.objective, bound, proven, result.nodes, time.perf_counter() - started, root,
                     result.actions)  # fmt: skip


def penalized_hindsight(instance: Instance, model: ExecutionModel | None = None, seed: Seed = 0,
                        settings: SolverSettings = SolverSettings(), weights: PenaltyWeights = PenaltyWeights()
                        ) -> Hindsight:  # fmt: skip
    """:func:`hindsight` with each action charged for the luck of its draws (:mod:`mrta.exact.penalty`, with
    ``weights``): ``value`` and ``bound`` are of the average completion plus the charges over the groups. Its
    ``bound`` holds in expectation, not in each episode: the mean over episodes is a lower bound on the expected
    average completion of every scheduler that does not know the future. The search starts from the best rule's
    (or the rollout search's) schedule."""
    started = time.perf_counter()
    model = model if model is not None else ExecutionModel()
    _, best = _best_incumbent(instance, model, settings, seed)
    upper = (best.average_completion, actions_of(best))
    result = branch_and_bound(instance, model, seed, upper, settings.nodes, settings.depth_first, penalty=weights)
    return Hindsight(result.objective, result.bound, result.proven, result.nodes, time.perf_counter() - started,
                     None, result.actions)  # fmt: skip


__all__ = ["ExactResult", "Hindsight", "INCUMBENT_RULES", "RootBound", "SolverSettings", "actions_of", "hindsight",
           "incumbents", "penalized_hindsight", "play", "solve"]  # fmt: skip
