import json
import math

import pytest

from mrta.instance import Instance, InstanceError, TaskGroup, instance_from_dict, load_instance, save_instance


def valid_dict():
    return {
        "format": "mrta-instance",
        "version": 1,
        "robots": 2,
        "groups": [{"workloads": [3000, 1000, 2000], "edges": [[0, 1], [0, 2]]}, {"workloads": [5000], "edges": []}],
    }


def test_derived_structure():
    g = TaskGroup((1.0, 2.0, 3.0, 4.0), ((0, 1), (0, 2), (1, 3), (2, 3)))
    assert g.successors == ((1, 2), (3,), (3,), ())
    assert g.predecessors == ((), (0,), (0,), (1, 2))
    assert g.topological_order == (0, 1, 2, 3)
    assert g.levels == (2, 1, 1, 0)
    inst = Instance(3, (g, TaskGroup((5.0,))))
    assert inst.num_tasks == 5
    assert inst.group_offsets.tolist() == [0, 4, 5]
    assert inst.task_group.tolist() == [0, 0, 0, 0, 1]
    assert inst.edge_index.shape == (2, 4)


def test_levels_follow_longest_path():
    # 0 -> 1 -> 2 and a shortcut 0 -> 2: the longest path decides.
    g = TaskGroup((1.0, 1.0, 1.0), ((0, 1), (1, 2), (0, 2)))
    assert g.levels == (2, 1, 0)


def test_round_trip(tmp_path):
    inst = instance_from_dict(valid_dict())
    path = tmp_path / "inst.json"
    save_instance(inst, path)
    assert load_instance(path) == inst
    assert json.loads(path.read_text())["version"] == 1


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda d: d["groups"][0].update(edges=[[0, 1], [1, 2], [2, 0]]), "cycle through tasks 0 -> 1 -> 2 -> 0"),
        (lambda d: d["groups"][0].update(edges=[[1, 1]]), "self-loop on task 1"),
        (lambda d: d["groups"][0].update(edges=[[0, 1], [0, 1]]), "duplicate edge (0, 1)"),
        (lambda d: d["groups"][0].update(edges=[[0, 7]]), "unknown task 7"),
        (lambda d: d["groups"][0].update(workloads=[3000, -5, 2000]), "task 1: workload -5.0 is not positive"),
        (lambda d: d["groups"][0].update(workloads=[3000, 0, 2000]), "task 1: workload 0.0 is not positive"),
        (lambda d: d["groups"][1].update(workloads=[math.inf]), "group 1, task 0: workload inf is not finite"),
        (lambda d: d["groups"][1].update(workloads=[]), "group 1: empty task group"),
        (lambda d: d.update(robots=0), "robots: 0 is out of range"),
        (lambda d: d.update(robots=2.5), "robots: expected an integer"),
        (lambda d: d.pop("robots"), "missing field 'robots'"),
        (lambda d: d["groups"][0].pop("workloads"), "group 0: missing field 'workloads'"),
        (lambda d: d.update(colour="red"), "unknown key(s) 'colour'"),
        (lambda d: d["groups"][0].update(deadline=3), "group 0: unknown key(s) 'deadline'"),
        (lambda d: d.update(version=2), "unsupported version 2"),
        (lambda d: d.update(format="other"), "format is 'other'"),
        (lambda d: d.update(groups=[]), "at least one task group"),
        (lambda d: d["groups"][0].update(workloads=[3000, "x", 2000]), "task 1: workload 'x' is not a number"),
        (lambda d: d["groups"][0].update(edges=[[0, 1, 2]]), "not a pair of task indices"),
    ],
)
def test_invalid_input_names_the_problem(mutate, message):
    data = valid_dict()
    mutate(data)
    with pytest.raises(InstanceError) as err:
        instance_from_dict(data)
    assert message in str(err.value)


def test_cycle_in_larger_graph_names_only_its_tasks():
    with pytest.raises(InstanceError, match=r"cycle through tasks 2 -> 3 -> 4 -> 2"):
        TaskGroup((1.0,) * 5, ((0, 1), (1, 2), (2, 3), (3, 4), (4, 2)))


def test_file_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(InstanceError, match="bad.json: not valid JSON"):
        load_instance(bad)
    with pytest.raises(InstanceError, match="missing.json: cannot read"):
        load_instance(tmp_path / "missing.json")
    d = valid_dict()
    d["groups"][0]["edges"] = [[0, 1], [1, 0]]
    bad.write_text(json.dumps(d))
    with pytest.raises(InstanceError, match=r"bad.json: group 0: precedence cycle"):
        load_instance(bad)


def test_instances_are_immutable():
    inst = instance_from_dict(valid_dict())
    with pytest.raises(AttributeError):
        inst.num_robots = 3
