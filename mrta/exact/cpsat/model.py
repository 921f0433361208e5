"""A CP-SAT model of one episode in the simulator's own semantics (our addition to the paper).

The simulator with periodic decisions (``decision_interval = D > 0``), written as constraints on whole ticks:

* a task ``u`` is assigned once, at a tick ``s_u``, to a coalition of ``k_u`` robots fixed then (``y[u, k]``,
  ``x[u, r]``); each robot is free at that tick, travels from where it is (0 within the task's group, the depot
  time from the depot, the transfer time from another group: its *class* at ``u``) and works its time;
* robot ``r``'s tasks form a route from the depot (a circuit per robot, ``AddCircuit``), so its class at ``u`` is
  the arc it came in by; with ``release="robot"`` it is free again at the first tick at or after its own end
  (``F[u, r]``), with ``release="coalition"`` when the task completes;
* the task completes when its last robot ends (the largest class in its coalition decides, noise-free), and its
  successors are executable from the first tick at or after that (``P_u``);
* **no idling**: at no tick does a robot stay free while a task is executable and unassigned (the simulator asks
  for actions until one of the two runs out), encoded per tick: either no task waits (``B_t`` false), or every
  robot is engaged (covered by one of its parts);
* objective: the sum of the groups' completion times (the mean times the number of groups), each the latest end
  of its tasks, in time units scaled by :data:`SCALE` and rounded down, so the model's value is never above the
  real one.

**What is relaxed.** ``Assign(task, k)`` takes the nearest free robots (same group, then the depot, then the
rest, ties by lower id) in the order a tick's actions are taken; the model instead chooses any free robots. So its
optimum is a lower bound on the simulator's; :mod:`mrta.exact.cpsat.replay` turns a solution into actions, choosing the
order of each tick's assignments so that the nearest-robot rule takes robots from the same places, and a solution
that replays to its own objective is a schedule of the simulator. That is how a value becomes an optimum, never by
the model alone.

Noise-free only: under noise the hindsight bound is the branch and bound's (:func:`mrta.exact.solve.hindsight`).

The horizon: every start is at most ``(UB - sum of the other groups' critical paths) / D`` for a schedule whose
objective is at most ``UB`` (an incumbent's, say), so no schedule as good as the incumbent is cut off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mrta.core.events import next_tick
from mrta.execution import ExecutionModel
from mrta.instance import Instance

SCALE = 1000
"""Time units are multiplied by this and rounded down in the objective: values are exact to ``1 / SCALE``."""

SAME, DEPOT, OTHER = 0, 1, 2
"""A robot's class at a task: where it travels from (the task's group, the depot, another group)."""
CLASSES = (SAME, DEPOT, OTHER)


def ticks_until(offset: float, interval: float) -> int:
    """Whole ticks from an assignment tick until the first tick at or after ``offset`` time units later, as the
    simulator's clock rounds (:func:`mrta.core.events.next_tick`: a time within its resolution of a tick is that
    tick)."""
    return int(round(next_tick(offset, interval) / interval))


@dataclass(frozen=True, eq=False)
class Durations:
    """Per task, coalition size and slot, the time each robot works: ``times[t, k - 1, j]`` for slot
    ``j < k`` (``nan`` where a size is unusable). Noise-free: every slot of a ``(t, k)`` has the same time."""

    times: np.ndarray

    @classmethod
    def nominal(cls, instance: Instance, model: ExecutionModel) -> Durations:
        from mrta.core.tables import nominal_tables

        table = nominal_tables(instance, model.duration).times
        m = instance.num_robots
        times = np.repeat(table[:, :, None], m, axis=2)
        times[:, np.arange(m)[:, None] < np.arange(m)[None, :]] = np.nan  # slots j >= k do not exist
        return cls(times)

    @property
    def equal_slots(self) -> bool:
        """Whether every slot of each ``(t, k)`` has the same time (the noise-free case, which the model solves
        exactly)."""
        first = self.times[:, :, :1]
        valid = ~np.isnan(self.times)
        return bool(np.all((self.times == first) | ~valid))

    def sizes(self, task: int) -> list[int]:
        """The usable coalition sizes of ``task``."""
        row = self.times[task]
        return [k for k in range(1, row.shape[0] + 1) if np.all(np.isfinite(row[k - 1, :k])) and row[k - 1, 0] > 0]


@dataclass
class EpisodeModel:
    """The CP-SAT model of one instance and its variables (what the solver, the hint and the replay read)."""

    instance: Instance
    model: ExecutionModel
    durations: Durations
    horizon: int
    """The last tick a task may be assigned at."""
    cp: object
    start: list = field(default_factory=list)
    size: list = field(default_factory=list)
    """``size[u][k]``: the literal of ``u``'s coalition size ``k`` (a dict per task)."""
    member: list = field(default_factory=list)
    """``member[u][r]``: robot ``r`` is in ``u``'s coalition."""
    arcs: list = field(default_factory=list)
    """``arcs[r][(v, w)]``: robot ``r`` goes from node ``v`` to node ``w`` (node 0 the depot, task ``u`` node
    ``u + 1``)."""
    completion: list = field(default_factory=list)
    """Per group, its completion time scaled by :data:`SCALE`, rounded down."""


def _ancestors(instance: Instance) -> list[set[int]]:
    out: list[set[int]] = [set() for _ in range(instance.num_tasks)]
    for offset, group in zip(instance.group_offsets[:-1], instance.groups, strict=True):
        for t in group.topological_order:
            for p in group.predecessors[t]:
                out[offset + t] |= out[offset + p] | {int(offset + p)}
    return out


def earliest_ticks(instance: Instance, model: ExecutionModel, durations: Durations) -> np.ndarray:
    """A lower bound on each task's assignment tick: its predecessors' chains at their fastest."""
    interval = model.decision_interval
    out = np.zeros(instance.num_tasks, dtype=np.int64)
    for offset, group in zip(instance.group_offsets[:-1], instance.groups, strict=True):
        for t in group.topological_order:
            u = int(offset + t)
            for p in group.predecessors[t]:
                q = int(offset + p)
                fastest = min(ticks_until(float(np.nanmax(durations.times[q, k - 1, :k])), interval)
                              for k in durations.sizes(q))  # fmt: skip
                out[u] = max(out[u], out[q] + fastest)
    return out


def build_model(
    instance: Instance,
    model: ExecutionModel,
    durations: Durations,
    upper_bound: float,
    group_lower_bounds: np.ndarray,
    cuts: tuple[tuple[float, tuple[int, ...]], ...] = (),
) -> EpisodeModel:
    """The CP-SAT model (module docstring) of ``instance`` under ``model``'s travel, release and ticks with the
    robots' ``durations``; only schedules with a sum of group completions at most ``upper_bound`` (time units)
    are kept, and ``group_lower_bounds`` (per group, valid for every schedule) set the horizon; each of ``cuts``,
    ``(value, groups)``, says that the sum of those groups' completions is at least ``value`` in every schedule."""
    from ortools.sat.python import cp_model

    interval = float(model.decision_interval)
    if not interval > 0:
        raise ValueError("the exact model needs periodic decisions (decision_interval > 0)")
    per_robot = model.release == "robot"
    travel = (0.0, float(model.depot_transfer_time), float(model.transfer_time))
    n_tasks, n_robots, n_groups = instance.num_tasks, instance.num_robots, instance.num_groups
    groups = instance.task_group
    times = durations.times
    if not durations.equal_slots:
        raise ValueError("the CP-SAT model takes noise-free durations only (under noise: mrta.exact.solve.hindsight)")
    slack = float(upper_bound) - (float(np.sum(group_lower_bounds)) - np.asarray(group_lower_bounds, float))
    horizon = int(math.floor(float(slack.max()) / interval + 1e-9))
    earliest = earliest_ticks(instance, model, durations)
    ancestors = _ancestors(instance)
    tick_unit = math.floor(SCALE * interval + 1e-9)  # scaled time units per tick; whole for the project's intervals
    # Per task, its longest possible part (the farthest travel, the slowest slot): what bounds its ticks.
    longest = [max(travel) + float(np.nanmax(times[u])) for u in range(n_tasks)]
    last_tick = [horizon + ticks_until(longest[u], interval) for u in range(n_tasks)]

    cp = cp_model.CpModel()
    em = EpisodeModel(instance, model, durations, horizon, cp)
    sizes = [durations.sizes(u) for u in range(n_tasks)]

    # --- per task: tick, size, members, completion ----------------------------------------------------------------
    ready_tick, end_scaled = [], []
    for u in range(n_tasks):
        s = cp.new_int_var(int(min(earliest[u], horizon)), horizon, f"s{u}")
        y = {k: cp.new_bool_var(f"y{u}_{k}") for k in sizes[u]}
        cp.add_exactly_one(y.values())
        x = [cp.new_bool_var(f"x{u}_{r}") for r in range(n_robots)]
        cp.add(sum(x) == sum(k * lit for k, lit in y.items()))
        em.start.append(s)
        em.size.append(y)
        em.member.append(x)
        ready_tick.append(cp.new_int_var(0, last_tick[u], f"P{u}"))
        end_scaled.append(cp.new_int_var(0, tick_unit * horizon + math.floor(SCALE * longest[u]) + 1, f"E{u}"))

    # --- per robot: a route from the depot --------------------------------------------------------------------------
    arriving = [[{c: [] for c in CLASSES} for _ in range(n_robots)] for _ in range(n_tasks)]
    for r in range(n_robots):
        arcs = {(0, 0): cp.new_bool_var(f"unused{r}")}
        for u in range(n_tasks):
            arcs[(u + 1, u + 1)] = em.member[u][r].Not()
            lit = cp.new_bool_var(f"a{r}_d_{u}")
            arcs[(0, u + 1)] = lit
            arriving[u][r][DEPOT].append(lit)
            arcs[(u + 1, 0)] = cp.new_bool_var(f"a{r}_{u}_d")
        for v in range(n_tasks):
            for w in range(n_tasks):
                if v == w or w in ancestors[v]:  # a robot cannot go to a task that had to end before
                    continue
                lit = cp.new_bool_var(f"a{r}_{v}_{w}")
                arcs[(v + 1, w + 1)] = lit
                arriving[w][r][SAME if groups[v] == groups[w] else OTHER].append(lit)
        cp.add_circuit([(v, w, lit) for (v, w), lit in arcs.items()])
        em.arcs.append(arcs)
    # Robots are interchangeable (all start at the depot): order them by their first task.
    firsts = [sum((u + 1) * em.arcs[r][(0, u + 1)] for u in range(n_tasks)) for r in range(n_robots)]
    for r in range(n_robots - 1):
        cp.add(firsts[r] <= firsts[r + 1])

    # --- classes, free ticks, completion -----------------------------------------------------------------------------
    free_tick = [[None] * n_robots for _ in range(n_tasks)]
    for u in range(n_tasks):
        s, y = em.start[u], em.size[u]
        cls = []
        for r in range(n_robots):
            lits = {c: cp.new_bool_var(f"c{u}_{r}_{c}") for c in CLASSES}
            for c in CLASSES:
                cp.add(lits[c] == sum(arriving[u][r][c]))
            cp.add(sum(lits.values()) == em.member[u][r])
            cls.append(lits)
        for r in range(n_robots):
            free_tick[u][r] = cp.new_int_var(0, last_tick[u], f"F{u}_{r}")
        # The largest class among the members decides the completion.
        top = {c: cp.new_bool_var(f"m{u}_{c}") for c in CLASSES}
        cp.add_exactly_one(top.values())
        any_other = [cls[r][OTHER] for r in range(n_robots)]
        any_depot = [cls[r][DEPOT] for r in range(n_robots)]
        cp.add_max_equality(top[OTHER], any_other)
        for lit in any_depot:
            cp.add_bool_or([top[DEPOT], top[OTHER]]).only_enforce_if(lit)
        cp.add_bool_or(any_depot).only_enforce_if(top[DEPOT])
        for k, yk in y.items():
            work = float(times[u, k - 1, 0])
            # Redundant, one literal each (what the linear relaxation reads): no travel is shorter than none,
            # and no work starts before the depot's travel.
            cp.add(ready_tick[u] >= s + ticks_until(work, interval)).only_enforce_if(yk)
            cp.add(end_scaled[u] >= tick_unit * s + math.floor(SCALE * work)).only_enforce_if(yk)
            cp.add(end_scaled[u] >= math.floor(SCALE * (travel[DEPOT] + work))).only_enforce_if(yk)
            cp.add(ready_tick[u] >= ticks_until(travel[DEPOT] + work, interval)).only_enforce_if(yk)
            for c in CLASSES:
                offset = travel[c] + work
                ticks = ticks_until(offset, interval)
                cp.add(ready_tick[u] == s + ticks).only_enforce_if([yk, top[c]])
                cp.add(end_scaled[u] == tick_unit * s + math.floor(SCALE * offset)).only_enforce_if([yk, top[c]])
                if per_robot:
                    for r in range(n_robots):
                        cp.add(free_tick[u][r] == s + ticks).only_enforce_if([yk, cls[r][c]])
        if not per_robot:
            for r in range(n_robots):
                cp.add(free_tick[u][r] == ready_tick[u]).only_enforce_if(em.member[u][r])

    # --- redundant: each robot's parts never overlap; at most m robots are engaged at once -----------------------
    for r in range(n_robots):
        parts = []
        for u in range(n_tasks):
            length = cp.new_int_var(1, last_tick[u] + 1, f"l{u}_{r}")
            cp.add(length == free_tick[u][r] - em.start[u]).only_enforce_if(em.member[u][r])
            parts.append(cp.new_optional_interval_var(em.start[u], length, free_tick[u][r], em.member[u][r],
                                                      f"part{u}_{r}"))  # fmt: skip
        cp.add_no_overlap(parts)
    engaged, demands = [], []
    for u in range(n_tasks):
        for k, yk in em.size[u].items():
            shortest = min(ticks_until(travel[c] + float(np.nanmin(times[u, k - 1, :k])), interval) for c in CLASSES)
            engaged.append(cp.new_optional_fixed_size_interval_var(em.start[u], shortest, yk, f"eng{u}_{k}"))
            demands.append(k)
    cp.add_cumulative(engaged, demands, n_robots)

    # --- a robot's next task starts once it is free ---------------------------------------------------------------
    for r in range(n_robots):
        for (v, w), lit in em.arcs[r].items():
            if v == 0 or w == 0 or v == w:
                continue
            cp.add(em.start[w - 1] >= free_tick[v - 1][r]).only_enforce_if(lit)

    # --- precedence and the objective -------------------------------------------------------------------------------
    for u, v in instance.edge_index.T.tolist():
        cp.add(em.start[v] >= ready_tick[u])
    top_end = tick_unit * horizon + SCALE * (max(travel) + float(np.nanmax(times))) + 1
    for g in range(n_groups):
        lo, hi = int(instance.group_offsets[g]), int(instance.group_offsets[g + 1])
        c = cp.new_int_var(math.floor(SCALE * float(group_lower_bounds[g])), int(top_end), f"C{g}")
        for u in range(lo, hi):
            if not instance.groups[g].successors[u - lo]:
                cp.add(c >= end_scaled[u])
        em.completion.append(c)
    cp.add(sum(em.completion) <= math.ceil(SCALE * float(upper_bound)))
    for cut, groups_in_cut in cuts:
        cp.add(sum(em.completion[g] for g in groups_in_cut) >= math.floor(SCALE * cut) - len(groups_in_cut))
    cp.minimize(sum(em.completion))

    _no_idling(cp, em, ready_tick, free_tick, earliest)
    return em


def _no_idling(cp, em: EpisodeModel, ready_tick, free_tick, earliest) -> None:
    """At every tick up to the horizon: no task waits (``B`` false: each task assigned by then, or some
    predecessor not ready), or every robot is engaged by a part assigned by then that frees it later."""
    instance = em.instance
    n_tasks, n_robots = instance.num_tasks, instance.num_robots
    preds = [[] for _ in range(n_tasks)]
    for u, v in instance.edge_index.T.tolist():
        preds[v].append(u)
    assigned_by: list[dict[int, object]] = [{} for _ in range(n_tasks)]

    def started(u: int, tick: int):
        """A literal that implies ``s_u <= tick`` (created once per task and tick)."""
        if tick not in assigned_by[u]:
            lit = cp.new_bool_var(f"le{u}_{tick}")
            cp.add(em.start[u] <= tick).only_enforce_if(lit)
            cp.add(em.start[u] >= tick + 1).only_enforce_if(lit.Not())
            assigned_by[u][tick] = lit
        return assigned_by[u][tick]

    for tick in range(em.horizon + 1):
        waiting = cp.new_bool_var(f"B{tick}")
        late: dict[int, object] = {}
        for u in range(n_tasks):
            if earliest[u] > tick:
                continue  # not executable yet in any schedule
            clause = [waiting, started(u, tick)]
            for p in preds[u]:
                if p not in late:
                    late[p] = cp.new_bool_var(f"late{p}_{tick}")
                    cp.add(ready_tick[p] >= tick + 1).only_enforce_if(late[p])
                clause.append(late[p])
            cp.add_bool_or(clause)
        for r in range(n_robots):
            covers = []
            for u in range(n_tasks):
                if earliest[u] > tick:
                    continue
                cover = cp.new_bool_var(f"cov{u}_{r}_{tick}")
                cp.add_implication(cover, em.member[u][r])
                cp.add_implication(cover, started(u, tick))
                cp.add(free_tick[u][r] >= tick + 1).only_enforce_if(cover)
                covers.append(cover)
            cp.add_bool_or(covers).only_enforce_if(waiting) if covers else cp.add(waiting == 0)
