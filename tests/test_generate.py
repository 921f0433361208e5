import numpy as np
import pytest

from mrta.generate import GeneratorConfig, generate_group, generate_instance, instance_set, training_stream
from mrta.instance import Instance


def weakly_connected(group) -> bool:
    n = group.num_tasks
    neighbours = [set() for _ in range(n)]
    for u, v in group.edges:
        neighbours[u].add(v)
        neighbours[v].add(u)
    seen, stack = {0}, [0]
    while stack:
        for w in neighbours[stack.pop()] - seen:
            seen.add(w)
            stack.append(w)
    return len(seen) == n


@pytest.mark.parametrize("p", [0.0, 0.1, 0.3, 1.0])
def test_groups_follow_the_paper_distribution(p):
    rng = np.random.default_rng(0)
    config = GeneratorConfig(edge_probability=p)
    sizes = []
    for _ in range(300):
        g = generate_group(rng, config)
        sizes.append(g.num_tasks)
        assert 2 <= g.num_tasks <= 15
        assert all(1000 <= w <= 10000 for w in g.workloads)
        assert weakly_connected(g)
    assert min(sizes) == 2 and max(sizes) == 15


def test_edge_probability_one_gives_a_tournament_order():
    g = generate_group(np.random.default_rng(1), GeneratorConfig(edge_probability=1.0))
    n = g.num_tasks
    assert len(g.edges) == n * (n - 1) // 2
    assert sorted(g.levels) == list(range(n))


def test_same_seed_same_instance():
    assert generate_instance(5, 5, 42) == generate_instance(5, 5, 42)
    assert generate_instance(5, 5, 42) != generate_instance(5, 5, 43)


def test_named_sets_are_fixed_and_prefix_stable():
    small = instance_set("test", 5, 5, 3)
    large = instance_set("test", 5, 5, 10)
    assert small == large[:3]
    assert all(isinstance(i, Instance) and i.num_robots == 5 and i.num_groups == 5 for i in large)
    validation = instance_set("validation", 5, 5, 3)
    assert all(a != b for a in validation for b in large)


def test_training_stream_is_seeded_and_fresh():
    a = training_stream(3, 3)
    b = training_stream(3, 3)
    first = [next(a) for _ in range(3)]
    assert first == [next(b) for _ in range(3)]
    assert first[0] != first[1]
