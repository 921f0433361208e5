"""The two-headed policy network (paper Section IV-D); its scheduler is :mod:`mrta.nn.scheduler`.

Task head (eq. 6, 7): ``lambda_v = MLP_6(h_v, y_i, z, s)``, a softmax over the
executable tasks of each graph. Robot head (eq. 8): ``eta_p = MLP_7(y_i, z, s, b_i, p)``
for ``p = 1..m`` and the chosen task's group ``i``, a softmax over the feasible
``p`` (those that would assign at least one robot: ``p > busy_in_group``).
Infeasible choices get ``-inf`` logits, so they have probability zero.

``s`` is the state's number of free robots and ``b_i`` the robots busy in group
``i``: the paper's state holds the list of available robots (Section IV-B) and its
``p`` assigns ``min(free, p - b_i)`` robots, but eqs. 6-8 do not write them out, so
where they enter is our reading (``PolicyConfig.free_robot_input``). The extended
policy (``PolicyConfig.decision_features``, our addition) gives both heads the
decision features of :mod:`mrta.nn.encode`, and the robot head the chosen task's
embedding and, per ``p``, the coalition size it gives and its nominal time.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import torch
from torch import Tensor, nn

from mrta.instance import Instance

# The configurations live in mrta.nn.config (no torch); they are named here too, where the network is.
from mrta.nn.config import DAGGER_POLICY, EXTENDED_POLICY, MAX_CHANNELS, PolicyConfig  # noqa: F401
from mrta.nn.encode import (
    ADVICE_START,
    DECISION_FEATURES,
    GLOBAL_FEATURES,
    ROBOT_SCALE,
    GraphBatch,
    initial_features,
)
from mrta.nn.layers import AttentionPooling, TaskAttentionConv, mlp, reset_linear_layers

NUM_FEATURES = 3


@dataclass
class PolicyOutput:
    """Masked logits of both heads for a batch of states."""

    task_logits: Tensor
    """``(B, max_tasks)``: ``-inf`` for padding and for tasks that are not executable."""
    limit_logits: Tensor
    """``(num_tasks_in_batch, max_robots)``: logit of ``p = 1..max_robots`` had that task been chosen,
    ``-inf`` where infeasible."""


@dataclass
class Decision:
    """Choices for a batch of states, as indices into it, with their log-probabilities."""

    task_node: Tensor
    """``(B,)`` node index of the chosen task in the batch."""
    limit: Tensor
    """``(B,)`` chosen ``p`` (1-based)."""
    log_prob: Tensor
    """``(B,)`` ``log pi(task) + log pi(p | task)``."""
    task_entropy: Tensor
    """``(B,)`` entropy of the task head."""
    limit_entropy: Tensor
    """``(B,)`` entropy of the robot head for the chosen task."""
    num_tasks: Tensor
    """``(B,)`` number of executable tasks (choices of the task head)."""
    num_limits: Tensor
    """``(B,)`` number of feasible ``p`` for the chosen task (choices of the robot head)."""

    def normalized_entropy(self) -> Tensor:
        """Each head's entropy divided by the log of its number of choices (heads with one choice count 0)."""
        task = self.task_entropy / torch.log(self.num_tasks.clamp(min=2).to(self.task_entropy.dtype))
        limit = self.limit_entropy / torch.log(self.num_limits.clamp(min=2).to(self.limit_entropy.dtype))
        return task + limit


@dataclass
class HeadRows:
    """What the two heads read about some tasks, one row each (:meth:`SchedulingPolicy.head_rows`, or
    :class:`~mrta.nn.scheduler.IncrementalDecoder` for one state)."""

    h: Tensor
    """``(R, E)`` the tasks' embeddings."""
    y: Tensor
    """``(R, E)`` their groups' embeddings."""
    z: Tensor
    """``(R, E)`` their states' global embeddings."""
    extra: list[Tensor]
    """What both heads read after ``(h,) y, z``, as the config says: the state's free robots
    (:func:`free_inputs`), then the decision features and the state's global features."""
    busy: Tensor
    """``(R,)`` robots busy in each task's group."""
    free: Tensor
    """``(R,)`` free robots of each task's state."""
    num_robots: Tensor
    """``(R,)`` robots of each task's state."""
    coalition_time: Tensor | None = None
    """``(R, robots)`` with decision features: each coalition size's nominal time over one robot's."""
    advised: Tensor | None = None
    """``(R,)`` with rule advice: srpt's coalition size for each task, over ``ROBOT_SCALE``."""

    def select(self, index: Tensor | int) -> HeadRows:
        """The rows ``index`` (an int keeps a row of one)."""
        index = slice(index, index + 1) if isinstance(index, int) else index
        rows = {}
        for f in fields(self):
            value = getattr(self, f.name)
            rows[f.name] = [v[index] for v in value] if f.name == "extra" else None if value is None else value[index]
        return HeadRows(**rows)


def free_inputs(free: Tensor, num_robots: Tensor, dtype: torch.dtype) -> Tensor:
    """The heads' view of a state's free robots, ``(R, 2)``: their number over ``ROBOT_SCALE`` and over all robots."""
    free = free.to(dtype)
    return torch.stack([free / ROBOT_SCALE, free / num_robots.to(dtype)], dim=-1)


NUM_FREE_INPUTS = 2  # free / ROBOT_SCALE, free / num_robots
NUM_COALITION_INPUTS = 4  # k / ROBOT_SCALE, delta(d, k) / delta(d, 1), k delta(d, k) / (ROBOT_SCALE delta(d, 1)),
# and 1 where k is srpt's coalition size for the task
SRPT_ROBOTS = DECISION_FEATURES.index("srpt_robots")


class SchedulingPolicy(nn.Module):
    """GNN encoder (task, group, global levels) with the task head and the robot head."""

    def __init__(self, config: PolicyConfig = PolicyConfig()):
        super().__init__()
        self.config = config
        e, h = config.embed_channels, config.hidden_channels
        free = NUM_FREE_INPUTS if config.free_robot_input else 0
        self.num_decision_features = len(DECISION_FEATURES) if config.rule_advice else ADVICE_START
        extra = self.num_decision_features + len(GLOBAL_FEATURES) if config.decision_features else 0
        self.task_conv = TaskAttentionConv(NUM_FEATURES, e, h, message_norm=config.message_norm)
        self.group_pool = AttentionPooling(e, e, h)
        self.global_pool = AttentionPooling(e, e, h)
        self.task_head = mlp(3 * e + free + extra, h, 1)  # MLP_6
        robot_in = 2 * e + 1 + (free + 1 if config.free_robot_input else 0)
        if config.decision_features:
            robot_in += e + extra + NUM_COALITION_INPUTS - (not config.rule_advice)
        self.robot_head = mlp(robot_in, h, 1)  # MLP_7

    def reset_parameters(self) -> None:
        for module in (self.task_conv, self.group_pool, self.global_pool):
            module.reset_parameters()
        reset_linear_layers(self.task_head)
        reset_linear_layers(self.robot_head)

    def embed(self, batch: GraphBatch) -> tuple[Tensor, Tensor, Tensor]:
        """Task, group and global embeddings ``(h, y, z)``."""
        h = self.task_conv(batch.x, batch.edge_index, batch.level, batch.known)
        if batch.known is None:
            score, value = self.group_pool.members(h)
        else:  # as in the task level, the rows above level 0 are the only ones evaluated
            rows = (batch.level > 0).nonzero().squeeze(-1)
            fresh_score, fresh_value = self.group_pool.members(h[rows])
            score = batch.known_score.index_copy(0, rows, fresh_score)
            value = batch.known_value.index_copy(0, rows, fresh_value)
        y = self.group_pool.pool(score, value, batch.task_group, batch.group_busy.numel())
        z = self.global_pool(y, batch.group_graph, batch.num_graphs)
        return h, y, z

    def head_rows(self, batch: GraphBatch, h: Tensor, y: Tensor, z: Tensor, nodes: Tensor) -> HeadRows:
        """What the heads read about the tasks ``nodes`` of ``batch``."""
        group, graph = batch.task_group[nodes], batch.batch[nodes]
        free = batch.free_robots[graph]
        extra = []
        if self.config.free_robot_input:
            extra.append(free_inputs(free, batch.num_robots[graph], z.dtype))
        decision = coalition = advised = None
        if self.config.decision_features:
            decision = batch.decision_x[nodes]
            extra += [decision[:, : self.num_decision_features].to(z.dtype), batch.global_x[graph].to(z.dtype)]
            coalition = batch.coalition_time[nodes]
            if self.config.rule_advice:
                advised = decision[:, SRPT_ROBOTS]
        return HeadRows(
            h[nodes], y[group], z[graph], extra, batch.group_busy[group], free, batch.num_robots[graph], coalition,
            advised,
        )  # fmt: skip

    def task_scores(self, batch: GraphBatch, h: Tensor, y: Tensor, z: Tensor) -> Tensor:
        """``lambda_v`` of eq. 6 for every task, ``-inf`` where it is not executable.

        The head runs on the executable tasks only (typically a few of every ten unfinished ones): the others'
        scores would be masked anyway."""
        nodes = batch.executable.nonzero().squeeze(-1)
        score = h.new_full((len(h),), float("-inf"))
        return score.index_put((nodes,), self.task_head_scores(self.head_rows(batch, h, y, z, nodes)))

    def task_head_scores(self, rows: HeadRows) -> Tensor:
        """``lambda_v`` of eq. 6 for each of ``rows``, ``(len(rows),)``."""
        return self.task_head(torch.cat([rows.h, rows.y, rows.z, *rows.extra], dim=-1)).squeeze(-1)

    def limit_scores(self, batch: GraphBatch, h: Tensor, y: Tensor, z: Tensor, nodes: Tensor) -> Tensor:
        """``eta_p`` of eq. 8 for the groups of the tasks ``nodes`` and ``p = 1..max robots of the batch``,
        ``(len(nodes), max_robots)``, ``-inf`` where ``p`` is infeasible (it would assign no robot)."""
        return self.robot_head_scores(self.head_rows(batch, h, y, z, nodes), int(batch.num_robots.max()))

    def robot_head_scores(self, rows: HeadRows, max_robots: int) -> Tensor:
        """``eta_p`` of eq. 8 for each of ``rows`` had it been chosen, ``p = 1..max_robots``,
        ``(len(rows), max_robots)``, ``-inf`` where ``p`` is infeasible."""
        p = torch.arange(1, max_robots + 1, device=rows.y.device).expand(len(rows.y), -1)
        context = torch.cat(self.robot_context(rows), dim=-1).unsqueeze(1).expand(-1, max_robots, -1)
        score = self.robot_head(torch.cat([context, *self.per_coalition(rows, p)], dim=-1)).squeeze(-1)
        feasible = (p > rows.busy.unsqueeze(-1)) & (p <= rows.num_robots.unsqueeze(-1))
        return score.masked_fill(~feasible, float("-inf"))

    def robot_context(self, rows: HeadRows) -> list[Tensor]:
        """What the robot head reads about each of ``rows`` whatever ``p``, ``(R, .)`` each."""
        context = [rows.y, rows.z]
        if self.config.free_robot_input:
            context.append((rows.busy.to(rows.y.dtype) / ROBOT_SCALE).unsqueeze(-1))
        if self.config.decision_features:
            context.append(rows.h)
        return context + rows.extra

    def per_coalition(self, rows: HeadRows, p: Tensor) -> list[Tensor]:
        """What the robot head reads about each ``p`` of ``p`` ``(R, P)`` for each of ``rows``, ``(R, P, .)`` each:
        ``p`` and, with decision features, the coalition size ``k`` it gives, its time over one robot's, ``k`` times
        that, and (with rule advice) whether ``k`` is srpt's."""
        dtype = rows.y.dtype
        per_p = [(p.to(dtype) / ROBOT_SCALE).unsqueeze(-1)]
        if self.config.decision_features:
            k = torch.minimum(p - rows.busy.unsqueeze(-1), rows.free.unsqueeze(-1)).clamp(min=1)
            ratio = rows.coalition_time.to(dtype).gather(1, k - 1)
            k = k.to(dtype)
            per_p += [(k / ROBOT_SCALE).unsqueeze(-1), ratio.unsqueeze(-1), (k * ratio / ROBOT_SCALE).unsqueeze(-1)]
            if self.config.rule_advice:
                advised = torch.round(rows.advised * ROBOT_SCALE).unsqueeze(-1)
                per_p.append((k == advised.to(dtype)).to(dtype).unsqueeze(-1))
        return per_p

    def forward(self, batch: GraphBatch) -> PolicyOutput:
        h, y, z = self.embed(batch)
        task_score = self.task_scores(batch, h, y, z)
        task_logits = per_graph(task_score, batch)
        limit_logits = self.limit_scores(batch, h, y, z, torch.arange(len(h), device=h.device))
        return PolicyOutput(task_logits, limit_logits)

    def greedy_action(self, batch: GraphBatch) -> tuple[int, int]:
        """The most likely ``(task node, p)`` of a one-graph batch, scoring only the chosen task's ``p``."""
        h, y, z = self.embed(batch)
        node = int(self.task_scores(batch, h, y, z).argmax())
        return node, int(self.limit_scores(batch, h, y, z, torch.tensor([node])).argmax()) + 1

    def decide(
        self,
        batch: GraphBatch,
        greedy: bool | Tensor = False,
        generator: torch.Generator | None = None,
        task_choice: Tensor | None = None,
        limit_choice: Tensor | None = None,
    ) -> Decision:
        """Choose (or, given ``task_choice`` as dense indices and ``limit_choice``, re-score) one action per state.

        ``greedy``: every row's most likely action, or sampled ones; a boolean tensor of one entry per state picks
        the greedy rows, the others sampled."""
        h, y, z = self.embed(batch)
        task_logits = per_graph(self.task_scores(batch, h, y, z), batch)
        task_choice, task_log_prob, task_entropy = _choose(task_logits, task_choice, greedy, generator)
        node = batch.ptr[:-1] + task_choice
        limit_logits = self.limit_scores(batch, h, y, z, node)
        limit_index = None if limit_choice is None else limit_choice - 1
        limit_index, limit_log_prob, limit_entropy = _choose(limit_logits, limit_index, greedy, generator)
        return Decision(
            task_node=node,
            limit=limit_index + 1,
            log_prob=task_log_prob + limit_log_prob,
            task_entropy=task_entropy,
            limit_entropy=limit_entropy,
            num_tasks=torch.isfinite(task_logits).sum(-1),
            num_limits=torch.isfinite(limit_logits).sum(-1),
        )


def per_graph(values: Tensor, batch: GraphBatch) -> Tensor:
    """A per-task vector as ``(num_graphs, max tasks of a graph)`` rows, ``-inf`` past each graph's tasks: PyG's
    ``to_dense_batch(values, batch.batch, -inf)`` (tested equal) from the batch's offsets, a quarter of its time."""
    counts = batch.ptr[1:] - batch.ptr[:-1]
    out = values.new_full((batch.num_graphs, int(counts.max())), float("-inf"))
    position = torch.arange(len(values), device=values.device) - batch.ptr[batch.batch]
    return out.index_put((batch.batch, position), values)


def _choose(
    logits: Tensor, choice: Tensor | None, greedy: bool | Tensor, generator: torch.Generator | None
) -> tuple[Tensor, Tensor, Tensor]:
    """Per row of masked ``logits``: the choice (given, greedy or sampled), its log-probability and the entropy,
    as ``torch.distributions.Categorical`` gives them, without its generic machinery."""
    log_p = logits.log_softmax(-1)
    p = log_p.exp()
    if choice is None:
        if isinstance(greedy, Tensor):
            sampled = torch.multinomial(p, 1, generator=generator).squeeze(-1)
            choice = torch.where(greedy, logits.argmax(-1), sampled)
        else:
            choice = logits.argmax(-1) if greedy else torch.multinomial(p, 1, generator=generator).squeeze(-1)
    log_prob = log_p.gather(-1, choice.unsqueeze(-1)).squeeze(-1)
    entropy = -(p * log_p.clamp(min=torch.finfo(log_p.dtype).min)).sum(-1)  # 0 log 0 = 0 where masked
    return choice, log_prob, entropy


class UnstartedEmbeddings:
    """The task embeddings of one instance before any task starts, to encode its later states incrementally.

    A task's embedding depends only on its features and its descendants' (see
    :class:`TaskAttentionConv`). The descendants of an unstarted task are unstarted too (they
    wait for it), and an unstarted task's features are those it had at the start, so its
    embedding is the one computed here, once, for the whole instance. In any state only the
    started, unfinished tasks differ; their successors are all unstarted, so one round of
    message passing recomputes them. What a task contributes to its group's pooling
    (:meth:`AttentionPooling.members`) is a function of its embedding alone, so it is kept too.
    Valid while the policy's weights stay as they were."""

    def __init__(self, policy: SchedulingPolicy, instance: Instance):
        self.instance = instance
        self.features = initial_features(instance)
        edges = torch.from_numpy(np.ascontiguousarray(instance.edge_index))
        dtype = next(policy.parameters()).dtype
        self.embeddings = policy.task_conv(self.features.to(dtype), edges, torch.from_numpy(instance.task_levels))
        self.member_score, self.member_value = policy.group_pool.members(self.embeddings)

    def view(self, batch: GraphBatch) -> GraphBatch:
        """``batch`` (states of this instance) with the unchanged tasks' embeddings known and the others at level 1."""
        ids = batch.task_id
        changed = (batch.x != self.features[ids]).any(-1)
        if bool(changed[batch.edge_index[1]].any()):
            return batch  # a changed task below an unfinished one: not a simulator state, so recompute everything
        return batch._replace(
            level=changed.long(),
            known=self.embeddings[ids],
            known_score=self.member_score[ids],
            known_value=self.member_value[ids],
        )
