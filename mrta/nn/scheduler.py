"""The learned policy as a scheduler: :class:`PolicyScheduler`, and the incremental decoder its greedy decisions
take (:class:`IncrementalDecoder`).

A greedy decision of the full batch path (:meth:`~mrta.nn.policy.SchedulingPolicy.greedy_action`) encodes the
state as a graph and runs the three levels on the tasks that changed. Decoding one episode state by state, most of
that is known before the state is: what an unstarted successor sends its predecessor, every unstarted task's
embedding and pooling terms, every group's members. The decoder keeps them per instance, runs the network's layers
on dense padded rows instead of scattered edges, and scores only the executable tasks and the feasible coalition
sizes: the same function to rounding (tested: the same decisions as the full pass in every visited state of every
network variant), and faster (``make bench`` measures how much)."""

from __future__ import annotations

import copy
import time

import numpy as np
import torch
from torch import Tensor

from mrta.instance import Instance
from mrta.nn.encode import GraphBatch, decision_features, encode_single, scaled_features
from mrta.nn.policy import SRPT_ROBOTS, HeadRows, SchedulingPolicy, UnstartedEmbeddings, free_inputs
from mrta.nominal import NominalTables
from mrta.schedulers.base import Scheduler
from mrta.seeding import derive_seed
from mrta.sim import DONE, Observation, SetParallelism

DECODER_STAGES = ("changes", "task level", "group level", "global level", "head inputs", "task head", "robot head")
"""The stages of :meth:`IncrementalDecoder.greedy`, in order: the tasks that changed since the start found, the task
level run on them, the groups pooled, the global embedding, the heads' inputs (the decision features), the task
head, the robot head."""


class IncrementalDecoder(UnstartedEmbeddings):
    """Greedy decisions on one instance's states, one state at a time, evaluating only what a decision changed: the
    path of :class:`PolicyScheduler`, the same function as :meth:`SchedulingPolicy.greedy_action` on
    :meth:`UnstartedEmbeddings.view` (tested: the same decisions; the scores differ by rounding only).

    In a simulator state the started, unfinished tasks are the only ones whose features differ from the start;
    their successors have not started, so what a successor sends them (:meth:`TaskAttentionConv.successor_terms`)
    is computed once here; every executable task is unstarted, so the task head reads the embeddings computed
    here; and the decision features are computed for the executable tasks only. A state that is not a simulator
    state (a changed task with an unfinished predecessor) is decided by the full pass instead."""

    def __init__(self, policy: SchedulingPolicy, instance: Instance, tables: NominalTables | None = None):
        super().__init__(policy, instance)
        self.policy = policy
        self.tables = tables
        self.dtype = self.embeddings.dtype
        self.initial = self.features.numpy()
        self.edges = instance.edge_index
        num_tasks = instance.num_tasks
        # Every task's successors, and every group's tasks, as rows padded with the index num_tasks: a padding
        # row whose score is -inf (no weight in a softmax) and whose message and value are 0.
        by_task = np.argsort(self.edges[0], kind="stable")
        self.successor_count = np.bincount(self.edges[0], minlength=num_tasks)
        self.successors = padded_rows(self.edges[1, by_task], self.successor_count, num_tasks)
        self.group_tasks = padded_rows(np.arange(num_tasks), np.diff(instance.group_offsets), num_tasks)
        score, message = policy.task_conv.successor_terms(self.embeddings)
        self.successor_score, self.successor_message = with_padding(score, float("-inf")), with_padding(message, 0.0)
        self.padded_score = with_padding(self.member_score, float("-inf"))
        self.padded_value = with_padding(self.member_value, 0.0)

    def greedy(self, obs: Observation, marks: list[float] | None = None) -> tuple[int, int]:
        """The most likely ``(task id, p)`` in ``obs`` (a state of this instance). Given ``marks``, the
        ``time.perf_counter()`` at the end of each of :data:`DECODER_STAGES` is appended to it."""
        mark = marks.append if marks is not None else lambda _: None
        keep = obs.task_state != DONE
        features = scaled_features(obs.task_features())
        changed = keep & (features.numpy() != self.initial).any(-1)
        if bool((changed[self.edges[1]] & keep[self.edges[0]]).any()):  # not a simulator state
            return self.full_pass_greedy(obs)
        policy, started = self.policy, np.flatnonzero(changed)
        rows, inner = torch.from_numpy(started), np.flatnonzero(self.successor_count[started])
        successors = torch.from_numpy(self.successors[started[inner]])
        mark(time.perf_counter())
        h = policy.task_conv.from_successors(
            features[rows].to(self.dtype),
            self.successor_score[successors],
            self.successor_message[successors],
            torch.from_numpy(inner),
        )
        mark(time.perf_counter())
        score, value = policy.group_pool.members(h)
        open_groups = ~obs.group_done
        members = torch.from_numpy(self.group_tasks[open_groups])
        done = torch.from_numpy(np.append(~keep, False))
        score = self.padded_score.index_copy(0, rows, score).masked_fill_(done, float("-inf"))
        y = policy.group_pool.pool_padded(score[members], self.padded_value.index_copy(0, rows, value)[members])
        mark(time.perf_counter())
        z = policy.global_pool.pool_padded(*(t.unsqueeze(0) for t in policy.global_pool.members(y)))
        mark(time.perf_counter())
        heads = self.head_rows(obs, y, z, np.cumsum(open_groups) - 1)
        mark(time.perf_counter())
        choice = int(policy.task_head_scores(heads).argmax())
        mark(time.perf_counter())
        chosen = heads.select(choice)
        # The robot head on the feasible p only (those that assign a robot), its context's product once.
        busy = int(chosen.busy)
        p = torch.arange(busy + 1, self.instance.num_robots + 1).unsqueeze(0)
        score = policy.robot_head.forward_shared(
            torch.cat(policy.robot_context(chosen), dim=-1), torch.cat(policy.per_coalition(chosen, p), dim=-1)[0]
        )
        limit = busy + 1 + int(score.argmax())
        mark(time.perf_counter())
        return int(obs.executable[choice]), limit

    def batch(self, obs: Observation) -> GraphBatch:
        """``obs`` as the full batch path reads it: its graph, through :meth:`view`, in the decoder's dtype."""
        return as_dtype(self.view(encode_single(obs, self.tables)), self.dtype)

    def full_pass_greedy(self, obs: Observation) -> tuple[int, int]:
        """What :meth:`greedy` decides, by :meth:`SchedulingPolicy.greedy_action` on :meth:`batch`."""
        batch = self.batch(obs)
        node, limit = self.policy.greedy_action(batch)
        return int(batch.task_id[node]), limit

    def head_rows(self, obs: Observation, y: Tensor, z: Tensor, group_row: np.ndarray) -> HeadRows:
        """The executable tasks of ``obs`` as the heads read them (:meth:`SchedulingPolicy.head_rows`), ``group_row``
        the row of ``y`` of each group."""
        config, executable = self.policy.config, obs.executable
        rows = len(executable)
        free = torch.full((rows,), obs.num_free)
        num_robots = torch.full((rows,), self.instance.num_robots)
        extra = [free_inputs(free, num_robots, self.dtype)] if config.free_robot_input else []
        coalition = advised = None
        if config.decision_features:
            features = decision_features(obs, self.tables, executable, np.flatnonzero(~obs.group_done))
            decision = features["decision_x"].to(self.dtype)
            extra += [
                decision[:, : self.policy.num_decision_features],
                features["global_x"].to(self.dtype).expand(rows, -1),
            ]
            coalition = features["coalition_time"].to(self.dtype)
            advised = decision[:, SRPT_ROBOTS] if config.rule_advice else None
        task, group = torch.from_numpy(executable), self.instance.task_group[executable]
        return HeadRows(
            self.embeddings[task], y[group_row[group]], z.expand(rows, -1), extra,
            torch.from_numpy(obs.group_busy[group]), free, num_robots, coalition, advised,
        )  # fmt: skip


def padded_rows(values: np.ndarray, counts: np.ndarray, fill: int) -> np.ndarray:
    """``values`` cut into consecutive rows of ``counts`` entries, each padded with ``fill`` to the longest."""
    out = np.full((len(counts), max(1, int(counts.max(initial=0)))), fill, dtype=np.int64)
    place = np.arange(len(values)) - np.repeat(np.cumsum(counts) - counts, counts)
    out[np.arange(len(counts)).repeat(counts), place] = values
    return out


def with_padding(values: Tensor, fill: float) -> Tensor:
    """``values`` with one more row (or entry) of ``fill`` at the end."""
    return torch.cat([values, values.new_full((1, *values.shape[1:]), fill)])


class PolicyScheduler(Scheduler):
    """The learned policy behind the scheduler interface: greedy or sampled decoding.

    It decides with a copy of the policy in ``dtype`` (default float64). Float32 kernels round
    differently on different CPUs (vector widths, summation order) by about 1e-6 of a score, enough
    to flip a greedy choice between two nearly tied tasks and change a whole episode; in float64 two
    scores would have to agree to about 15 digits, so the same checkpoint gives the same decisions
    on every machine."""

    def __init__(
        self, policy: SchedulingPolicy, greedy: bool = True, name: str = "policy", dtype: torch.dtype = torch.float64
    ):
        self.policy = copy.deepcopy(policy).to(dtype).eval()
        self.dtype = dtype
        self.greedy = greedy
        self.name = name
        self._generator = torch.Generator().manual_seed(0)
        self._decoder: IncrementalDecoder | None = None

    def reset(self, instance: Instance, seed: int | tuple[int, ...] | None = None) -> None:
        self._generator = torch.Generator().manual_seed(derive_seed(seed))
        self._decoder = None

    def decoder(self, obs: Observation) -> IncrementalDecoder:
        """What the decisions of ``obs``'s instance share, made at its first decision: its incremental decoder, with
        (for the decision features) the nominal model's tables."""
        if self._decoder is None or self._decoder.instance is not obs.instance:
            tables = NominalTables.of(obs.instance, obs.model) if self.policy.config.decision_features else None
            self._decoder = IncrementalDecoder(self.policy, obs.instance, tables)
        return self._decoder

    @torch.inference_mode()
    def act(self, obs: Observation) -> SetParallelism:
        decoder = self.decoder(obs)
        if self.greedy:
            return SetParallelism(*decoder.greedy(obs))
        batch = decoder.batch(obs)
        decision = self.policy.decide(batch, generator=self._generator)
        return SetParallelism(int(batch.task_id[decision.task_node[0]]), int(decision.limit[0]))


def as_dtype(batch: GraphBatch, dtype: torch.dtype) -> GraphBatch:
    """``batch`` with its floating-point inputs in ``dtype``."""
    names = ("x", "decision_x", "coalition_time", "global_x", "known", "known_score", "known_value")
    return batch._replace(**{n: getattr(batch, n).to(dtype) for n in names if getattr(batch, n) is not None})
