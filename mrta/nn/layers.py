"""The hierarchical-attention GNN of the paper (Section IV-C), as PyG layers.

Three levels: :class:`TaskAttentionConv` embeds each task from its successors
(eq. 2, 3), and :class:`AttentionPooling` summarises tasks into group embeddings
(eq. 4, 5) and, applied again, groups into one global embedding.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn
from torch_geometric.nn import MessagePassing
from torch_geometric.nn.inits import glorot
from torch_geometric.utils import scatter, softmax

NUM_HIDDEN_LAYERS = 3
"""Every MLP of the paper has three hidden layers."""


class MLP(nn.Sequential):
    """``Linear -> ReLU`` hidden layers and a plain linear output, as an ``nn.Sequential``.

    Its forward calls the linear maps directly instead of dispatching through every
    child module, and reads their weights from each layer's parameter dict instead of
    through ``Module.__getattr__``: the same result, a fraction of the per-call overhead
    that dominates small graphs (about half of a one-row forward)."""

    def __init__(self, *layers: nn.Module):
        super().__init__(*layers)
        # A plain attribute (not a registered submodule): each linear map's own parameter dict, which loading,
        # dtype conversion and deep copies keep current.
        self.__dict__["_linears"] = tuple(m._parameters for m in layers if isinstance(m, nn.Linear))

    def forward(self, x: Tensor) -> Tensor:
        linears = self._linears
        for layer in linears[:-1]:
            # in place: linear's backward does not need its output
            x = F.linear(x, layer["weight"], layer["bias"]).relu_()
        return F.linear(x, linears[-1]["weight"], linears[-1]["bias"])

    def forward_shared(self, shared: Tensor, rows: Tensor) -> Tensor:
        """``forward(cat([shared, rows[i]]))`` for every row ``i`` of ``rows``, with the first layer's product
        of ``shared`` computed once: ``shared`` :math:`(1, F_s)`, ``rows`` :math:`(R, F_r)`, output
        :math:`(R, F_{out})`."""
        linears = self._linears
        weight, width = linears[0]["weight"], shared.size(-1)
        x = F.linear(shared, weight[:, :width], linears[0]["bias"]) + F.linear(rows, weight[:, width:])
        x = x.relu_() if len(linears) > 1 else x
        for layer in linears[1:-1]:
            x = F.linear(x, layer["weight"], layer["bias"]).relu_()
        return F.linear(x, linears[-1]["weight"], linears[-1]["bias"]) if len(linears) > 1 else x


def mlp(in_channels: int, hidden_channels: int, out_channels: int, num_hidden: int = NUM_HIDDEN_LAYERS) -> MLP:
    """``num_hidden`` hidden ReLU layers of width ``hidden_channels``, a plain linear output."""
    widths = [in_channels] + [hidden_channels] * num_hidden
    layers: list[nn.Module] = []
    for a, b in zip(widths[:-1], widths[1:], strict=True):
        layers += [nn.Linear(a, b), nn.ReLU()]
    layers.append(nn.Linear(widths[-1], out_channels))
    return MLP(*layers)


def reset_linear_layers(module: nn.Module) -> None:
    """Re-initialise every ``nn.Linear`` inside ``module``."""
    for layer in module.modules():
        if isinstance(layer, nn.Linear):
            layer.reset_parameters()


class TaskAttentionConv(MessagePassing):
    r"""Task embeddings from successors, level by level from the sinks (paper eq. 2 and 3).

    .. math::
        \mathbf{s}_v = \mathrm{MLP}_3(\mathbf{x}_v), \qquad
        \mathbf{h}_v = \mathrm{MLP}_1\Big(\sum_{u \in S(v)} \alpha_{uv}\,
                       \mathrm{MLP}_2(\mathrm{LN}(\mathbf{h}_u))\Big) + \mathbf{s}_v,

    .. math::
        \alpha_{uv} = \operatorname{softmax}_{u \in S(v)}
        \Big(\mathrm{LeakyReLU}\big(\mathbf{a}^\top [\mathbf{h}_u \,\Vert\, \mathbf{s}_v]\big)\Big),

    where :math:`S(v)` are the successors of task :math:`v` and
    :math:`\mathrm{LN}` a layer normalization without parameters. The paper's eq. 2
    has no :math:`\mathrm{LN}` (``message_norm=False``); without it the embeddings
    are a recursion through the DAG's depth and can grow geometrically with the
    level, which makes REINFORCE's gradients overflow. With it a task's embedding
    is bounded whatever the depth of its successors. A sink has no
    successors, so :math:`\mathbf{h}_v = \mathbf{s}_v`. Messages flow from
    successors to predecessors; a node at level :math:`\ell` (longest path to a
    sink) needs all successors done first, so there is one :meth:`propagate` per
    level, each over the whole batch of graphs.

    ``level`` may be any stratification in which every node lies above all its
    successors. Its level-0 nodes take their embeddings from ``known`` when given
    (default: they are sinks, :math:`\mathbf{h} = \mathbf{s}`), and only the nodes
    above are evaluated (a sink among them is :math:`\mathbf{h} = \mathbf{s}`). Since
    :math:`\mathbf{h}_v` depends only on the features of :math:`v` and its
    descendants, embeddings from an earlier pass stay exact for every node whose
    descendants are unchanged: marking those level 0 recomputes only the others.

    Args:
        in_channels: size of the node features :math:`\mathbf{x}`.
        out_channels: size of the task embeddings :math:`\mathbf{h}`.
        hidden_channels: width of the MLPs' hidden layers (default ``out_channels``).
        negative_slope: LeakyReLU slope of the attention (paper: 0.2).
        message_norm: normalize the successors' embeddings before :math:`\mathrm{MLP}_2`.

    Shapes:
        - **input:** node features :math:`(N, F_{in})`, precedence edges
          :math:`(2, E)` as ``(predecessor, successor)``, levels :math:`(N,)`,
          optional ``known`` :math:`(N, F_{out})` (rows of level-0 nodes other than sinks are read).
        - **output:** task embeddings :math:`(N, F_{out})`; with
          ``return_attention_weights=True`` also ``(edge_index, alpha)`` with
          the successor-to-predecessor edges and their :math:`(E,)` weights.
    """

    def __init__(
        self,
        in_channels: int,
        out_channels: int,
        hidden_channels: int | None = None,
        negative_slope: float = 0.2,
        message_norm: bool = True,
    ):
        super().__init__(aggr="add", node_dim=0)
        self.in_channels = in_channels
        self.out_channels = out_channels
        self.hidden_channels = hidden_channels or out_channels
        self.negative_slope = negative_slope
        self.message_norm = message_norm
        self.mlp_self = mlp(in_channels, self.hidden_channels, out_channels)  # MLP_3
        self.mlp_message = mlp(out_channels, self.hidden_channels, out_channels)  # MLP_2
        self.mlp_update = mlp(out_channels, self.hidden_channels, out_channels)  # MLP_1
        self.att_successor = nn.Parameter(torch.empty(1, out_channels))
        self.att_self = nn.Parameter(torch.empty(1, out_channels))
        self.reset_parameters()

    def reset_parameters(self) -> None:
        super().reset_parameters()
        for module in (self.mlp_self, self.mlp_message, self.mlp_update):
            reset_linear_layers(module)
        glorot(self.att_successor)
        glorot(self.att_self)

    def forward(
        self,
        x: Tensor,
        edge_index: Tensor,
        level: Tensor,
        known: Tensor | None = None,
        return_attention_weights: bool = False,
    ) -> Tensor | tuple[Tensor, tuple[Tensor, Tensor]]:
        if known is None:
            own = self.mlp_self(x)
            h = own  # the sinks are level 0; rows above are replaced level by level
        else:
            # Only the rows above level 0 are evaluated, MLP_3 included: the others are read from known.
            above = level > 0
            rows = above.nonzero().squeeze(-1)
            own = torch.zeros_like(known).index_copy(0, rows, self.mlp_self(x[rows]))
            sink = torch.ones(x.size(0), dtype=torch.bool, device=x.device)
            sink[edge_index[0]] = False
            h = torch.where((sink & above).unsqueeze(-1), own, known)
            level = level.masked_fill(sink, 0)
        own_score = (own * self.att_self).sum(-1)  # a^T [h_u || s_v] splits into two dot products
        # Messages go successor -> predecessor: source j = successor u, target i = task v.
        flow = edge_index.flip(0)
        edge_level = level[flow[1]]
        weights = x.new_zeros(flow.size(1)) if return_attention_weights else None
        size = (x.size(0), x.size(0))
        max_level = int(level.max()) if level.numel() else 0
        for current in range(1, max_level + 1):
            on_level = edge_level == current
            edges = flow[:, on_level]
            alpha = self.attention(h, own_score, edges, x.size(0))
            aggregated = self.propagate(edges, h=h, alpha=alpha, size=size)
            nodes = (level == current).nonzero().squeeze(-1)
            h = h.index_copy(0, nodes, self.mlp_update(aggregated[nodes]) + own[nodes])
            if weights is not None:
                weights[on_level] = alpha
        if weights is not None:
            return h, (flow, weights)
        return h

    def attention(self, h: Tensor, own_score: Tensor, edges: Tensor, num_nodes: int) -> Tensor:
        """alpha_uv of eq. 3 on the given successor -> task edges, normalised over each task's successors."""
        score = (h[edges[0]] * self.att_successor).sum(-1) + own_score[edges[1]]
        return softmax(F.leaky_relu(score, self.negative_slope), edges[1], num_nodes=num_nodes)

    def successor_terms(self, h: Tensor) -> tuple[Tensor, Tensor]:
        r"""What each task contributes as a successor :math:`u`, a function of its own embedding only: its part
        :math:`\mathbf{a}^\top \mathbf{h}_u` of the attention score, ``(N,)``, and its message before the
        weight, :math:`\mathrm{MLP}_2(\mathrm{LN}(\mathbf{h}_u))`, ``(N, F_out)`` (kept for the tasks that did
        not change, see :meth:`from_successors`)."""
        normalized = F.layer_norm(h, (self.out_channels,)) if self.message_norm else h
        return (h * self.att_successor).sum(-1), self.mlp_message(normalized)

    def from_successors(self, x: Tensor, score: Tensor, message: Tensor, inner: Tensor) -> Tensor:
        r"""Eq. 2 and 3 for the tasks ``x`` whose successors' :meth:`successor_terms` are known. ``inner`` lists the
        rows with at least one successor (the others are sinks, :math:`\mathbf{h} = \mathbf{s}`), ``score`` and
        ``message`` their successors' terms, padded to the same number of successors per row with ``-inf`` scores
        (and any finite message). The same function as :meth:`forward` with those successors known (tested equal
        to rounding), with each successor's message computed once instead of once per edge, and dense.

        Shapes: ``x`` :math:`(R, F_{in})`, ``inner`` :math:`(I,)`, ``score`` :math:`(I, D)`, ``message``
        :math:`(I, D, F_{out})`; output :math:`(R, F_{out})`."""
        own = self.mlp_self(x)
        own_score = (own[inner] * self.att_self).sum(-1, keepdim=True)
        alpha = torch.softmax(F.leaky_relu(score + own_score, self.negative_slope), -1)
        aggregated = torch.bmm(alpha.unsqueeze(1), message).squeeze(1)
        return own.index_copy(0, inner, self.mlp_update(aggregated) + own[inner])

    def message(self, h_j: Tensor, alpha: Tensor) -> Tensor:
        if self.message_norm:
            h_j = F.layer_norm(h_j, (self.out_channels,))
        return alpha.unsqueeze(-1) * self.mlp_message(h_j)

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}({self.in_channels}, {self.out_channels})"


class AttentionPooling(nn.Module):
    r"""Attention pooling of members into their set (paper eq. 4 and 5).

    .. math::
        \mathbf{y}_i = \mathrm{MLP}_4\Big(\sum_{u \in G(i)} \beta_u\, \mathrm{MLP}_5(\mathbf{h}_u)\Big),
        \qquad
        \beta_u = \operatorname{softmax}_{u \in G(i)}
        \big(\mathrm{LeakyReLU}(\mathbf{a}_{DAG}^\top \mathbf{h}_u)\big).

    Used twice: tasks into task-group embeddings (``index`` = group of each task),
    and group embeddings into the global embedding (``index`` = graph of each group).

    Args:
        in_channels: size of the member embeddings.
        out_channels: size of the pooled embedding.
        hidden_channels: width of the MLPs' hidden layers (default ``out_channels``).
        negative_slope: LeakyReLU slope of the attention (paper: 0.2).

    Shapes:
        - **input:** members :math:`(M, F_{in})`, ``index`` :math:`(M,)` with values
          in ``0..num_sets-1``.
        - **output:** :math:`(\text{num\_sets}, F_{out})`; with
          ``return_attention_weights=True`` also :math:`\beta` of shape :math:`(M,)`.
          A set without members gets ``MLP_4(0)``.
    """

    def __init__(self, in_channels: int, out_channels: int, hidden_channels: int | None = None,
                 negative_slope: float = 0.2):  # fmt: skip
        super().__init__()
        self.in_channels = in_channels
        self.out_channels = out_channels
        self.hidden_channels = hidden_channels or out_channels
        self.negative_slope = negative_slope
        self.mlp_member = mlp(in_channels, self.hidden_channels, out_channels)  # MLP_5
        self.mlp_out = mlp(out_channels, self.hidden_channels, out_channels)  # MLP_4
        self.att = nn.Parameter(torch.empty(1, in_channels))  # a_DAG
        self.reset_parameters()

    def reset_parameters(self) -> None:
        reset_linear_layers(self.mlp_member)
        reset_linear_layers(self.mlp_out)
        glorot(self.att)

    def forward(
        self, x: Tensor, index: Tensor, num_sets: int, return_attention_weights: bool = False
    ) -> Tensor | tuple[Tensor, Tensor]:
        return self.pool(*self.members(x), index, num_sets, return_attention_weights)

    def members(self, x: Tensor) -> tuple[Tensor, Tensor]:
        """What each member contributes, a function of its own embedding only: its attention score
        ``LeakyReLU(a_DAG^T h_u)``, ``(M,)``, and ``MLP_5(h_u)``, ``(M, F_out)`` (kept for members that did not
        change, see :class:`~mrta.nn.policy.UnstartedEmbeddings`)."""
        return F.leaky_relu((x * self.att).sum(-1), self.negative_slope), self.mlp_member(x)

    def pool_padded(self, score: Tensor, value: Tensor) -> Tensor:
        """:meth:`pool` with each set's members given densely, padded to the same number with ``-inf`` scores (and
        any finite value): ``score`` :math:`(S, M)`, ``value`` :math:`(S, M, F_{in})`, output :math:`(S, F_{out})`.
        The same to rounding, without the scatters; every set needs a member."""
        beta = torch.softmax(score, -1)
        return self.mlp_out(torch.bmm(beta.unsqueeze(1), value).squeeze(1))

    def pool(
        self, score: Tensor, value: Tensor, index: Tensor, num_sets: int, return_attention_weights: bool = False
    ) -> Tensor | tuple[Tensor, Tensor]:
        """The pooled embeddings from the members' :meth:`members`."""
        beta = softmax(score, index, num_nodes=num_sets)
        pooled = scatter(beta.unsqueeze(-1) * value, index, dim=0, dim_size=num_sets, reduce="sum")
        out = self.mlp_out(pooled)
        return (out, beta) if return_attention_weights else out

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}({self.in_channels}, {self.out_channels})"
