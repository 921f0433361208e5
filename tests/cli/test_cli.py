import json
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import assert_refused, cli

from mrta.cli import main
from mrta.instance import load_instance


def test_generate_then_run_with_gantt(tmp_path, capsys):
    inst = tmp_path / "inst.json"
    assert main(["generate", "--robots", "3", "--groups", "2", "--seed", "0", "--out", str(inst)]) == 0
    assert load_instance(inst).num_robots == 3
    chart = tmp_path / "gantt.png"
    assert main(["run", "--instance", str(inst), "--method", "gch", "--seed", "1", "--gantt", str(chart)]) == 0
    out = capsys.readouterr().out
    assert "average completion" in out and "makespan" in out
    assert chart.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_run_prints_the_same_numbers_for_the_same_seed(tmp_path, capsys):
    inst = tmp_path / "inst.json"
    main(["generate", "--robots", "3", "--groups", "3", "--out", str(inst)])
    capsys.readouterr()
    outputs = []
    for _ in range(2):
        main(["run", "--instance", str(inst), "--method", "random", "--seed", "4", "--release", "coalition"])
        outputs.append([line for line in capsys.readouterr().out.splitlines() if "time" not in line])
    assert outputs[0] == outputs[1]


def test_evaluate_writes_a_table(tmp_path, capsys):
    out = tmp_path / "rows.csv"
    code = main(
        [
            "evaluate",
            "--methods",
            "random",
            "mininterfere",
            "--robots",
            "3",
            "--groups",
            "3",
            "--instances",
            "2",
            "--workers",
            "1",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    assert "mininterfere" in capsys.readouterr().out
    assert len(out.read_text().splitlines()) == 1 + 2 * 2


@pytest.mark.slow
def test_invalid_instance_is_a_clear_error_without_traceback(tmp_path):
    bad = tmp_path / "cyclic.json"
    bad.write_text(
        json.dumps(
            {
                "format": "mrta-instance",
                "version": 1,
                "robots": 2,
                "groups": [{"workloads": [1, 2], "edges": [[0, 1], [1, 0]]}],
            }
        )
    )
    proc = subprocess.run(
        [sys.executable, "-m", "mrta.cli", "run", "--instance", str(bad)], capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert "precedence cycle through tasks 0 -> 1 -> 0" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_zero_robots_and_missing_file(tmp_path, capsys):
    bad = tmp_path / "none.json"
    bad.write_text(json.dumps({"format": "mrta-instance", "version": 1, "robots": 0, "groups": [{"workloads": [1]}]}))
    assert main(["run", "--instance", str(bad)]) == 2
    assert "robots: 0 is out of range" in capsys.readouterr().err
    assert main(["run", "--instance", str(tmp_path / "nope.json")]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_methods_lists_every_scheduler_with_its_origin(capsys):
    from mrta.schedulers import SCHEDULERS

    assert main(["methods"]) == 0
    lines = capsys.readouterr().out.splitlines()
    for name in SCHEDULERS:
        assert any(line.startswith(name + " ") for line in lines)
    assert any(line.startswith("srpt") and "[ours]" in line for line in lines)
    assert any(line.startswith("gch") and "[paper]" in line for line in lines)


def test_bound_prints_every_bound_below_a_noise_free_run(tmp_path, capsys):
    inst = tmp_path / "inst.json"
    main(["generate", "--robots", "2", "--groups", "2", "--seed", "3", "--out", str(inst)])
    capsys.readouterr()
    assert main(["bound", "--instance", str(inst), "--time-limit", "0.2", "--colgen-rounds", "50"]) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines() if line.endswith(str(inst))]
    assert [r[0] for r in rows] == ["closed-form", "cp-sat", "colgen", "best"]
    assert rows[1][2] in ("optimal", "feasible", "bound")
    assert float(rows[3][1]) == max(float(r[1]) for r in rows[:3])  # the largest proven bound, named
    assert main(["run", "--instance", str(inst), "--method", "srpt", "--noise-std", "0"]) == 0
    run = float(next(line for line in capsys.readouterr().out.splitlines() if "average" in line).split()[-1])
    assert all(float(r[1]) <= run for r in rows)


def test_evaluate_compares_checkpoints_with_methods_by_file_name(tmp_path, capsys):
    code = main(
        ["evaluate", "--checkpoint", "results/checkpoints/ablation/paper-no-free-input/5x5.pt", "--methods", "srpt"]
        + ["--robots", "5", "--groups", "5", "--instances", "2", "--workers", "1"]
    )
    out = capsys.readouterr().out
    assert code == 0 and "5x5.pt" in out and "srpt" in out
    assert main(["evaluate", "--checkpoint", str(tmp_path / "none.pt"), "--instances", "2"]) == 2
    assert "none.pt" in capsys.readouterr().err


def test_run_writes_the_schedule_a_user_can_load(tmp_path, capsys):
    import json

    from mrta.cli import main
    from mrta.generate import generate_instance
    from mrta.instance import save_instance
    from mrta.stats import read_table

    save_instance(generate_instance(3, 2, 0), tmp_path / "i.json")
    base = ["run", "--instance", str(tmp_path / "i.json"), "--schedule-out"]
    assert main([*base, str(tmp_path / "s.csv")]) == 0 and main([*base, str(tmp_path / "s.json")]) == 0
    rows, parts = read_table(tmp_path / "s.csv"), json.loads((tmp_path / "s.json").read_text())
    assert len(rows) == len(parts) > 0 and float(rows[0]["end"]) == parts[0]["end"]
    assert set(parts[0]) == {"robot", "task", "group", "transfer_start", "work_start", "end"}
    assert main([*base, str(tmp_path / "s.txt")]) == 2 and "give a .csv or a .json" in capsys.readouterr().err
    assert main([*base, str(tmp_path / "s.csv")]) == 2 and "exists already" in capsys.readouterr().err


def test_evaluate_reports_methods_in_the_order_given_with_a_paired_versus_column(capsys):
    argv = ["evaluate", "--methods", "srpt", "gch", "mininterfere", "--robots", "3", "--groups", "2"]
    assert main([*argv, "--instances", "4", "--workers", "1", "--versus", "mininterfere"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].endswith("vs mininterfere (paired)")
    assert [line.split()[0] for line in lines[1:4]] == ["srpt", "gch", "mininterfere"]
    assert lines[3].endswith("(reference)") and "% ±" in lines[1] and "negative: better" in lines[4]
    assert main([*argv, "--instances", "2", "--versus", "cpath"]) == 2
    assert "--versus cpath: not among the evaluated methods (srpt, gch, mininterfere)" in capsys.readouterr().err


def test_the_parser_loads_no_torch():
    # `mrta --help`, `mrta generate` and `mrta methods` need no network, so they start without loading torch
    code = "import sys; from mrta.cli import build_parser; build_parser(); print('torch' in sys.modules)"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip() == "False"


@pytest.mark.slow  # an exact search
def test_solve_writes_a_schedule_that_run_replays_to_its_objective(tmp_path, capsys):
    instance, actions = str(tmp_path / "i.json"), str(tmp_path / "best.json")
    main(["generate", "--robots", "2", "--groups", "2", "--seed", "3", "--out", instance])
    capsys.readouterr()
    assert main(["solve", "--instance", instance, "--schedule-out", actions, "--nodes", "100000"]) == 0
    out = capsys.readouterr().out
    lines = dict(line.split(None, 1) for line in out.splitlines() if line and not line.startswith("wrote"))
    assert lines["status"] == "optimal" and lines["gap"] == "0.00%"
    objective = lines["objective"].split()[0]
    assert main(["run", "--instance", instance, "--replay", actions, "--noise-std", "0"]) == 0
    out = capsys.readouterr().out
    assert f"average completion  {objective}" in out and "episode             noise-free" in out
    assert main(["run", "--instance", instance, "--method", "srpt", "--seed", "4"]) == 0
    assert "episode             seed 4 of the noisy model" in capsys.readouterr().out


def test_solve_refuses_what_it_cannot_do_in_one_line(tmp_path, capsys):
    instance = tmp_path / "i.json"
    assert cli(capsys, "generate", "--robots", 2, "--groups", 13, "--seed", 3, "--out", instance)[0] == 0
    assert_refused(capsys, tmp_path, ["solve", "--instance", instance], "at most 12 groups")
    assert_refused(capsys, tmp_path, ["solve", "--instance", instance, "--seed", 2], "--seed needs --hindsight")
    (tmp_path / "bad.json").write_text('{"format": "mrta-actions", "actions": [[1]]}')
    assert_refused(capsys, tmp_path, ["run", "--instance", instance, "--replay", tmp_path / "bad.json"],
                   "--replay", "bad.json")  # fmt: skip


def test_run_searches_over_the_policy_and_never_does_worse_without_noise(tmp_path, capsys):
    inst = tmp_path / "inst.json"
    checkpoint = str(Path(__file__).resolve().parents[2] / "results" / "checkpoints" / "slim" / "3x3-own.pt")
    main(["generate", "--robots", "3", "--groups", "3", "--seed", "2", "--out", str(inst)])
    values = []
    for extra in ([], ["--best-of", "4"]):
        assert main(["run", "--instance", str(inst), "--checkpoint", checkpoint, "--noise-std", "0", *extra]) == 0
        out = capsys.readouterr().out
        values.append(float(next(line for line in out.splitlines() if "average completion" in line).split()[-1]))
    assert values[1] <= values[0] * (1 + 1e-9)  # the search keeps the greedy episode among its candidates
