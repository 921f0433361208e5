"""The two-headed policy network (paper Section IV-D) and its scheduler.

Task head (eq. 6, 7): ``lambda_v = MLP_6(h_v, y_i, z)``, a softmax over the
executable tasks of each graph. Robot head (eq. 8): ``eta_p = MLP_7(y_i, z, p)``
for ``p = 1..m`` and the chosen task's group ``i``, a softmax over the feasible
``p`` (those that would assign at least one robot: ``p > busy_in_group``).
Infeasible choices get ``-inf`` logits, so they have probability zero.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor, nn
from torch.distributions import Categorical
from torch_geometric.utils import to_dense_batch

from mrta.instance import Instance
from mrta.nn.encode import ROBOT_SCALE, GraphBatch, encode, initial_features, single
from mrta.nn.layers import AttentionPooling, TaskAttentionConv, mlp, reset_linear_layers
from mrta.schedulers.base import Scheduler
from mrta.sim import Observation, SetParallelism

NUM_FEATURES = 3


@dataclass(frozen=True)
class PolicyConfig:
    """Sizes and options of the policy network."""

    embed_channels: int = 32
    """Size of the task, group and global embeddings."""
    hidden_channels: int = 32
    """Width of every MLP's three hidden layers."""
    message_norm: bool = True
    """Layer-normalize successors' embeddings before the task level's message MLP (an addition to the paper
    that keeps embeddings bounded however deep the DAG; see :class:`TaskAttentionConv`)."""

    def __post_init__(self) -> None:
        for name in ("embed_channels", "hidden_channels"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name}: expected a positive integer, got {value!r}")
        if not isinstance(self.message_norm, bool):
            raise ValueError(f"message_norm: expected true or false, got {self.message_norm!r}")


@dataclass
class PolicyOutput:
    """Masked logits of both heads for a batch of states."""

    task_logits: Tensor
    """``(B, max_tasks)``: ``-inf`` for padding and for tasks that are not executable."""
    limit_logits: Tensor
    """``(num_groups_in_batch, max_robots)``: logit of ``p = 1..max_robots`` per group, ``-inf`` where infeasible."""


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
    """``(B,)`` entropy of the robot head for the chosen task's group."""
    num_tasks: Tensor
    """``(B,)`` number of executable tasks (choices of the task head)."""
    num_limits: Tensor
    """``(B,)`` number of feasible ``p`` for the chosen group (choices of the robot head)."""

    def normalized_entropy(self) -> Tensor:
        """Each head's entropy divided by the log of its number of choices (heads with one choice count 0)."""
        task = self.task_entropy / torch.log(self.num_tasks.clamp(min=2).to(self.task_entropy.dtype))
        limit = self.limit_entropy / torch.log(self.num_limits.clamp(min=2).to(self.limit_entropy.dtype))
        return task + limit


class SchedulingPolicy(nn.Module):
    """GNN encoder (task, group, global levels) with the task head and the robot head."""

    def __init__(self, config: PolicyConfig = PolicyConfig()):
        super().__init__()
        self.config = config
        e, h = config.embed_channels, config.hidden_channels
        self.task_conv = TaskAttentionConv(NUM_FEATURES, e, h, message_norm=config.message_norm)
        self.group_pool = AttentionPooling(e, e, h)
        self.global_pool = AttentionPooling(e, e, h)
        self.task_head = mlp(3 * e, h, 1)  # MLP_6
        self.robot_head = mlp(2 * e + 1, h, 1)  # MLP_7

    def reset_parameters(self) -> None:
        for module in (self.task_conv, self.group_pool, self.global_pool):
            module.reset_parameters()
        reset_linear_layers(self.task_head)
        reset_linear_layers(self.robot_head)

    def embed(self, batch: GraphBatch) -> tuple[Tensor, Tensor, Tensor]:
        """Task, group and global embeddings ``(h, y, z)``."""
        h = self.task_conv(batch.x, batch.edge_index, batch.level, batch.known)
        y = self.group_pool(h, batch.task_group, batch.group_busy.numel())
        z = self.global_pool(y, batch.group_graph, batch.num_graphs)
        return h, y, z

    def task_scores(self, batch: GraphBatch, h: Tensor, y: Tensor, z: Tensor) -> Tensor:
        """``lambda_v`` of eq. 6 for every task, ``-inf`` where it is not executable."""
        score = self.task_head(torch.cat([h, y[batch.task_group], z[batch.batch]], dim=-1)).squeeze(-1)
        return score.masked_fill(~batch.executable, float("-inf"))

    def limit_scores(self, y: Tensor, z: Tensor, busy: Tensor, num_robots: Tensor, max_robots: int) -> Tensor:
        """``eta_p`` of eq. 8 for the given groups (``y``, their graph's ``z``, robots busy in them, robots in
        their instance) and ``p = 1..max_robots``, ``-inf`` where ``p`` is infeasible."""
        p = torch.arange(1, max_robots + 1, device=y.device)
        p_feature = (p.to(y.dtype) / ROBOT_SCALE).expand(len(y), max_robots).unsqueeze(-1)
        context = torch.cat([y, z], dim=-1).unsqueeze(1).expand(-1, max_robots, -1)
        score = self.robot_head(torch.cat([context, p_feature], dim=-1)).squeeze(-1)
        feasible = (p > busy.unsqueeze(-1)) & (p <= num_robots.unsqueeze(-1))
        return score.masked_fill(~feasible, float("-inf"))

    def forward(self, batch: GraphBatch) -> PolicyOutput:
        h, y, z = self.embed(batch)
        task_score = self.task_scores(batch, h, y, z)
        task_logits, _ = to_dense_batch(task_score, batch.batch, fill_value=float("-inf"), batch_size=batch.num_graphs)
        graph = batch.group_graph
        limit_logits = self.limit_scores(
            y, z[graph], batch.group_busy, batch.num_robots[graph], int(batch.num_robots.max())
        )
        return PolicyOutput(task_logits, limit_logits)

    def greedy_action(self, batch: GraphBatch) -> tuple[int, int]:
        """The most likely ``(task node, p)`` of a one-graph batch, scoring only the chosen task's group."""
        h, y, z = self.embed(batch)
        node = int(self.task_scores(batch, h, y, z).argmax())
        group = batch.task_group[node : node + 1]
        limits = self.limit_scores(
            y[group], z[:1], batch.group_busy[group], batch.num_robots[:1], int(batch.num_robots[0])
        )
        return node, int(limits.argmax()) + 1

    def decide(
        self,
        batch: GraphBatch,
        greedy: bool = False,
        generator: torch.Generator | None = None,
        task_choice: Tensor | None = None,
        limit_choice: Tensor | None = None,
    ) -> Decision:
        """Choose (or, given ``task_choice`` as dense indices and ``limit_choice``, re-score) one action per state."""
        out = self(batch)
        task_dist = Categorical(logits=out.task_logits, validate_args=False)
        if task_choice is None:
            if greedy:
                task_choice = out.task_logits.argmax(-1)
            else:
                task_choice = torch.multinomial(task_dist.probs, 1, generator=generator).squeeze(-1)
        node = batch.ptr[:-1] + task_choice
        group = batch.task_group[node]
        limit_logits = out.limit_logits[group]
        limit_dist = Categorical(logits=limit_logits, validate_args=False)
        if limit_choice is None:
            if greedy:
                limit_choice = limit_logits.argmax(-1) + 1
            else:
                limit_choice = torch.multinomial(limit_dist.probs, 1, generator=generator).squeeze(-1) + 1
        log_prob = task_dist.log_prob(task_choice) + limit_dist.log_prob(limit_choice - 1)
        return Decision(
            task_node=node,
            limit=limit_choice,
            log_prob=log_prob,
            task_entropy=task_dist.entropy(),
            limit_entropy=limit_dist.entropy(),
            num_tasks=torch.isfinite(out.task_logits).sum(-1),
            num_limits=torch.isfinite(limit_logits).sum(-1),
        )


class UnstartedEmbeddings:
    """The task embeddings of one instance before any task starts, to encode its later states incrementally.

    A task's embedding depends only on its features and its descendants' (see
    :class:`TaskAttentionConv`). The descendants of an unstarted task are unstarted too (they
    wait for it), and an unstarted task's features are those it had at the start, so its
    embedding is the one computed here, once, for the whole instance. In any state only the
    started, unfinished tasks differ; their successors are all unstarted, so one round of
    message passing recomputes them. Valid while the policy's weights stay as they were."""

    def __init__(self, policy: SchedulingPolicy, instance: Instance):
        self.instance = instance
        self.features = initial_features(instance)
        edges = torch.from_numpy(np.ascontiguousarray(instance.edge_index))
        self.embeddings = policy.task_conv(self.features, edges, torch.from_numpy(instance.task_levels))

    def view(self, batch: GraphBatch) -> GraphBatch:
        """``batch`` (states of this instance) with the unchanged tasks' embeddings known and the others at level 1."""
        ids = batch.task_id
        changed = (batch.x != self.features[ids]).any(-1)
        if bool(changed[batch.edge_index[1]].any()):
            return batch  # a changed task below an unfinished one: not a simulator state, so recompute everything
        return batch._replace(level=changed.long(), known=self.embeddings[ids])


def _int_seed(seed: int | tuple[int, ...] | None) -> int:
    return int(np.random.SeedSequence(seed).generate_state(1, dtype=np.uint64)[0] >> 1)


class PolicyScheduler(Scheduler):
    """The learned policy behind the scheduler interface: greedy or sampled decoding."""

    def __init__(self, policy: SchedulingPolicy, greedy: bool = True, name: str = "policy"):
        self.policy = policy.eval()
        self.greedy = greedy
        self.name = name
        self._generator = torch.Generator().manual_seed(0)
        self._unstarted: UnstartedEmbeddings | None = None

    def reset(self, instance: Instance, seed: int | tuple[int, ...] | None = None) -> None:
        self._generator = torch.Generator().manual_seed(_int_seed(seed))
        self._unstarted = None  # the weights may have changed since the last episode

    @torch.inference_mode()
    def act(self, obs: Observation) -> SetParallelism:
        if self._unstarted is None or self._unstarted.instance is not obs.instance:
            self._unstarted = UnstartedEmbeddings(self.policy, obs.instance)
        batch = self._unstarted.view(single(encode(obs)))
        if self.greedy:
            node, limit = self.policy.greedy_action(batch)
        else:
            decision = self.policy.decide(batch, generator=self._generator)
            node, limit = int(decision.task_node[0]), int(decision.limit[0])
        return SetParallelism(int(batch.task_id[node]), limit)
