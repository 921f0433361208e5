from __future__ import annotations

from pathlib import Path

import numpy as np
import psplib
import pytest

from mrta.cli import main
from mrta.evaluate import run_episode
from mrta.execution import ExecutionModel
from mrta.formats import format_of, read_project_file
from mrta.instance import InstanceError, load_instance
from mrta.schedulers import make_scheduler

DATA = Path(__file__).parent / "data" / "psplib"
FILES = {"j301_1.sm": "psplib", "m11_1.mm": "psplib", "RG300_1.rcp": "patterson", "MPLIB1_Set1_0.rcmp": "mplib"}


def reachable(successors: list[list[int]]) -> np.ndarray:
    n = len(successors)
    out = np.zeros((n, n), dtype=bool)
    for a in range(n):
        stack = list(successors[a])
        while stack:
            b = stack.pop()
            if not out[a, b]:
                out[a, b] = True
                stack.extend(successors[b])
    return out


@pytest.mark.parametrize("name", FILES)
def test_each_project_is_a_group_and_every_precedence_between_real_activities_is_kept(name):
    """The kept activities' workloads are their durations x 1000, and one kept activity precedes another, directly
    or through others, exactly when it does in the file (the dropped zero-duration ones included)."""
    parsed = psplib.parse(DATA / name, instance_format=FILES[name])
    instance = read_project_file(DATA / name, robots=5)
    assert instance.num_groups == len(parsed.projects) and instance.num_robots == 5
    before = reachable([a.successors for a in parsed.activities])
    for project, group in zip(parsed.projects, instance.groups, strict=True):
        kept = [a for a in project.activities if parsed.activities[a].modes[0].duration > 0]
        assert group.workloads == tuple(1000.0 * parsed.activities[a].modes[0].duration for a in kept)
        after = reachable([list(s) for s in group.successors])
        assert np.array_equal(after, before[np.ix_(kept, kept)])


def test_a_multi_project_file_schedules_and_round_trips(tmp_path):
    out = tmp_path / "mplib.json"
    assert main(["import", str(DATA / "MPLIB1_Set1_0.rcmp"), "--robots", "10", "--out", str(out)]) == 0
    instance = load_instance(out)
    assert instance == read_project_file(DATA / "MPLIB1_Set1_0.rcmp", 10)
    assert [g.num_tasks for g in instance.groups] == [60] * 6
    result, _ = run_episode(instance, make_scheduler("srpt"), ExecutionModel(), seed=0)
    assert np.isfinite(result.average_completion)
    half = read_project_file(DATA / "MPLIB1_Set1_0.rcmp", 10, workload_per_period=500.0)
    assert half.groups[0].workloads == tuple(w / 2 for w in instance.groups[0].workloads)


def test_the_format_is_named_by_the_ending_or_given():
    assert [format_of(n) for n in FILES] == list(FILES.values())
    with pytest.raises(InstanceError, match=r"notes.txt: no format is known by the ending '.txt'"):
        format_of("notes.txt")


@pytest.mark.parametrize(
    "args, message",
    [
        (["notes.md"], "notes.md: no format is known by the ending '.md'"),
        (["notes.md", "--format", "psplib"], "notes.md: not a valid psplib file"),
        (["missing.sm"], "missing.sm: cannot be read"),
        ([str(DATA / "j301_1.sm"), "--workload-per-period", "0"], "--workload-per-period"),
    ],
)
def test_a_bad_file_or_option_is_one_line_and_writes_nothing(tmp_path, capsys, args, message):
    out = tmp_path / "x.json"
    (tmp_path / "notes.md").write_text("# not a project\n")
    args = [str(tmp_path / a) if a in ("notes.md", "missing.sm") else a for a in args]
    try:
        code = main(["import", *args, "--robots", "3", "--out", str(out)])
    except SystemExit as stop:  # argparse's own refusals
        code = stop.code
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and not out.exists()
