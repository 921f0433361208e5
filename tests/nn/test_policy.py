import numpy as np
import torch
from conftest import RandomParallelism
from torch.distributions import Categorical
from torch_geometric.utils import to_dense_batch

from mrta.evaluate import evaluate, run_episode
from mrta.execution import ExecutionModel
from mrta.generate import generate_instance
from mrta.nn.encode import (
    ADVICE_START,
    DECISION_FEATURES,
    GLOBAL_FEATURES,
    ROBOT_SCALE,
    WORKLOAD_SCALE,
    GraphBatch,
    collate,
    encode,
    encode_single,
    pyg_collate,
    single,
)
from mrta.nn.policy import PolicyConfig, SchedulingPolicy, UnstartedEmbeddings, _choose, per_graph
from mrta.nn.scheduler import PolicyScheduler
from mrta.nominal import NominalTables, group_remaining_work
from mrta.sim import DONE, MRTAEnv

torch.manual_seed(0)
POLICY = SchedulingPolicy(PolicyConfig(embed_channels=16, hidden_channels=16))


def visited_observations(robots=4, groups=3, seed=0, model=None):
    """Observations along an episode driven by a random (task, p) scheduler."""
    instance = generate_instance(robots, groups, seed)
    env = MRTAEnv(instance, model)
    scheduler = RandomParallelism()
    scheduler.reset(instance, seed)
    obs, _ = env.reset(seed=seed)
    seen, done = [], False
    while not done:
        seen.append(obs)
        obs, _, done, _, _ = env.step(scheduler.act(obs))
    return seen


def test_encoding_keeps_unfinished_tasks_with_scaled_features():
    obs = visited_observations()[5]
    state = encode(obs)
    kept = np.flatnonzero(obs.task_state != DONE)
    assert state.task_id.tolist() == kept.tolist()
    expected = obs.task_features()[kept] / np.array([WORKLOAD_SCALE, WORKLOAD_SCALE, ROBOT_SCALE])
    np.testing.assert_allclose(state.x.numpy(), expected, rtol=1e-6)
    assert state.executable.sum() == len(obs.executable)
    assert state.edge_index.numel() > 0 and int(state.edge_index.max()) < len(kept)
    # Levels of kept tasks are their instance levels: successors of unfinished tasks are unfinished.
    assert state.level.tolist() == obs.instance.task_levels[kept].tolist()


def test_policy_never_chooses_outside_its_masks():
    generator = torch.Generator().manual_seed(0)
    for seed in range(4):
        model = ExecutionModel(release="coalition" if seed % 2 else "robot")
        for obs in visited_observations(robots=5, groups=4, seed=seed, model=model):
            batch = collate([encode(obs)] * 8)
            with torch.no_grad():
                decision = POLICY.decide(batch, generator=generator)
            for node, p in zip(decision.task_node.tolist(), decision.limit.tolist(), strict=True):
                task = int(batch.task_id[node])
                assert task in obs.executable
                assert 1 <= p <= obs.instance.num_robots
                assert obs.robots_for_limit(task, p) >= 1
            assert torch.isfinite(decision.log_prob).all()


def test_batched_logits_equal_one_state_at_a_time():
    states = [encode(o) for o in visited_observations(robots=3, groups=3)[:6]]
    batch = collate(states)
    with torch.no_grad():
        together = POLICY(batch)
        for i, state in enumerate(states):
            alone = POLICY(collate([state]))
            n = alone.task_logits.size(1)
            torch.testing.assert_close(together.task_logits[i, :n], alone.task_logits[0])
            torch.testing.assert_close(together.limit_logits[batch.batch == i], alone.limit_logits)


def test_single_state_batch_equals_the_collated_one():
    for obs in visited_observations()[::4]:
        state = encode(obs)
        with torch.no_grad():
            a, b = POLICY(single(state)), POLICY(collate([state]))
        torch.testing.assert_close(a.task_logits, b.task_logits)
        torch.testing.assert_close(a.limit_logits, b.limit_logits)


def test_rescoring_given_choices_reproduces_log_probs():
    batch = collate([encode(o) for o in visited_observations()[:5]])
    generator = torch.Generator().manual_seed(3)
    with torch.no_grad():
        sampled = POLICY.decide(batch, generator=generator)
    rescored = POLICY.decide(batch, task_choice=sampled.task_node - batch.ptr[:-1], limit_choice=sampled.limit)
    torch.testing.assert_close(rescored.log_prob, sampled.log_prob)
    rescored.log_prob.sum().backward()
    assert all(p.grad is not None for p in POLICY.parameters())
    POLICY.zero_grad()


def test_scheduler_decoding_is_reproducible_and_plugs_into_the_harness():
    instance = generate_instance(4, 3, 1)
    greedy = [run_episode(instance, PolicyScheduler(POLICY), seed=0)[0].schedule for _ in range(2)]
    assert greedy[0] == greedy[1]
    sampled = [
        run_episode(instance, PolicyScheduler(POLICY, greedy=False), seed=0, scheduler_seed=s)[0].schedule
        for s in (1, 1, 2)
    ]
    assert sampled[0] == sampled[1] and sampled[0] != sampled[2]
    rows = evaluate({"policy": lambda: PolicyScheduler(POLICY), "gch": "gch"}, [instance], workers=1)
    assert [r.method for r in rows] == ["policy", "gch"]
    assert rows[0].decisions == instance.num_tasks


def test_greedy_action_is_the_argmax_of_both_heads():
    for obs in visited_observations(robots=5, groups=4, seed=2)[::3]:
        batch = single(encode(obs))
        with torch.no_grad():
            node, limit = POLICY.greedy_action(batch)
            decision = POLICY.decide(batch, greedy=True)
        assert (node, limit) == (int(decision.task_node[0]), int(decision.limit[0]))


def test_incremental_encoding_equals_the_full_pass_in_every_visited_state():
    observations = visited_observations(robots=5, groups=4, seed=3, model=ExecutionModel(release="coalition"))
    with torch.no_grad():
        unstarted = UnstartedEmbeddings(POLICY, observations[0].instance)
        for obs in observations:
            batch = single(encode(obs))
            view = unstarted.view(batch)
            assert view.known is not None and int(view.level.max()) <= 1
            for full, incremental in zip(POLICY.embed(batch), POLICY.embed(view), strict=True):
                torch.testing.assert_close(incremental, full)
            assert POLICY.greedy_action(view) == POLICY.greedy_action(batch)


def test_incremental_view_falls_back_to_the_full_pass_when_a_changed_task_has_an_unfinished_predecessor():
    obs = visited_observations()[0]
    unstarted = UnstartedEmbeddings(POLICY, obs.instance)
    batch = single(encode(obs))
    sink = int(batch.edge_index[1, 0])
    x = batch.x.clone()
    x[sink, 2] = 0.5  # robots on a task whose predecessor has not finished
    assert unstarted.view(batch._replace(x=x)).known is None


EXTENDED = SchedulingPolicy(
    PolicyConfig(embed_channels=16, hidden_channels=16, decision_features=True, rule_advice=True)
)
FEATURES_ONLY = SchedulingPolicy(PolicyConfig(embed_channels=16, hidden_channels=16, decision_features=True))
WITHOUT_FREE_INPUT = SchedulingPolicy(PolicyConfig(embed_channels=16, hidden_channels=16, free_robot_input=False))


def extended_states(observations):
    tables = NominalTables.of(observations[0].instance, observations[0].model)
    return [encode(o, tables) for o in observations]


def test_decision_features_match_the_strong_schedulers_keys():
    observations = visited_observations(robots=5, groups=4, seed=1)
    obs = observations[3]
    tables = NominalTables.of(obs.instance, obs.model)
    state = encode(obs, tables)
    kept = state.task_id.numpy()
    names = list(DECISION_FEATURES)
    groups = obs.instance.task_group[kept]
    work = group_remaining_work(obs, tables)
    np.testing.assert_allclose(state.decision_x[:, names.index("group_work")], work[groups] / 1e5, rtol=1e-5)
    ready = np.unique(obs.instance.task_group[obs.executable])
    above = state.decision_x[:, names.index("group_work_above_least")].numpy()
    assert above.min() >= -1e-6 and np.isclose(above[np.isin(groups, ready)].min(), 0.0, atol=1e-6)
    free_here = state.decision_x[:, names.index("free_here")].numpy() * ROBOT_SCALE
    for task, count in zip(kept, free_here, strict=True):
        assert round(count) == int((obs.free_robot_location == obs.instance.task_group[task]).sum())
    assert state.coalition_time.shape == (len(kept), obs.instance.num_robots)
    np.testing.assert_allclose(state.coalition_time[:, 0], 1.0)
    assert state.global_x.shape == (1, len(GLOBAL_FEATURES))


def test_every_network_variant_batches_exactly_and_respects_its_masks():
    generator = torch.Generator().manual_seed(0)
    observations = visited_observations(robots=4, groups=3, seed=5)
    for policy in (EXTENDED, FEATURES_ONLY, WITHOUT_FREE_INPUT):
        extended = policy.config.decision_features
        states = extended_states(observations) if extended else [encode(o) for o in observations]
        batch = collate(states)
        with torch.no_grad():
            together = policy(batch)
            for i in range(0, len(states), 3):
                alone = policy(single(states[i]))
                n = alone.task_logits.size(1)
                torch.testing.assert_close(together.task_logits[i, :n], alone.task_logits[0])
                torch.testing.assert_close(together.limit_logits[batch.batch == i], alone.limit_logits)
            decision = policy.decide(batch, generator=generator)
        for slot, (node, p) in enumerate(zip(decision.task_node.tolist(), decision.limit.tolist(), strict=True)):
            task = int(batch.task_id[node])
            assert task in observations[slot].executable
            assert observations[slot].robots_for_limit(task, p) >= 1


def test_free_robots_change_the_robot_heads_choice_inputs():
    """The paper network with its state input: the same graph with fewer free robots scores differently."""
    obs = visited_observations(robots=5, groups=4, seed=2)[0]
    batch = single(encode(obs))
    fewer = batch._replace(free_robots=batch.free_robots - 1)
    with torch.no_grad():
        assert not torch.equal(POLICY(batch).limit_logits, POLICY(fewer).limit_logits)
        assert torch.equal(WITHOUT_FREE_INPUT(batch).limit_logits, WITHOUT_FREE_INPUT(fewer).limit_logits)


def test_extended_policy_schedules_through_the_harness_in_float64():
    instance = generate_instance(4, 3, 2)
    scheduler = PolicyScheduler(EXTENDED)
    assert next(scheduler.policy.parameters()).dtype == torch.float64
    assert next(EXTENDED.parameters()).dtype == torch.float32  # the scheduler decides with its own copy
    first = run_episode(instance, scheduler, seed=0)[0]
    again = run_episode(instance, PolicyScheduler(EXTENDED), seed=0)[0]
    assert first.schedule == again.schedule and first.decisions == instance.num_tasks
    sampled = run_episode(instance, PolicyScheduler(EXTENDED, greedy=False), seed=0, scheduler_seed=1)[0]
    assert sampled.decisions == instance.num_tasks


def test_a_network_without_advice_ignores_the_advice_columns():
    obs = visited_observations(robots=5, groups=4, seed=4)[2]
    batch = single(encode(obs, NominalTables.of(obs.instance, obs.model)))
    scrambled = batch.decision_x.clone()
    scrambled[:, ADVICE_START:] = torch.rand_like(scrambled[:, ADVICE_START:])
    other = batch._replace(decision_x=scrambled)
    with torch.no_grad():
        assert torch.equal(FEATURES_ONLY(batch).task_logits, FEATURES_ONLY(other).task_logits)
        assert not torch.equal(EXTENDED(batch).task_logits, EXTENDED(other).task_logits)


def test_fast_collation_of_states_or_their_fields_equals_pygs_batch_for_every_field():
    observations = visited_observations(robots=4, groups=3, seed=6)
    for states in ([encode(o) for o in observations], extended_states(observations)):
        reference = pyg_collate(states)
        for fast in (collate(states), collate([s.to_dict() for s in states])):
            for name, a, b in zip(GraphBatch._fields, fast, reference, strict=True):
                if isinstance(a, torch.Tensor):
                    assert torch.equal(a, b), name
                else:
                    assert a == b, name


def test_the_per_decision_encoding_equals_the_state_path():
    observations = visited_observations(robots=4, groups=3, seed=7)
    tables = NominalTables.of(observations[0].instance, observations[0].model)
    for obs in observations[::3]:
        for t in (None, tables):
            for name, a, b in zip(GraphBatch._fields, encode_single(obs, t), single(encode(obs, t)), strict=True):
                assert (a is None and b is None) or (torch.equal(a, b) if isinstance(a, torch.Tensor) else a == b), name


def test_per_graph_rows_equal_pygs_dense_batch():
    batch = collate([encode(o) for o in visited_observations()[:6]])
    values = torch.randn(len(batch.x))
    dense, _ = to_dense_batch(values, batch.batch, fill_value=float("-inf"), batch_size=batch.num_graphs)
    assert torch.equal(per_graph(values, batch), dense)


def test_choices_log_probs_and_entropies_equal_torch_categorical():
    logits = torch.randn(5, 7, dtype=torch.float64)
    logits[:, 3:] = float("-inf")  # masked choices
    logits[4, 1:] = float("-inf")  # a row with one choice
    reference = Categorical(logits=logits)
    generator = torch.Generator().manual_seed(0)
    choice, log_prob, entropy = _choose(logits, None, False, generator)
    assert bool((choice < 3).all()) and int(choice[4]) == 0
    torch.testing.assert_close(log_prob, reference.log_prob(choice))
    torch.testing.assert_close(entropy, reference.entropy())
    greedy, _, _ = _choose(logits, None, True, None)
    assert torch.equal(greedy, logits.argmax(-1))
