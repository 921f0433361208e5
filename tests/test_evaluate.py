from __future__ import annotations

import csv

import numpy as np
import pytest

from mrta.evaluate import evaluate, run_episode, write_csv
from mrta.execution import ExecutionModel
from mrta.generate import generate_instance, instance_set
from mrta.schedulers import make_scheduler
from mrta.stats import paired_difference, summarize

INSTANCES = instance_set("test", 4, 4, 4)
MODEL = ExecutionModel(noise_std=500.0)


def test_rows_cover_every_method_instance_and_seed():
    rows = evaluate(["random", "mininterfere"], INSTANCES, MODEL, seeds=(0, 1), workers=1)
    assert len(rows) == 2 * 4 * 2
    assert [r.method for r in rows[:8]] == ["random"] * 8
    assert {(r.instance, r.seed) for r in rows} == {(i, s) for i in range(4) for s in (0, 1)}
    assert all(r.decisions == INSTANCES[r.instance].num_tasks for r in rows)


def test_parallel_and_serial_runs_agree():
    serial = evaluate(["random", "gch"], INSTANCES, MODEL, seeds=(3,), workers=1)
    parallel = evaluate(["random", "gch"], INSTANCES, MODEL, seeds=(3,), workers=2)
    key = lambda r: (r.method, r.instance, r.seed, r.average_completion, r.makespan)  # noqa: E731
    assert [key(r) for r in serial] == [key(r) for r in parallel]


def test_common_random_numbers():
    # The harness's episode (seed, index) is exactly the one run by hand with that seed.
    rows = evaluate(["mininterfere"], INSTANCES, MODEL, seeds=(7,), workers=1)
    by_hand, _ = run_episode(INSTANCES[2], make_scheduler("mininterfere"), MODEL, seed=(7, 2))
    assert rows[2].average_completion == by_hand.average_completion
    # The noise depends on (seed, task, coalition slot) only: wherever two methods gave a task the same number
    # of robots, its robots took the same times, whatever else the methods did.
    runs = [
        run_episode(INSTANCES[0], make_scheduler(m), MODEL, seed=(0, 0), scheduler_seed=s)[0]
        for m, s in [("random", 1), ("random", 2), ("gch", 0), ("mininterfere", 0)]
    ]
    durations = [_durations_by_task(r) for r in runs]
    shared = 0
    for a in durations:
        for b in durations:
            for task in a:
                if len(a[task]) == len(b[task]):
                    np.testing.assert_allclose(a[task], b[task], rtol=1e-12)
                    shared += 1
    assert shared > len(durations) * len(durations[0])


def _durations_by_task(result):
    out = {}
    for p in result.schedule:
        out.setdefault(p.task, []).append(p.end - p.work_start)
    return {t: sorted(v) for t, v in out.items()}


def test_csv_and_summary(tmp_path):
    rows = evaluate(["random", "mininterfere"], INSTANCES, MODEL, seeds=(0,), workers=1)
    path = tmp_path / "rows.csv"
    write_csv(rows, path)
    with path.open() as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == len(rows)
    assert set(table[0]) >= {
        "method",
        "robots",
        "groups",
        "instance",
        "seed",
        "average_completion",
        "makespan",
        "decisions",
        "mean_decision_ms",
    }
    summary = summarize(rows)
    assert [s.method for s in summary] == ["random", "mininterfere"]
    mini = [r.average_completion for r in rows if r.method == "mininterfere"]
    assert summary[1].mean == pytest.approx(np.mean(mini)) and summary[1].episodes == 4
    diff, half = paired_difference(rows, "random", "mininterfere")
    rand = [r.average_completion for r in rows if r.method == "random"]
    assert diff == pytest.approx(np.mean(rand) - np.mean(mini)) and half > 0


def test_a_scheduler_instance_a_factory_and_a_name_are_all_methods():
    instances = instance_set("test", 3, 3, 2)
    instance_rows = evaluate({"mine": make_scheduler("srpt")}, instances, workers=2)
    factory_rows = evaluate({"mine": lambda: make_scheduler("srpt")}, instances, workers=1)
    named_rows = evaluate(["srpt"], instances, workers=1)
    assert [r.average_completion for r in instance_rows] == [r.average_completion for r in factory_rows]
    assert [r.average_completion for r in instance_rows] == [r.average_completion for r in named_rows]
    with pytest.raises(TypeError, match="registry name, a Scheduler or a function"):
        evaluate({"bad": 3}, instances, workers=1)


def test_a_progress_bar_changes_nothing_but_the_jobs(capsys):
    instances = instance_set("test", 3, 2, size=3)
    quiet = evaluate(["gch", "srpt"], instances, workers=2)
    shown = evaluate(["gch", "srpt"], instances, workers=2, progress=True)
    untimed = [[(r.method, r.instance, r.average_completion, r.makespan) for r in rows] for rows in (quiet, shown)]
    assert untimed[0] == untimed[1] and "evaluate" in capsys.readouterr().err


@pytest.mark.parametrize(
    "kwargs, error, needle",
    [
        (dict(seeds=[0, 0]), ValueError, "0 given more than once"),
        (dict(seeds=[]), ValueError, "at least one seed"),
        (dict(seeds=[-1]), ValueError, "seeds: each seed"),
        (dict(seeds=[2**64]), ValueError, "seeds: each seed"),
        (dict(instances=[]), ValueError, "at least one instance"),
        (dict(instances=["inst.json"]), TypeError, "not an Instance"),
        (dict(workers=-2), ValueError, "workers"),
        (dict(workers=0), ValueError, "workers"),
        (dict(methods=[]), ValueError, "at least one method"),
        (dict(model={"noise_std": 0}), TypeError, "ExecutionModel"),
    ],
)
def test_evaluate_refuses_what_the_cli_refuses(kwargs, error, needle):
    args = {"methods": ["srpt"], "instances": [generate_instance(2, 2, 0)], "workers": 1, **kwargs}
    with pytest.raises(error, match=needle):
        evaluate(**args)
