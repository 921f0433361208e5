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
use, by dynamic programming over ticks. It is exact over a relaxation of the group's DAG: each task keeps one
successor (the one on its longest path to a sink, so every critical path stays), which makes the DAG an in-forest
whose schedules decompose (a task's cost given the tick by which it must be done, summed over its predecessors).
Dropping edges only adds columns, so the bound stays a bound.

Valid at every iteration: the Lagrangian bound ``sum_g price_g(pi) - m * sum_j pi_j`` holds for any ``pi >= 0``
(each group's cheapest priced column is at most its column in an optimal schedule, whose robot use at each tick
sums to at most ``m``), so a run stopped early still returns a proven bound: the best over its iterations. The
duals are smoothed (Wentges) towards the best Lagrangian point.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.optimize import linprog

from mrta.core.events import robot_times
from mrta.core.state import PARAM
from mrta.execution import ExecutionModel
from mrta.instance import Instance

MAX_TICKS = 4096
"""The most decision ticks the bound spans (the incumbent's horizon): beyond, no bound is computed."""
FIRST_TICKS = 4
"""A group's first tick is priced exactly (its first tasks' travel counted) up to this tick; a schedule starting
later is priced with no travel at all, one pricing for every later start instead of one each."""
EPS = 1e-9
"""Relative slack of tick rounding: a time within it of a tick counts as on the tick (never later than the
simulator's clock), so the relaxation only ever rounds in the schedule's favour."""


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


@njit(cache=True)
def _ticks(t: float, interval: float) -> int:
    """The number of whole ticks from 0 to the first tick at or after ``t``."""
    return max(0, int(math.ceil(t / interval - EPS * max(1.0, t / interval))))


@njit(cache=True)
def _task_times(static, robots: int) -> tuple[np.ndarray, np.ndarray]:
    """Each robot's time per task and size, sorted (``inf``: no usable time), and the slowest robot's."""
    n = static.mean.shape[0]
    times = np.full((n, robots, robots), np.inf)
    slowest = np.full((n, robots), np.inf)
    out = np.empty(robots)
    for t in range(n):
        for k in range(1, robots + 1):
            mean = static.mean[t, k - 1]
            if not 0.0 < mean < math.inf:
                continue
            robot_times(static, t, k, mean, out)
            ok = True
            for i in range(k):
                if not 0.0 < out[i] < math.inf:
                    ok = False
            if not ok:
                continue
            times[t, k - 1, :k] = np.sort(out[:k])
            slowest[t, k - 1] = times[t, k - 1, k - 1]
    return times, slowest


@njit(cache=True)
def _slots(times_tk: np.ndarray, k: int, travel: float, interval: float, coalition: bool, out: np.ndarray) -> None:
    """How many ticks each of the ``k`` robots stays engaged from its assignment, into ``out[:k]``."""
    end = travel + times_tk[k - 1]
    for i in range(k):
        out[i] = _ticks(end if coalition else travel + times_tk[i], interval)


@njit(cache=True)
def _price_from(tasks, rpreds_ptr, rpreds, sinks, times, slowest, prefix, robots, first, travel_first, interval,
                coalition, horizon, deadline, arg_a, arg_k, h):  # fmt: skip
    """The cheapest schedule of one group whose first assignment is at tick ``first`` (its tasks there travelling
    ``travel_first``), as ``completion + pi-weighted use`` (``inf`` if none); fills the argmins ``arg_a``,
    ``arg_k`` (per task and tick by which it must be done) and returns the chosen sinks' ``(a, k)``."""
    n = tasks.size
    ticks = h.shape[1]
    h[:, :] = np.inf
    slots = np.empty(robots, dtype=np.int64)
    cand_c = np.empty(0)
    cand_v = np.empty(0)
    cand_s = np.empty(0, dtype=np.int64)
    cand_a = np.empty(0, dtype=np.int64)
    cand_k = np.empty(0, dtype=np.int64)
    count = 0
    is_sink = np.zeros(n, dtype=np.bool_)
    for s in sinks:
        is_sink[s] = True
    capacity = sinks.size * (horizon - first) * robots
    if capacity > 0:
        cand_c = np.empty(capacity)
        cand_v = np.empty(capacity)
        cand_s = np.empty(capacity, dtype=np.int64)
        cand_a = np.empty(capacity, dtype=np.int64)
        cand_k = np.empty(capacity, dtype=np.int64)
    for i in range(n):  # a topological order of the group
        t = tasks[i]
        best_at = np.full(ticks, np.inf)
        best_a = np.full(ticks, -1, dtype=np.int64)
        best_k = np.full(ticks, -1, dtype=np.int64)
        for a in range(first, horizon):
            base = 0.0
            for j in range(rpreds_ptr[i], rpreds_ptr[i + 1]):
                base += h[rpreds[j], a]
            if base == np.inf:
                continue
            travel = travel_first if a == first else 0.0
            for k in range(1, robots + 1):
                if slowest[t, k - 1] == np.inf:
                    continue
                completion = a * interval + travel + slowest[t, k - 1]
                if completion > deadline:
                    continue
                _slots(times[t, k - 1], k, travel, interval, coalition, slots)
                use = 0.0
                for r in range(k):
                    use += prefix[min(a + slots[r], prefix.size - 1)] - prefix[a]
                value = base + use
                if is_sink[i]:
                    cand_c[count], cand_v[count], cand_s[count] = completion, value, i
                    cand_a[count], cand_k[count] = a, k
                    count += 1
                else:
                    ready = min(a + _ticks(travel + slowest[t, k - 1], interval), ticks - 1)
                    if value < best_at[ready]:
                        best_at[ready], best_a[ready], best_k[ready] = value, a, k
        if not is_sink[i]:
            run, ra, rk = np.inf, -1, -1
            for e in range(ticks):
                if best_at[e] < run:
                    run, ra, rk = best_at[e], best_a[e], best_k[e]
                h[i, e], arg_a[i, e], arg_k[i, e] = run, ra, rk
    # every sink done by D: D plus each sink's cheapest way to be done by D, least over D
    order = np.argsort(cand_c[:count], kind="mergesort")
    per_sink = np.full(n, np.inf)
    per_a = np.full(n, -1, dtype=np.int64)
    per_k = np.full(n, -1, dtype=np.int64)
    best, chosen_a, chosen_k = np.inf, per_a.copy(), per_k.copy()
    for idx in order:
        s = cand_s[idx]
        if cand_v[idx] < per_sink[s]:
            per_sink[s], per_a[s], per_k[s] = cand_v[idx], cand_a[idx], cand_k[idx]
        total = cand_c[idx]
        for q in sinks:
            total += per_sink[q]
        if total < best:
            best, chosen_a, chosen_k = total, per_a.copy(), per_k.copy()
    return best, chosen_a, chosen_k


@njit(cache=True)
def _column(tasks, rpreds_ptr, rpreds, sinks, times, slowest, robots, first, travel_first, interval, coalition,
            arg_a, arg_k, sink_a, sink_k, columns_ticks):  # fmt: skip
    """The chosen schedule's completion and robot use per tick (each task's ``(a, k)`` read back from the
    argmins: a task is the relaxed predecessor of one task only, so each is chosen once)."""
    n = tasks.size
    a_of = np.full(n, -1, dtype=np.int64)
    k_of = np.full(n, -1, dtype=np.int64)
    for s in sinks:
        a_of[s], k_of[s] = sink_a[s], sink_k[s]
    for i in range(n - 1, -1, -1):  # successors before predecessors
        if a_of[i] < 0:
            continue
        for j in range(rpreds_ptr[i], rpreds_ptr[i + 1]):
            p = rpreds[j]
            a_of[p], k_of[p] = arg_a[p, a_of[i]], arg_k[p, a_of[i]]
    use = np.zeros(columns_ticks)
    completion = 0.0
    slots = np.empty(robots, dtype=np.int64)
    for i in range(n):
        a, k = a_of[i], k_of[i]
        t = tasks[i]
        travel = travel_first if a == first else 0.0
        completion = max(completion, a * interval + travel + slowest[t, k - 1])
        _slots(times[t, k - 1], k, travel, interval, coalition, slots)
        for r in range(k):
            for j in range(a, min(a + slots[r], columns_ticks)):
                use[j] += 1.0
    return completion, use


def _srpt_value(instance: Instance, model: ExecutionModel, seed) -> float:
    """``srpt``'s average completion in the episode: a schedule's, which bounds the ticks."""
    from mrta.schedulers import make_scheduler
    from mrta.sim import MRTAEnv

    env, scheduler = MRTAEnv(instance, model, record_schedule=False), make_scheduler("srpt")
    obs, _ = env.reset(seed=seed)
    scheduler.reset(instance, seed)
    while not env.done:
        obs, *_ = env.step(scheduler.act(obs))
    return env.result().average_completion


class _Group:
    """One group's relaxed DAG in a topological order: each task's predecessors that kept it as their successor."""

    def __init__(self, instance: Instance, g: int, slowest_min: np.ndarray):
        group = instance.groups[g]
        offset = int(instance.group_offsets[g])
        order = list(group.topological_order)
        position = {t: i for i, t in enumerate(order)}
        successors = [[] for _ in order]
        for u, v in group.edges:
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
        self.critical = max(tail.values())


def column_generation_bound(
    instance: Instance,
    model: ExecutionModel,
    seed=0,
    upper: float | None = None,
    rounds: int = 300,
    seconds: float = math.inf,
    smoothing: float = 0.5,
) -> ColumnGenerationBound | None:
    """The bound (module docstring) of episode ``seed`` of ``instance`` under ``model``, its draws known (noise-free
        when ``model`` is nominal). ``upper``: an average completion some schedule reaches (default: ``srpt``'s),
        which bounds the ticks. Stops after ``rounds`` of pricing or ``seconds`` (a budget of rounds gives the
    same bound on every machine); ``None`` where decisions are event-driven (no tick grid) or the horizon spans
    more than :data:`MAX_TICKS` ticks."""
    from mrta.sim import MRTAEnv

    started = time.perf_counter()
    env = MRTAEnv(instance, model, record_schedule=False)
    env.reset(seed=seed)
    _, static = env.core_state()
    interval = float(static.params[PARAM.decision_interval])
    if interval <= 0.0:
        return None
    if upper is None:
        upper = _srpt_value(instance, model, seed)
    m, n_groups = instance.num_robots, instance.num_groups
    coalition = bool(static.params[PARAM.coalition_release] != 0.0)
    depot, transfer = float(static.params[PARAM.depot_transfer_time]), float(static.params[PARAM.transfer_time])
    times, slowest = _task_times(static, m)
    slowest_min = slowest.min(axis=1)
    groups = [_Group(instance, g, slowest_min) for g in range(n_groups)]
    total_upper = upper * n_groups * (1 + 1e-9)
    criticals = np.array([g.critical + min(depot, transfer) for g in groups])
    deadlines = total_upper - (criticals.sum() - criticals)
    horizons = [_ticks(d, interval) + 1 for d in deadlines]
    ticks = max(horizons) + int(np.nanmax(np.where(np.isfinite(slowest), slowest, 0.0)) / interval) + 3
    if ticks > MAX_TICKS:
        return None
    # where a group's schedule may start: its first tick, exactly, for the first few ticks (its tasks there
    # travelling in from outside), then any tick from FIRST_TICKS on with no travel (which covers them all)
    starts = [[(f, depot if f == 0 else min(depot, transfer)) for f in range(min(FIRST_TICKS, h))]
              + ([(FIRST_TICKS, 0.0)] if h > FIRST_TICKS else []) for h in horizons]  # fmt: skip
    arg = [(np.full((g.tasks.size, ticks), -1, np.int64), np.full((g.tasks.size, ticks), -1, np.int64),
            np.empty((g.tasks.size, ticks))) for g in groups]  # fmt: skip

    def price(g: int, pi: np.ndarray) -> tuple[float, float, np.ndarray]:
        """Group ``g``'s cheapest column under ``pi``: its priced value, completion and use."""
        grp, (arg_a, arg_k, h) = groups[g], arg[g]
        prefix = np.concatenate(([0.0], np.cumsum(pi)))
        best, best_start = math.inf, (-1, 0.0)
        for first, travel in starts[g]:
            value, _, _ = _price_from(grp.tasks, grp.rpreds_ptr, grp.rpreds, grp.sinks, times, slowest, prefix, m,
                                      first, travel, interval, coalition, horizons[g], deadlines[g], arg_a, arg_k,
                                      h)  # fmt: skip
            if value < best:
                best, best_start = value, (first, travel)
        best_first, travel = best_start
        if best_first < 0:
            return math.inf, math.inf, np.zeros(ticks)
        value, sink_a, sink_k = _price_from(grp.tasks, grp.rpreds_ptr, grp.rpreds, grp.sinks, times, slowest,
                                            prefix, m, best_first, travel, interval, coalition, horizons[g],
                                            deadlines[g], arg_a, arg_k, h)  # fmt: skip
        completion, use = _column(grp.tasks, grp.rpreds_ptr, grp.rpreds, grp.sinks, times, slowest, m, best_first,
                                  travel, interval, coalition, arg_a, arg_k, sink_a, sink_k, ticks)  # fmt: skip
        return value, completion, use

    cost: list[float] = []
    use: list[np.ndarray] = []
    owner: list[int] = []
    big = total_upper * 10.0  # an artificial column per group keeps the first masters feasible
    for g in range(n_groups):
        cost.append(big)
        use.append(np.zeros(ticks))
        owner.append(g)
        _, completion, u = price(g, np.zeros(ticks))
        cost.append(completion)
        use.append(u)
        owner.append(g)
    best_bound, best_pi = -math.inf, np.zeros(ticks)
    master, converged, done = math.inf, False, 0
    for done in range(1, rounds + 1):  # noqa: B007 (the count is returned)
        a_ub = np.array(use).T
        a_eq = np.zeros((n_groups, len(cost)))
        a_eq[owner, np.arange(len(cost))] = 1.0
        lp = linprog(np.array(cost), A_ub=a_ub, b_ub=np.full(ticks, float(m)), A_eq=a_eq, b_eq=np.ones(n_groups),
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
            priced = [price(g, pi) for g in range(n_groups)]
            lagrangian = sum(p[0] for p in priced) - m * float(pi.sum())
            if lagrangian > best_bound:
                best_bound, best_pi = lagrangian, pi.copy()
            for g, (_, completion, u) in enumerate(priced):
                reduced = completion + float(pi_lp @ u) - mu[g]
                if reduced < -1e-9 * max(1.0, abs(mu[g])):
                    cost.append(completion)
                    use.append(u)
                    owner.append(g)
                    added += 1
            if added:
                break
        if not added:  # no column prices out at the LP's duals: the master's value is the bound
            converged = True
            break
        if best_bound >= master * (1 - 1e-9) or time.perf_counter() - started > seconds:
            converged = best_bound >= master * (1 - 1e-9)
            break
    return ColumnGenerationBound(best_bound / n_groups, master / n_groups, done, len(cost) - n_groups,
                                 time.perf_counter() - started, converged)  # fmt: skip
