"""A column-generation bound (Dantzig-Wolfe over group schedules) on an episode's least sum of group completions.

The decomposition of van den Akker, Hoogeveen & van de Velde (Oper. Res. 1999) for ``Pm || sum w_j C_j``, with a
column per *task group*: a schedule of its tasks, each an assignment tick ``a`` and a coalition size ``k``, with
its completion ``C`` and its use of robots at every decision tick. The master problem takes one schedule per
group (convexity) with at most ``m`` robots engaged at every tick, and minimizes the sum of completions; HiGHS
solves its LP (``scipy.optimize.linprog``).

What a column obeys, each a consequence of the simulator's rules from the episode's first state (every robot at
the depot), so every simulator schedule's groups are columns or dominated by columns:

* a task is assigned at a decision tick ``a`` (the interval ``Delta > 0``); its robots travel, then work their
  times (the episode's: noise-free, or realized in hindsight), and it completes when its slowest robot does;
* a task is assigned no earlier than the first tick at or after each predecessor's completion;
* a robot is engaged from its assignment to the tick at or after its part ends (its coalition's end under the
  coalition rule): it counts against ``m`` at each tick in between;
* travel: the robots of the tasks a group gets at its first tick come from outside it (the depot's time at tick
  0, where every robot is; the shorter of the depot's and a transfer later); later tasks may travel nothing (and
  a group first served after :data:`FIRST_TICKS` ticks is given no travel at all);
* a group completes no later than the incumbent's sum less every other group's critical path (no optimal
  schedule has a group finish later), which bounds the ticks.

Pricing, per group and per tick duals ``pi >= 0``: the cheapest schedule by completion plus ``pi``-weighted robot
use, by dynamic programming over ticks, in two phases:

* the relaxation (:mod:`mrta.bounds.pricing`), fast: exact over a relaxed DAG (each task keeps one successor, the
  one on its longest path to a sink, so the DAG is an in-forest whose schedules decompose) with no limit on the
  robots one group engages at a tick (its branches run side by side). Dropping edges and the limit only adds
  columns, so the bound stays a bound;
* then, with ``exact_states > 0``, where it applies (noise-free, :mod:`mrta.bounds.group_dp`), the exact program:
  every DAG edge and at most ``m`` robots a tick, so every column is a schedule the group could run alone. The
  relaxed columns of those groups leave the master then (they would hold it below the bound); the first exact
  pricing, at the relaxation's best duals, already lifts the bound (each group's price can only rise), and srpt's
  schedule of each group is the program's first incumbent. It costs far more than the relaxation (what it gains
  and costs on the benchmark: ``mrta exact colgen SCALE --exact-states N``).

From any other state of an episode (:func:`bound_from_state`) the same master and relaxed pricing run over the
tasks not yet started, with the state's releases, running tasks and engaged robots (its docstring says which):
what the branch and bound could use at its nodes (:mod:`mrta.exact.node_colgen` measures whether that pays).

Valid at every iteration: the Lagrangian bound ``sum_g price_g(pi) - sum_j pi_j m_j`` holds for any ``pi >= 0``
(each group's cheapest priced column is at most its column in an optimal schedule, whose robot use at each tick
sums to at most ``m_j``, the robots not engaged already: ``m`` from a reset), so a run stopped early still
returns a proven bound: the best over its iterations. The duals are smoothed (Wentges) towards the best
Lagrangian point.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from mrta.bounds.from_state import state_terms
from mrta.bounds.group_dp import MAX_RUNNING, MAX_TASKS, price_group
from mrta.bounds.pricing import column_use, price_from, relaxed_schedule, task_times, ticks_at
from mrta.core.state import PARAM
from mrta.execution import ExecutionModel
from mrta.instance import Instance
from mrta.observation import EpisodeResult

MAX_TICKS = 4096
"""The most decision ticks the bound spans (the incumbent's horizon): beyond, no bound is computed."""
FIRST_TICKS = 4
"""A group's first tick is priced exactly (its first tasks' travel counted) up to this tick; a schedule starting
later is priced with no travel at all, one pricing for every later start instead of one each."""


@dataclass(frozen=True)
class ColumnGenerationBound:
    """The bound and how it was found."""

    bound: float
    """A proven lower bound on the average group completion (the best Lagrangian bound of the iterations)."""
    master: float
    """The restricted master LP's last value (an average; the bound it converges to from above)."""
    rounds: int
    """Pricing rounds (master LPs) taken."""
    columns: int
    seconds: float
    converged: bool
    """Whether pricing found no column of negative reduced cost (the bound then equals the master's value)."""


def _srpt_episode(instance: Instance, model: ExecutionModel, seed) -> EpisodeResult:
    """``srpt``'s episode: a schedule, whose average completion bounds the ticks and whose groups' parts seed
    the exact pricing."""
    from mrta.schedulers import make_scheduler
    from mrta.sim import MRTAEnv

    env, scheduler = MRTAEnv(instance, model), make_scheduler("srpt")
    obs, _ = env.reset(seed=seed)
    scheduler.reset(instance, seed)
    while not env.done:
        obs, *_ = env.step(scheduler.act(obs))
    return env.result()


def _assignments(result: EpisodeResult, tasks: np.ndarray, interval: float) -> tuple[np.ndarray, np.ndarray]:
    """Each of ``tasks``' assignment tick and coalition size in an episode's schedule."""
    tick = {p.task: round(p.transfer_start / interval) for p in result.schedule}
    size = np.bincount([p.task for p in result.schedule], minlength=int(tasks.max()) + 1)
    return np.array([tick[int(t)] for t in tasks], np.int64), size[tasks].astype(np.int64)


class _Group:
    """One group's relaxed DAG in a topological order: each task's predecessors that kept it as their successor."""

    def __init__(self, instance: Instance, g: int, slowest_min: np.ndarray, left: np.ndarray):
        group = instance.groups[g]
        offset = int(instance.group_offsets[g])
        order = [t for t in group.topological_order if left[offset + t]]  # the tasks not yet started
        position = {t: i for i, t in enumerate(order)}
        successors = {t: [] for t in order}
        for u, v in group.edges:
            if u in position and v in position:
                successors[u].append(v)
        tail = {}
        for t in reversed(order):  # the longest path of fastest times to a sink, the task included
            tail[t] = slowest_min[offset + t] + max((tail[s] for s in successors[t]), default=0.0)
        kept = {t: max(successors[t], key=lambda s: tail[s]) for t in order if successors[t]}
        preds = [[position[p] for p in order if kept.get(p) == t] for t in order]
        self.tasks = np.array([offset + t for t in order], dtype=np.int64)
        self.rpreds_ptr = np.zeros(len(order) + 1, dtype=np.int64)
        self.rpreds_ptr[1:] = np.cumsum([len(p) for p in preds])
        self.rpreds = np.array([p for ps in preds for p in ps], dtype=np.int64)
        self.sinks = np.array([position[t] for t in order if not successors[t]], dtype=np.int64)
        self.critical = max(tail.values(), default=0.0)


def _exact_tables(instance: Instance, g: int, grp: _Group, times, slowest, travels, interval: float):
    """The exact program's arrays for group ``g`` (:func:`mrta.bounds.group_dp.price_group`), or ``None`` where
    it does not apply: more tasks or robots than it takes, or a coalition's robots taking different times."""
    n, m = grp.tasks.size, times.shape[1]
    if n > MAX_TASKS or m > MAX_RUNNING:
        return None
    chosen = times[grp.tasks]
    finite = np.isfinite(slowest[grp.tasks])
    for k in range(1, m + 1):
        rows = chosen[:, k - 1, :k][finite[:, k - 1]]
        if rows.size and not np.all(rows == rows[:, -1:]):
            return None
    position = {int(t): i for i, t in enumerate(grp.tasks - int(instance.group_offsets[g]))}
    pred_mask = np.zeros(n, np.int64)
    for u, v in instance.groups[g].edges:
        pred_mask[position[v]] |= 1 << position[u]
    offset = slowest[grp.tasks][:, :, None] + travels[None, None, :]
    span = np.full(offset.shape, -1, np.int64)
    for index in zip(*np.nonzero(np.isfinite(offset)), strict=True):
        span[index] = ticks_at(float(offset[index]), interval)
    if span.max() >= MAX_TICKS:  # a done tick must fit its 13 bits of a state's key, horizon and span together
        return None
    least = np.min(offset, axis=(1, 2))  # over sizes and travel classes: a bound whatever the classes
    tail = np.zeros(n)
    for i in range(n - 1, -1, -1):  # a topological order: successors first
        after = [tail[j] for j in range(n) if pred_mask[j] >> i & 1]
        tail[i] = least[i] + max(after, default=0.0)
    return pred_mask, span, np.where(np.isfinite(offset), offset, math.inf), tail


def column_generation_bound(
    instance: Instance,
    model: ExecutionModel,
    seed=0,
    upper: float | None = None,
    rounds: int = 300,
    seconds: float = math.inf,
    smoothing: float = 0.5,
    exact_states: int = 0,
) -> ColumnGenerationBound | None:
    """The bound (module docstring) of episode ``seed`` of ``instance`` under ``model``, its draws known (noise-free
    when ``model`` is nominal). ``upper``: an average completion some schedule reaches (default: ``srpt``'s),
    which bounds the ticks. Stops after ``rounds`` of pricing (both phases) or ``seconds`` (a budget of rounds
    gives the same bound on every machine). ``exact_states``: the most states a tick of the exact pricing holds
    (0: the relaxation alone; a pricing that needs more falls back on the relaxation). ``None`` where decisions
    are event-driven (no tick grid) or the horizon spans more than :data:`MAX_TICKS` ticks."""
    from mrta.sim import MRTAEnv

    started = time.perf_counter()
    env = MRTAEnv(instance, model, record_schedule=False)
    env.reset(seed=seed)
    if env.core_state()[1].params[PARAM.decision_interval] <= 0.0:
        return None
    rule = _srpt_episode(instance, model, seed)
    return _bound(env, rule.average_completion if upper is None else upper, rule, rounds, seconds, smoothing,
                  exact_states, started)  # fmt: skip


def bound_from_state(env, upper: float, rounds: int = 300, seconds: float = math.inf, smoothing: float = 0.5
                     ) -> ColumnGenerationBound | None:  # fmt: skip
    """The relaxed bound from the state an ``MRTAEnv`` is in (which it leaves as it is), on the average over
    every group of the episode's completions: the finished groups' own, and for the others one column each over
    the tasks not yet started. A task is assigned no earlier than the current tick and the tick at or after each
    running predecessor's end; a group completes no earlier than its running tasks; the robots still engaged
    count against ``m`` at each tick until the tick at or after their parts end (their coalition's end under the
    coalition rule); a group with a robot in it travels nothing, another's first tasks the least trip any robot
    has to it (then the shorter of that and a transfer). Each is a consequence of the simulator's rules from that
    state. ``upper``: an average completion some continuation reaches (the bound is then of every continuation
    that beats it). ``None`` as :func:`column_generation_bound`."""
    started = time.perf_counter()
    if env.core_state()[1].params[PARAM.decision_interval] <= 0.0:
        return None
    return _bound(env, upper, None, rounds, seconds, smoothing, 0, started)


def _bound(env, upper: float, rule: EpisodeResult | None, rounds: int, seconds: float, smoothing: float,
           exact_states: int, started: float) -> ColumnGenerationBound | None:  # fmt: skip
    """The column generation from ``env``'s state (``rule``: srpt's episode from a reset, whose groups seed the
    columns and the exact pricing; ``None`` from any other state, which is priced relaxed)."""
    instance = env.instance
    s, static = env.core_state()
    interval = float(static.params[PARAM.decision_interval])
    m, n_all = instance.num_robots, instance.num_groups
    coalition = bool(static.params[PARAM.coalition_release] != 0.0)
    depot, transfer_time = float(static.params[PARAM.depot_transfer_time]), float(static.params[PARAM.transfer_time])
    times, slowest = task_times(static, m)
    slowest_min = slowest.min(axis=1)
    left, release, floor, finished, trip, inside, engaged, t0 = state_terms(s, static, interval, n_all)
    done_sum = float(s.group_completion[finished].sum())
    open_groups = [g for g in range(n_all) if not finished[g]]
    groups = [_Group(instance, g, slowest_min, left) for g in open_groups]
    n_groups = len(groups)
    if n_groups == 0:
        return ColumnGenerationBound(done_sum / n_all, done_sum / n_all, 0, 0, time.perf_counter() - started, True)
    releases = [release[g.tasks] for g in groups]
    floors = np.array([floor[g] for g in open_groups])
    total_upper = upper * n_all * (1 + 1e-9) - done_sum
    # a least completion per group: its critical path from its first tick (or its running tasks' end)
    first_trip = np.where(inside[open_groups], 0.0, np.minimum(trip[open_groups], transfer_time))
    criticals = np.array([max(fl, t0 * interval + g.critical + tr) for g, fl, tr in zip(groups, floors, first_trip,
                                                                                      strict=True)])  # fmt: skip
    deadlines = total_upper - (criticals.sum() - criticals)
    horizons = [ticks_at(d, interval) + 1 for d in deadlines]
    ticks = max(horizons) + int(np.nanmax(np.where(np.isfinite(slowest), slowest, 0.0)) / interval) + 3
    if ticks > MAX_TICKS:
        return None
    # the robots still engaged leave the rest of m at each tick
    capacity = np.full(ticks, float(m))
    for end in engaged:
        capacity[t0 : min(end, ticks)] -= 1.0

    def first_travel(i: int, first: int) -> float:
        """The trip of the tasks group ``open_groups[i]`` gets at its first tick ``first``: none with a robot in
        it, else the least any robot has at the current tick, then the shorter of that and a transfer."""
        g = open_groups[i]
        return 0.0 if inside[g] else trip[g] if first == t0 else min(trip[g], transfer_time)

    # where a group's schedule may start: its first tick, exactly, for the first few ticks (its tasks there
    # travelling in from outside), then any tick from FIRST_TICKS on with no travel (which covers them all); a
    # group a robot is in travels nothing
    starts = [[(t0, 0.0)] if inside[open_groups[i]] else
              [(t0 + f, first_travel(i, t0 + f)) for f in range(min(FIRST_TICKS, h - t0))]
              + ([(t0 + FIRST_TICKS, 0.0)] if h > t0 + FIRST_TICKS else [])
              for i, h in enumerate(horizons)]  # fmt: skip
    arg = [(np.full((g.tasks.size, ticks), -1, np.int64), np.full((g.tasks.size, ticks), -1, np.int64),
            np.empty((g.tasks.size, ticks))) for g in groups]  # fmt: skip
    travels = np.array([0.0, depot, min(depot, transfer_time)])  # the exact program's travel classes
    exact = [_exact_tables(instance, g, grp, times, slowest, travels, interval) if exact_states and rule else None
             for g, grp in zip(open_groups, groups, strict=True)]  # fmt: skip
    found: list[list[tuple[float, np.ndarray]]] = [[] for _ in groups]  # each group's exact columns

    def column(g: int, a_of: np.ndarray, k_of: np.ndarray, first: int, travel: float) -> tuple[float, np.ndarray]:
        """The completion and robots engaged per tick of group ``g``'s tasks assigned at ``a_of`` with ``k_of``
        robots, those at tick ``first`` travelling ``travel``."""
        tasks = groups[g].tasks
        moved = np.where(a_of == first, travel, 0.0)
        completion = max(floors[g], float(np.max(a_of * interval + moved + slowest[tasks, k_of - 1])))
        return completion, column_use(tasks, times, m, a_of, k_of, first, travel, interval, coalition, ticks)

    def schedule(g: int, a_of: np.ndarray, k_of: np.ndarray) -> tuple[float, np.ndarray]:
        """A schedule group ``g`` runs (``a_of``, ``k_of``): its column, its first tick's tasks travelling in."""
        first = int(a_of.min())
        return column(g, a_of, k_of, first, first_travel(g, first))

    def price(g: int, pi: np.ndarray, exactly: bool) -> tuple[float, float, np.ndarray]:
        """Group ``g``'s cheapest column under ``pi``: its priced value (a lower bound on it, by the relaxation,
        unless ``exactly`` and the exact program applies), completion and use."""
        grp, (arg_a, arg_k, h) = groups[g], arg[g]
        if grp.tasks.size == 0:  # only running tasks left: their end, engaging no robot beyond theirs
            return floors[g], floors[g], np.zeros(ticks)
        prefix = np.concatenate(([0.0], np.cumsum(pi)))
        if exactly and exact[g] is not None:
            # the best exact column so far bounds the search: only a cheaper schedule is looked for
            upper, incumbent = math.inf, None
            for completion, use in found[g]:
                if completion + float(pi @ use) < upper:
                    upper, incumbent = completion + float(pi @ use), (completion, use)
            a_of, k_of = np.full(grp.tasks.size, -1, np.int16), np.full(grp.tasks.size, -1, np.int16)
            value = price_group(*exact[g], prefix, m, horizons[g], deadlines[g], interval, upper, exact_states, a_of,
                                k_of)  # fmt: skip
            if value == math.inf:  # nothing cheaper than the incumbent (if any): it is the least
                return (upper, *incumbent) if incumbent else (math.inf, math.inf, np.zeros(ticks))
            if not math.isnan(value):
                completion, use = schedule(g, a_of.astype(np.int64), k_of.astype(np.int64))
                found[g].append((completion, use))
                return value, completion, use
        best, best_start = math.inf, (-1, 0.0)
        for first, travel in starts[g]:
            value, _, _ = price_from(grp.tasks, grp.rpreds_ptr, grp.rpreds, grp.sinks, times, slowest, prefix, m,
                                     first, travel, interval, coalition, horizons[g], deadlines[g], arg_a, arg_k,
                                     h, releases[g], floors[g])  # fmt: skip
            if value < best:
                best, best_start = value, (first, travel)
        best_first, travel = best_start
        if best_first < 0:
            return math.inf, math.inf, np.zeros(ticks)
        value, sink_a, sink_k = price_from(grp.tasks, grp.rpreds_ptr, grp.rpreds, grp.sinks, times, slowest,
                                           prefix, m, best_first, travel, interval, coalition, horizons[g],
                                           deadlines[g], arg_a, arg_k, h, releases[g], floors[g])  # fmt: skip
        a_of, k_of = relaxed_schedule(grp.rpreds_ptr, grp.rpreds, grp.sinks, arg_a, arg_k, sink_a, sink_k)
        return value, *column(g, a_of, k_of, best_first, travel)

    # first the relaxation's columns until they price out, then, where the exact program applies, its columns
    # alone: a relaxed column is no schedule the group could run, and would hold the master below the bound
    cost: list[float] = []
    use: list[np.ndarray] = []
    owner: list[int] = []
    relaxed: list[bool] = []
    big = total_upper * 10.0  # an artificial column per group keeps the first masters feasible

    def add(g: int, completion: float, u: np.ndarray, is_relaxed: bool) -> None:
        cost.append(completion)
        use.append(u)
        owner.append(g)
        relaxed.append(is_relaxed)

    def held(pi: np.ndarray) -> float:
        """The duals' weight of the robots the master may engage (``m`` a tick from a reset, as always summed)."""
        return m * float(pi.sum()) if engaged.size == 0 else float(pi @ capacity)

    exact_phase = False
    for g in range(n_groups):
        add(g, big, np.zeros(ticks), False)
        add(g, *price(g, np.zeros(ticks), exact_phase)[1:], True)
        if rule is not None:
            # srpt's schedule of the group: a column the group runs in a real schedule, the exact pricing's first
            # incumbent (the program's rules only ever round a schedule's times in its favour)
            found[g].append(schedule(g, *_assignments(rule, groups[g].tasks, interval)))
            add(g, *found[g][0], False)
    best_bound, best_pi = -math.inf, np.zeros(ticks)
    master, converged, done = math.inf, False, 0
    for done in range(1, rounds + 1):  # noqa: B007 (the count is returned)
        a_ub = np.array(use).T
        a_eq = np.zeros((n_groups, len(cost)))
        a_eq[owner, np.arange(len(cost))] = 1.0
        lp = linprog(np.array(cost), A_ub=a_ub, b_ub=capacity, A_eq=a_eq, b_eq=np.ones(n_groups),
                     bounds=(0, None), method="highs")  # fmt: skip
        if lp.status != 0:
            break
        master = float(lp.fun)
        pi_lp = np.maximum(-lp.ineqlin.marginals, 0.0)
        mu = lp.eqlin.marginals
        added = 0
        # the smoothed point first (Wentges); where its columns price out, the LP's own duals, which decide
        points = (
            [pi_lp]
            if best_bound == -math.inf or smoothing == 0
            else [smoothing * best_pi + (1 - smoothing) * pi_lp, pi_lp]
        )
        for pi in points:
            priced = [price(g, pi, exact_phase) for g in range(n_groups)]
            lagrangian = sum(p[0] for p in priced) - held(pi)
            if lagrangian > best_bound:
                best_bound, best_pi = lagrangian, pi.copy()
            for g, (_, completion, u) in enumerate(priced):
                reduced = completion + float(pi_lp @ u) - mu[g]
                if reduced < -1e-9 * max(1.0, abs(mu[g])):
                    add(g, completion, u, not (exact_phase and exact[g] is not None))
                    added += 1
            if added:
                break
        ended = not added or best_bound >= master * (1 - 1e-9)
        if ended and not exact_phase and any(e is not None for e in exact):
            exact_phase = True
            keep = [j for j in range(len(cost)) if not (relaxed[j] and exact[owner[j]] is not None)]
            cost, use, owner, relaxed = ([x[j] for j in keep] for x in (cost, use, owner, relaxed))
            priced = [price(g, best_pi, True) for g in range(n_groups)]  # no cheaper than relaxed: the bound rises
            best_bound = max(best_bound, sum(p[0] for p in priced) - held(best_pi))
            for g, (_, completion, u) in enumerate(priced):
                if exact[g] is not None:
                    add(g, completion, u, False)
            continue
        if ended:  # no column prices out at the LP's duals: the master's value is the bound
            converged = True
            break
        if time.perf_counter() - started > seconds:
            break
    return ColumnGenerationBound((done_sum + best_bound) / n_all, (done_sum + master) / n_all, done,
                                 len(cost) - n_groups, time.perf_counter() - started, converged)  # fmt: skip
