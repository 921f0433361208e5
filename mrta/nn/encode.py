"""Observation -> PyG graph: the state the policy network reads.

Only unfinished tasks enter the graph. The unfinished tasks of a DAG are closed
under successors (a task cannot start before its predecessors end), so every
kept task keeps all its successors and its level (longest path to a sink) is the
one computed once per instance: levels never need recomputing as tasks finish.
Finished groups vanish with their tasks, as in the paper's state transition.

Node features are the paper's ``(w1, w2, q)`` divided by fixed constants:
workloads by :data:`WORKLOAD_SCALE` (the paper's largest workload, so they lie in
``[0, 1]`` for its instances) and robot counts by :data:`ROBOT_SCALE`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch
from torch_geometric.data import Batch, Data

from mrta.instance import Instance
from mrta.sim import DONE, EXECUTABLE, Observation

WORKLOAD_SCALE = 10_000.0
ROBOT_SCALE = 10.0


class SchedulingState(Data):
    """One observation as a graph. Task-level fields: ``x``, ``level``, ``task_group``
    (index into this graph's unfinished groups), ``executable``, ``task_id`` (global id
    in the instance). Group-level fields: ``group_busy``, ``group_id``. Graph-level:
    ``num_robots``, ``free_robots``."""

    def __inc__(self, key: str, value, *args, **kwargs):
        if key == "task_group":
            return int(self.group_busy.numel())
        if key in ("task_id", "group_id"):
            return 0
        return super().__inc__(key, value, *args, **kwargs)


def encode(obs: Observation) -> SchedulingState:
    """The graph of one observation's unfinished tasks."""
    inst = obs.instance
    keep = obs.task_state != DONE
    kept = np.flatnonzero(keep)
    new_id = np.cumsum(keep) - 1
    edges = inst.edge_index
    edges = new_id[edges[:, keep[edges[0]] & keep[edges[1]]]]
    open_groups = np.flatnonzero(~obs.group_done)
    task_group = np.searchsorted(open_groups, inst.task_group[kept])
    return SchedulingState(
        x=scaled_features(obs.task_features()[kept]),
        edge_index=torch.from_numpy(edges.reshape(2, -1)),
        level=torch.from_numpy(inst.task_levels[kept]),
        task_group=torch.from_numpy(task_group),
        executable=torch.from_numpy(obs.task_state[kept] == EXECUTABLE),
        task_id=torch.from_numpy(kept),
        group_busy=torch.from_numpy(obs.group_busy[open_groups]),
        group_id=torch.from_numpy(open_groups),
        num_robots=torch.tensor([inst.num_robots]),
        free_robots=torch.tensor([obs.num_free]),
        num_nodes=len(kept),
    )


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
    known: torch.Tensor | None = None
    """Embeddings of the level-0 tasks from an earlier pass (see :class:`TaskAttentionConv`); ``None``: the
    level-0 tasks are the sinks."""


def collate(states: list[SchedulingState]) -> GraphBatch:
    """Many observations as one batch, through PyG's ``Batch``."""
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
    )


def single(state: SchedulingState) -> GraphBatch:
    """One observation as a batch of one, without the generic collation (the per-decision path)."""
    n, g = state.num_nodes, state.group_busy.numel()
    return GraphBatch(
        state.x,
        state.edge_index,
        state.level,
        state.task_group,
        state.executable,
        state.task_id,
        state.group_busy,
        state.num_robots,
        torch.zeros(n, dtype=torch.long),
        torch.tensor([0, n]),
        torch.zeros(g, dtype=torch.long),
        1,
    )
