import pytest
import torch
import torch.nn.functional as F
from torch_geometric.data import Batch, Data
from torch_geometric.utils import scatter

from mrta.nn import AttentionPooling, TaskAttentionConv
from mrta.nn.layers import mlp

torch.manual_seed(0)

# A diamond 0 -> {1, 2} -> 3 and a chain 0 -> 1.
DIAMOND = Data(
    x=torch.randn(4, 3), edge_index=torch.tensor([[0, 0, 1, 2], [1, 2, 3, 3]]), level=torch.tensor([2, 1, 1, 0])
)
CHAIN = Data(x=torch.randn(2, 3), edge_index=torch.tensor([[0], [1]]), level=torch.tensor([1, 0]))


def test_shapes_and_attention_sums_to_one_per_task():
    conv = TaskAttentionConv(3, 16, hidden_channels=8)
    h, (flow, alpha) = conv(DIAMOND.x, DIAMOND.edge_index, DIAMOND.level, return_attention_weights=True)
    assert h.shape == (4, 16)
    assert flow.shape == (2, 4) and alpha.shape == (4,)
    totals = scatter(alpha, flow[1], dim=0, dim_size=4, reduce="sum")
    torch.testing.assert_close(totals, torch.tensor([1.0, 1.0, 1.0, 0.0]))  # the sink receives nothing


def test_sink_embedding_is_mlp3_of_its_features():
    conv = TaskAttentionConv(3, 8)
    h = conv(DIAMOND.x, DIAMOND.edge_index, DIAMOND.level)
    torch.testing.assert_close(h[3], conv.mlp_self(DIAMOND.x[3]))
    single = conv(DIAMOND.x[:1], torch.empty(2, 0, dtype=torch.long), torch.tensor([0]))
    torch.testing.assert_close(single[0], conv.mlp_self(DIAMOND.x[0]))


@pytest.mark.parametrize("message_norm", [True, False])
def test_matches_equations_2_and_3_by_hand(message_norm):
    conv = TaskAttentionConv(3, 8, message_norm=message_norm)
    x, level = DIAMOND.x, DIAMOND.level
    h = conv(x, DIAMOND.edge_index, level)
    own = conv.mlp_self(x)

    def embed(v, successors):
        scores = torch.stack(
            [F.leaky_relu(conv.att_successor[0] @ h[u] + conv.att_self[0] @ own[v], 0.2) for u in successors]
        )
        alpha = torch.softmax(scores, 0)

        def normalized(u):
            return (h[u] - h[u].mean()) / torch.sqrt(h[u].var(unbiased=False) + 1e-5) if message_norm else h[u]

        message = sum(a * conv.mlp_message(normalized(u)) for a, u in zip(alpha, successors, strict=True))
        return conv.mlp_update(message) + own[v]

    torch.testing.assert_close(h[1], embed(1, [3]))
    torch.testing.assert_close(h[2], embed(2, [3]))
    torch.testing.assert_close(h[0], embed(0, [1, 2]))


def test_known_embeddings_recompute_only_the_changed_tasks():
    conv = TaskAttentionConv(3, 8)
    before = conv(DIAMOND.x, DIAMOND.edge_index, DIAMOND.level)
    # Task 0 is a source and task 3 a sink: changing their features leaves every other task's descendants unchanged.
    for changed in (0, 3):
        x = DIAMOND.x.clone()
        x[changed] += 1.0
        level = torch.zeros(4, dtype=torch.long)
        level[changed] = 1
        full = conv(x, DIAMOND.edge_index, DIAMOND.level)
        if changed == 3:  # the sink's predecessors are stale too
            level = torch.tensor([3, 2, 2, 1])
        incremental = conv(x, DIAMOND.edge_index, level, known=before)
        torch.testing.assert_close(incremental, full)
    # Rows of known level-0 tasks are taken as they are, whatever the features say.
    assert torch.equal(conv(x, DIAMOND.edge_index, torch.zeros(4, dtype=torch.long), known=before)[:3], before[:3])


def test_normalized_messages_keep_embeddings_bounded_on_a_deep_chain():
    torch.manual_seed(1)
    depth = 40
    chain = torch.stack([torch.arange(depth - 1, 0, -1), torch.arange(depth - 2, -1, -1)])  # depth-1 -> ... -> 0
    level = torch.arange(depth)
    x = torch.rand(depth, 3)
    for message_norm, bounded in ((True, True), (False, False)):
        conv = TaskAttentionConv(3, 8, message_norm=message_norm)
        with torch.no_grad():
            for layer in [*conv.mlp_update, *conv.mlp_message]:
                if isinstance(layer, torch.nn.Linear):
                    layer.weight.mul_(3.0)  # a gain above one per level, as a diverging training run reaches
            norms = conv(x, chain, level).norm(dim=-1)
        assert bool(norms[-1] < 10 * norms[:5].max()) == bounded


def test_batched_graphs_equal_graphs_one_at_a_time():
    conv = TaskAttentionConv(3, 8)
    pool = AttentionPooling(8, 8)
    batch = Batch.from_data_list([DIAMOND, CHAIN])
    h = conv(batch.x, batch.edge_index, batch.level)
    y = pool(h, batch.batch, 2)
    for i, graph in enumerate([DIAMOND, CHAIN]):
        alone = conv(graph.x, graph.edge_index, graph.level)
        torch.testing.assert_close(h[batch.batch == i], alone)
        torch.testing.assert_close(y[i], pool(alone, torch.zeros(len(alone), dtype=torch.long), 1)[0])


def test_pooling_weights_sum_to_one_per_set_and_match_equation_4():
    pool = AttentionPooling(5, 6, hidden_channels=4)
    members = torch.randn(5, 5)
    index = torch.tensor([0, 0, 2, 2, 2])  # set 1 is empty
    y, beta = pool(members, index, 3, return_attention_weights=True)
    assert y.shape == (3, 6) and beta.shape == (5,)
    torch.testing.assert_close(scatter(beta, index, dim=0, dim_size=3, reduce="sum"), torch.tensor([1.0, 0.0, 1.0]))
    torch.testing.assert_close(y[1], pool.mlp_out(torch.zeros(6)))
    scores = F.leaky_relu(members[:2] @ pool.att[0], 0.2)
    expected = pool.mlp_out((torch.softmax(scores, 0).unsqueeze(-1) * pool.mlp_member(members[:2])).sum(0))
    torch.testing.assert_close(y[0], expected)


def test_gradients_reach_every_parameter_and_reset_changes_them():
    conv = TaskAttentionConv(3, 8)
    pool = AttentionPooling(8, 8)
    y = pool(conv(DIAMOND.x, DIAMOND.edge_index, DIAMOND.level), torch.zeros(4, dtype=torch.long), 1)
    y.sum().backward()
    for name, p in [*conv.named_parameters(), *pool.named_parameters()]:
        assert p.grad is not None and p.grad.abs().sum() > 0, name
    before = conv.att_self.detach().clone()
    conv.reset_parameters()
    assert not torch.equal(before, conv.att_self)


def test_every_mlp_has_three_hidden_layers():
    conv = TaskAttentionConv(3, 8, hidden_channels=5)
    linear = [m for m in conv.mlp_self if isinstance(m, torch.nn.Linear)]
    assert len(linear) == 4 and [m.out_features for m in linear] == [5, 5, 5, 8]


def test_mlp_follows_its_parameters_through_copies_conversions_and_loading():
    import copy

    from mrta.nn.layers import mlp

    net = mlp(3, 5, 2)
    x = torch.randn(4, 3)

    def reference(module, inputs):  # the same layers called one by one, as nn.Sequential does
        for layer in module:
            inputs = layer(inputs)
        return inputs

    double = copy.deepcopy(net).double()
    torch.testing.assert_close(double(x.double()), reference(double, x.double()))
    other = mlp(3, 5, 2)
    other.load_state_dict(net.state_dict())
    torch.testing.assert_close(other(x), net(x))
    torch.testing.assert_close(net(x), reference(net, x))


@pytest.mark.parametrize("message_norm", [True, False])
def test_from_successors_equals_the_pass_with_the_successors_known(message_norm):
    conv = TaskAttentionConv(3, 8, message_norm=message_norm).double()
    x, edges = DIAMOND.x.double(), DIAMOND.edge_index
    before = conv(x, edges, DIAMOND.level)
    score, message = conv.successor_terms(before)
    # The diamond's middle tasks started (their successor, the sink 3, did not); or the sink alone did.
    for started, successors, inner in (([1, 2], [[3], [3]], [0, 1]), ([3], [[3]], [])):
        changed = x.clone()
        changed[started] += 0.5
        level = torch.zeros(4, dtype=torch.long)
        level[started] = 1
        full = conv(changed, edges, level, known=before)[started]
        successors, inner = torch.tensor(successors)[: len(inner)], torch.tensor(inner, dtype=torch.long)
        h = conv.from_successors(changed[started], score[successors], message[successors], inner)
        torch.testing.assert_close(h, full)
        # A padding successor (score -inf) takes no weight.
        padded = conv.from_successors(
            changed[started],
            torch.cat([score[successors], torch.full((len(inner), 1), float("-inf"), dtype=torch.float64)], 1),
            torch.cat([message[successors], torch.zeros(len(inner), 1, 8, dtype=torch.float64)], 1),
            inner,
        )
        torch.testing.assert_close(padded, h)


def test_padded_pooling_equals_the_scattered_one():
    pool = AttentionPooling(5, 6, hidden_channels=4).double()
    members = torch.randn(5, 5, dtype=torch.float64)
    index = torch.tensor([0, 0, 1, 1, 1])
    score, value = pool.members(members)
    rows = torch.tensor([[0, 1, 5], [2, 3, 4]])  # 5: a padding member
    padded_score = torch.cat([score, torch.tensor([float("-inf")], dtype=torch.float64)])[rows]
    padded_value = torch.cat([value, torch.zeros(1, 6, dtype=torch.float64)])[rows]
    torch.testing.assert_close(pool.pool_padded(padded_score, padded_value), pool(members, index, 2))


@pytest.mark.parametrize("hidden", [3, 0])
def test_mlp_with_a_shared_input_equals_it_on_the_concatenation(hidden):
    network = mlp(8, 16, 2, num_hidden=hidden).double()
    shared, rows = torch.randn(1, 3, dtype=torch.float64), torch.randn(4, 5, dtype=torch.float64)
    expected = network(torch.cat([shared.expand(4, -1), rows], -1))
    torch.testing.assert_close(network.forward_shared(shared, rows), expected)
