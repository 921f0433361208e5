"""Observation -> PyG graph: the state the policy network reads.

Only unfinished tasks enter the graph. The unfinished tasks of a DAG are closed
under successors (a task cannot start before its predecessors end), so every
kept task keeps all its successors and its level (longest path to a sink) is the
one computed once per instance: levels never need recomputing as tasks finish.
Finished groups vanish with their tasks, as in the paper's state transition.

Node features are the paper's ``(w1, w2, q)`` divided by fixed constants:
workloads by :data:`WORKLOAD_SCALE` (the paper's largest workload, so they lie in
``[0, 1]`` for its instances) and robot counts by :data:`ROBOT_SCALE`.

Given the instance's :class:`~mrta.nominal.NominalTables`, :func:`encode` adds the
*decision features* of the extended policy (our addition): per task
:data:`DECISION_FEATURES`, and per task the nominal time of every coalition size
relative to one robot's (``coalition_time``). They change as time passes for tasks
that have not started (a group's remaining work shrinks while another of its tasks
runs), so they enter the heads only, never the task-level message passing, whose
incremental evaluation (:class:`~mrta.nn.policy.UnstartedEmbeddings`) needs an
unstarted task's input to stay as it was.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import torch
from torch_geometric.data import Batch, Data

from mrta.instance import Instance
from mrta.nominal import NominalTables, group_critical_path, group_remaining_work
from mrta.schedulers.priority import ShortestRemainingWork, coalition_sizes
from mrta.sim import DONE, EXECUTABLE, Observation

WORKLOAD_SCALE = 10_000.0
ROBOT_SCALE = 10.0
GROUP_WORK_SCALE = 100_000.0
"""Scale of a group's remaining work (about ten tasks of the paper's largest workload)."""

DECISION_FEATURES = (
    "tail",  # longest path of one-robot nominal times from the task to a sink of its group, itself included
    "group_work",  # the group's remaining one-robot work (the key of srpt)
    "group_work_above_least",  # ... minus the least among the groups with an executable task
    "group_path",  # the group's remaining critical path (the key of cpath)
    "group_path_above_least",  # ... minus the least among the groups with an executable task
    "free_here",  # free robots standing at the task's group (no transfer needed)
    "any_free_here",  # 1 if there is at least one
    "group_busy",  # robots engaged in the task's group
    "group_executable",  # executable tasks in the task's group
    "srpt_first",  # 1 for the task srpt would start now
    "srpt_rank",  # its place in srpt's priority order, 0 (first) to 1 (last; also every non-executable task)
    "srpt_robots",  # the robots srpt's coalition plan gives it now (0 if not executable)
)
"""Per-task inputs of the extended policy's heads, all from the observation and the nominal model.

The last three (from :data:`ADVICE_START` on) are the advice of the strongest classical rule,
``srpt`` (a deterministic function of the observation): with them the network can start from the
rule and learn where to depart from it, the idea of residual policy learning (Silver et al. 2018;
Johannink et al. 2019)."""

ADVICE_START = DECISION_FEATURES.index("srpt_first")
"""Where the rule's advice begins in :data:`DECISION_FEATURES` (a network without advice reads the columns before)."""

GLOBAL_FEATURES = (
    "free",  # free robots
    "free_share",  # free robots over all robots
    "executable",  # executable tasks
    "spare",  # free robots minus executable tasks (robots that would idle with one robot per task)
    "open_groups_share",  # unfinished groups over all groups
    "time",  # elapsed time over GROUP_WORK_SCALE
)
"""Per-state inputs of the extended policy's heads."""


class SchedulingState(Data):
    """One observation as a graph. Task-level fields: ``x``, ``level``, ``task_group``
    (index into this graph's unfinished groups), ``executable``, ``task_id`` (global id
    in the instance), with the nominal tables also ``decision_x`` and ``coalition_time``. Group-level
    fields: ``group_busy``, ``group_id``. Graph-level: ``num_robots``, ``free_robots``, with the nominal
    tables also ``global_x``."""

    def __inc__(self, key: str, value, *args, **kwargs):
        if key == "task_group":
            return int(self.group_busy.numel())
        if key in ("task_id", "group_id"):
            return 0
        return super().__inc__(key, value, *args, **kwargs)


def encode(obs: Observation, tables: NominalTables | None = None) -> SchedulingState:
    """The graph of one observation's unfinished tasks; with ``tables`` (the nominal tables of its
    instance and model), also the extended policy's decision features."""
    return SchedulingState(**state_fields(obs, tables))


def encode_single(obs: Observation, tables: NominalTables | None = None) -> GraphBatch:
    """``single(encode(obs, tables))`` without building the PyG ``Data`` (the per-decision path)."""
    return single(state_fields(obs, tables))


def state_fields(obs: Observation, tables: NominalTables | None = None) -> dict:
    """The fields of :func:`encode`'s state, by name."""
    inst = obs.instance
    keep = obs.task_state != DONE
    kept = np.flatnonzero(keep)
    new_id = np.cumsum(keep) - 1
    edges = inst.edge_index
    edges = new_id[edges[:, keep[edges[0]] & keep[edges[1]]]]
    open_groups = np.flatnonzero(~obs.group_done)
    task_group = np.searchsorted(open_groups, inst.task_group[kept])
    extra = {} if tables is None else decision_features(obs, tables, kept, open_groups)
    return dict(
        x=scaled_features(obs.task_features()[kept]),
        edge_index=torch.from_numpy(edges.reshape(2, -1)),
        level=torch.from_numpy(inst.task_levels[kept]),
        task_group=torch.from_numpy(task_group),
        executable=torch.from_numpy(obs.task_state[kept] == EXECUTABLE),
        task_id=torch.from_numpy(kept),
        group_busy=torch.from_numpy(obs.group_busy[open_groups]),
        group_id=torch.from_numpy(open_groups),
        num_robots=torch.full((1,), inst.num_robots),  # torch.full: a third of torch.tensor's time
        free_robots=torch.full((1,), obs.num_free),
        num_nodes=len(kept),
        **extra,
    )


_SRPT = ShortestRemainingWork()


def srpt_advice(obs: Observation, tables: NominalTables) -> np.ndarray:
    """Per task of the instance: srpt's priority position (0 first; -1 if not executable), that position over the
    number of executable tasks (1 if not executable), and the robots its coalition plan gives the task."""
    order = _SRPT.ordered_with_tables(obs, tables)
    robots = coalition_sizes(order, obs.num_free, tables, _SRPT.min_marginal_speedup)
    out = np.zeros((obs.instance.num_tasks, 3))
    out[:, 0] = -1
    out[:, 1] = 1.0
    out[order, 0] = np.arange(len(order))
    out[order, 1] = np.arange(len(order)) / max(1, len(order))
    out[order, 2] = robots
    return out


def decision_features(obs: Observation, tables: NominalTables, kept: np.ndarray, open_groups: np.ndarray) -> dict:
    """``decision_x`` (:data:`DECISION_FEATURES` of the kept tasks), ``coalition_time`` (their
    ``delta(d, k) / delta(d, 1)`` for ``k = 1..num_robots``) and ``global_x`` (:data:`GLOBAL_FEATURES`)."""
    inst = obs.instance
    group = inst.task_group
    work = group_remaining_work(obs, tables)
    path = group_critical_path(obs, tables)
    executable = obs.task_state == EXECUTABLE
    exec_per_group = np.bincount(group[executable], minlength=inst.num_groups)
    ready = exec_per_group > 0
    least_work = work[ready].min() if ready.any() else 0.0
    least_path = path[ready].min() if ready.any() else 0.0
    at = obs.free_robot_location
    free_here = np.bincount(at[at >= 0], minlength=inst.num_groups)
    # The group-level columns per group, then gathered per task (one gather instead of eight).
    per_group = np.stack(
        [
            work / GROUP_WORK_SCALE,
            (work - least_work) / WORKLOAD_SCALE,
            path / WORKLOAD_SCALE,
            (path - least_path) / WORKLOAD_SCALE,
            free_here / ROBOT_SCALE,
            free_here > 0,
            obs.group_busy / ROBOT_SCALE,
            exec_per_group / ROBOT_SCALE,
        ],
        axis=1,
    )
    advice = srpt_advice(obs, tables)[kept]
    per_task = np.concatenate(
        [
            (tables.tail[kept] / WORKLOAD_SCALE)[:, None],
            per_group[group[kept]],
            advice[:, :1] == 0,
            advice[:, 1:2],
            advice[:, 2:] / ROBOT_SCALE,
        ],
        axis=1,
        dtype=np.float32,
    )
    num_exec = int(executable.sum())
    state = np.array(
        [
            obs.num_free / ROBOT_SCALE,
            obs.num_free / inst.num_robots,
            num_exec / ROBOT_SCALE,
            (obs.num_free - num_exec) / ROBOT_SCALE,
            len(open_groups) / inst.num_groups,
            obs.time / GROUP_WORK_SCALE,
        ]
    )
    return {
        "decision_x": torch.from_numpy(per_task),
        "coalition_time": torch.from_numpy((tables.times[kept] / tables.solo[kept, None]).astype(np.float32)),
        "global_x": torch.from_numpy(state.astype(np.float32)).unsqueeze(0),
    }


def scaled_features(features: np.ndarray) -> torch.Tensor:
    """Unscaled ``(w1, w2, q)`` rows as the network's input features."""
    scale = np.array([WORKLOAD_SCALE, WORKLOAD_SCALE, ROBOT_SCALE])
    return torch.from_numpy((features / scale).astype(np.float32))


def initial_features(instance: Instance) -> torch.Tensor:
    """The features of every task of ``instance`` before any starts, ``(num_tasks, 3)``: those of an
    unstarted task, whatever the state, since only starting changes ``w1`` and ``q``."""
    w = instance.workloads
    return scaled_features(np.stack([w, w, np.zeros_like(w)], axis=1))


class GraphBatch(NamedTuple):
    """Several states as one graph, the view the policy network reads (task-, group- and graph-level tensors)."""

    x: torch.Tensor
    edge_index: torch.Tensor
    level: torch.Tensor
    task_group: torch.Tensor
    """Index of each task's group among all groups of the batch."""
    executable: torch.Tensor
    task_id: torch.Tensor
    group_busy: torch.Tensor
    num_robots: torch.Tensor
    batch: torch.Tensor
    """Graph of each task."""
    ptr: torch.Tensor
    """Offsets of each graph's tasks, ``(num_graphs + 1,)``."""
    group_graph: torch.Tensor
    """Graph of each group."""
    num_graphs: int
    free_robots: torch.Tensor | None = None
    """Free robots per graph."""
    decision_x: torch.Tensor | None = None
    """Per task, the :data:`DECISION_FEATURES` (extended policy only)."""
    coalition_time: torch.Tensor | None = None
    """Per task, ``delta(d, k) / delta(d, 1)`` for ``k = 1..num_robots`` (extended policy only)."""
    global_x: torch.Tensor | None = None
    """Per graph, the :data:`GLOBAL_FEATURES` (extended policy only)."""
    known: torch.Tensor | None = None
    """Embeddings of the level-0 tasks from an earlier pass (see :class:`TaskAttentionConv`); ``None``: the
    level-0 tasks are the sinks."""
    known_score: torch.Tensor | None = None
    """With ``known``: the level-0 tasks' attention scores in their group's pooling (``AttentionPooling.members``)."""
    known_value: torch.Tensor | None = None
    """With ``known``: the level-0 tasks' ``MLP_5`` outputs in their group's pooling."""


def collate(states: Sequence[SchedulingState | dict]) -> GraphBatch:
    """Many observations (states, or their :func:`state_fields`) as one batch: what PyG's
    ``Batch.from_data_list`` gives for these fields (:func:`pyg_collate`, tested equal), without its generic
    per-attribute machinery, which profiling showed to take about a third of a 20x20 training iteration (one
    collation per lockstep step). Training stores field dicts, which also skips building a ``Data`` per step."""
    fields = [s if isinstance(s, dict) else s.to_dict() for s in states]
    nodes = torch.tensor([f["x"].size(0) for f in fields])
    groups = torch.tensor([f["group_busy"].numel() for f in fields])
    edges = torch.tensor([f["edge_index"].size(1) for f in fields])
    ptr = torch.cat([torch.zeros(1, dtype=torch.long), nodes.cumsum(0)])
    group_ptr = torch.cat([torch.zeros(1, dtype=torch.long), groups.cumsum(0)])
    graphs = torch.arange(len(fields))
    edge_index = torch.cat([f["edge_index"] for f in fields], dim=1) + ptr[:-1].repeat_interleave(edges)
    task_group = torch.cat([f["task_group"] for f in fields]) + group_ptr[:-1].repeat_interleave(nodes)

    def cat(name: str) -> torch.Tensor | None:
        parts = [f.get(name) for f in fields]
        return None if parts[0] is None else torch.cat(parts)

    widths = {f["coalition_time"].size(1) for f in fields} if "coalition_time" in fields[0] else set()
    coalition = cat("coalition_time") if len(widths) <= 1 else _padded_coalition_times(fields, max(widths))
    return GraphBatch(
        cat("x"),
        edge_index,
        cat("level"),
        task_group,
        cat("executable"),
        cat("task_id"),
        cat("group_busy"),
        cat("num_robots"),
        graphs.repeat_interleave(nodes),
        ptr,
        graphs.repeat_interleave(groups),
        len(states),
        cat("free_robots"),
        cat("decision_x"),
        coalition,
        cat("global_x"),
    )


def _padded_coalition_times(fields: list[dict], width: int) -> torch.Tensor:
    """Coalition times of instances with different robot counts, each row padded with its last value (the
    robot head masks every ``p`` beyond a state's own robots)."""
    rows = [f["coalition_time"] for f in fields]
    return torch.cat([torch.cat([r, r[:, -1:].expand(-1, width - r.size(1))], dim=1) for r in rows])


def pyg_collate(states: list[SchedulingState]) -> GraphBatch:
    """:func:`collate` through PyG's ``Batch.from_data_list`` (the reference it is tested against)."""
    b = Batch.from_data_list(states, follow_batch=["group_busy"])
    return GraphBatch(
        b.x,
        b.edge_index,
        b.level,
        b.task_group,
        b.executable,
        b.task_id,
        b.group_busy,
        b.num_robots,
        b.batch,
        b.ptr,
        b.group_busy_batch,
        b.num_graphs,
        b.free_robots,
        getattr(b, "decision_x", None),
        getattr(b, "coalition_time", None),
        getattr(b, "global_x", None),
    )


def single(state: SchedulingState | dict) -> GraphBatch:
    """One observation (a state, or its fields) as a batch of one, without the generic collation."""
    get = state.get if isinstance(state, dict) else lambda name: getattr(state, name, None)
    n, g = get("num_nodes"), get("group_busy").numel()
    return GraphBatch(
        get("x"),
        get("edge_index"),
        get("level"),
        get("task_group"),
        get("executable"),
        get("task_id"),
        get("group_busy"),
        get("num_robots"),
        torch.zeros(n, dtype=torch.long),
        torch.tensor([0, n]),
        torch.zeros(g, dtype=torch.long),
        1,
        get("free_robots"),
        get("decision_x"),
        get("coalition_time"),
        get("global_x"),
    )
