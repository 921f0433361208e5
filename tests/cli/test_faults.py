"""The second hostile-input and fault audit, one section per class of problem.

Each CLI case asserts exit status 2 (130 for an interrupt), one line on stderr naming the
option or file and the problem, no traceback, and nothing created or changed in its folder."""

from __future__ import annotations

import json
import math
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from conftest import assert_refused, children, cli, default_sigint, snapshot, start_cli, wait_for

from mrta.bounds import CPSAT_MAX_TASKS
from mrta.generate import generate_instance
from mrta.instance import MAX_TASK_ROBOT_PAIRS, Instance, InstanceError, TaskGroup, save_instance
from mrta.training.checkpoint import read_checkpoint
from mrta.training.config import TrainConfig
from mrta.training.loop import train

TINY = ["--robots", "2", "--groups", "2", "--iterations", "1", "--rollouts", "2"]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("tiny") / "tiny.pt"
    train(TrainConfig(robots=2, groups=2, iterations=1, rollouts=2, validation_instances=1), out, progress=False)
    return out


@pytest.fixture
def folder(tmp_path, tiny) -> Path:
    """A folder with a 5x5 instance and a copy of the tiny checkpoint, as in the audit's reproducers."""
    save_instance(generate_instance(5, 5, 0), tmp_path / "inst5.json")
    (tmp_path / "tiny.pt").write_bytes(tiny.read_bytes())
    return tmp_path


def run_in(folder: Path, capsys, *args) -> tuple[int, str]:
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        return cli(capsys, *args)
    finally:
        os.chdir(cwd)


def refused_in(folder: Path, capsys, args, *needles: str) -> None:
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        assert_refused(capsys, folder, args, *needles)
    finally:
        os.chdir(cwd)


LINUX = pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux /proc")


def _tamper(source: Path, target: Path, change) -> Path:
    data = torch.load(source, weights_only=True)
    change(data)
    torch.save(data, target)
    return target


def _nan_moments(data):
    moments = next(iter(data["optimizer"]["state"].values()))
    moments["exp_avg"] = torch.full_like(moments["exp_avg"], math.nan)


# --------------------------------------------------------------------------- 1. nothing lost
@pytest.mark.parametrize(
    "args, needles",
    [
        (["train", *TINY, "--out", "run.csv"], ["--out run.csv", "ends in .pt"]),
        (["evaluate", "--instance", "inst5.json", "--methods", "random", "--out", "inst5.json"], ["input"]),
        (["evaluate", "--instance", "inst5.json", "--checkpoint", "tiny.pt", "--out", "tiny.pt"], ["input"]),
        (["generate", "--robots", "5", "--groups", "5", "--out", "tiny.pt"], ["--out tiny.pt", "exists already"]),
        (["generate", "--robots", "5", "--groups", "5", "--force", "--out", "tiny.pt"], []),  # told to: see below
        (["run", "--instance", "inst5.json", "--gantt", "inst5.json"], ["--gantt", "input"]),
        (["run", "--instance", "inst5.json", "--gantt", "tiny.pt"], ["--gantt tiny.pt", "exists already"]),
        (["train", *TINY, "--init-from", "tiny.pt", "--force", "--out", "tiny.pt"], ["--init-from", "--out"]),
        (["replication", "calibrate", "--out", "."], ["--out", "is a directory"]),
        (["generate", "--robots", "2", "--groups", "2", "--out", ""], ["--out ''", "empty"]),
    ],
)
def test_no_command_replaces_an_input_or_an_existing_file_unasked(folder, capsys, args, needles):
    if "--force" in args and args[0] == "generate":
        code, err = run_in(folder, capsys, *args)  # --force replaces a file that is no input of the command
        assert code == 0, err
        return
    refused_in(folder, capsys, args, *needles)


def test_a_new_training_run_never_replaces_its_log_or_config(folder, capsys):
    for companion in ("my.csv", "my.config.json"):
        (folder / companion).write_text("mine\n")
        refused_in(folder, capsys, ["train", *TINY, "--out", "my.pt"], "--out my.pt", companion, "--force")
        (folder / companion).unlink()


def test_special_files_are_refused_and_links_written_through(folder, capsys):
    os.mkfifo(folder / "fifo")
    refused_in(folder, capsys, ["evaluate", "--instance", "inst5.json", "--out", "fifo"], "not a regular file")
    (folder / "link.csv").symlink_to("target.csv")
    code, err = run_in(
        folder, capsys, "evaluate", "--instance", "inst5.json", "--methods", "random", "--out", "link.csv"
    )
    assert code == 0, err
    assert (folder / "link.csv").is_symlink() and (folder / "target.csv").read_text().startswith("method,")
    refused_in(folder, capsys, ["evaluate", "--instance", "inst5.json", "--out", "link.csv"], "exists already")


def test_a_missing_folder_is_created_and_said(folder, capsys):
    from mrta.cli import main

    code = main(["generate", "--robots", "2", "--groups", "2", "--out", str(folder / "new/deeper/i.json")])
    assert code == 0 and (folder / "new/deeper/i.json").exists()
    assert f"(created folder {folder / 'new'})" in capsys.readouterr().out


@pytest.mark.slow
@LINUX
def test_two_train_commands_started_together_leave_one_run(tmp_path):
    args = ["train", "--robots", "3", "--groups", "2", "--iterations", "40", "--rollouts", "2", "--out", "shared.pt"]
    runs = {seed: start_cli([*args, "--seed", str(seed)], tmp_path) for seed in (1, 2)}
    wait_for(lambda: any(p.poll() is not None for p in runs.values()))
    loser = next(seed for seed, p in runs.items() if p.poll() is not None)
    winner = 3 - loser
    err = runs[loser].stderr.read()
    assert runs[loser].returncode == 2 and err.count("\n") == 1, err
    assert "another training run is writing it" in err or "exist already" in err, err
    runs[winner].wait(120)
    assert runs[winner].returncode == 0
    assert read_checkpoint(tmp_path / "shared.pt")[1].seed == winner


def test_bound_on_a_chain_too_long_for_cpsat_is_one_line(tmp_path, capsys):
    n = CPSAT_MAX_TASKS + 1
    chain = {"format": "mrta-instance", "version": 1, "robots": 2}
    chain["groups"] = [{"workloads": [100.0] * n, "edges": [[i, i + 1] for i in range(n - 1)]}]
    (tmp_path / "chain.json").write_text(json.dumps(chain))
    assert_refused(capsys, tmp_path, ["bound", "--instance", tmp_path / "chain.json"], "chain.json", "CP-SAT takes")
    code, _ = cli(capsys, "bound", "--instance", tmp_path / "chain.json", "--time-limit", "0")
    assert code == 0


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--decision-interval", "1e17"], "--decision-interval: must be at most"),
        (["--decision-interval", "1e-320"], "--decision-interval must be 0 (event-driven)"),
        (["--alpha", "1e308"], "--alpha: must be at most"),
        (["--beta", "1e308"], "--beta: must be at most"),
        (["--noise-std", "1e308"], "--noise-std: must be at most"),
        (["--transfer-time", "1e308"], "--transfer-time: must be at most"),
        (["--depot-transfer-time", "1e308"], "--depot-transfer-time: must be at most"),
        (["--rate", "1e-320"], "--rate: must be at least"),
        (["--congestion-spread", "1e308", "--seed", "1"], "--congestion-spread: must be at most"),
        (["--threads", "100000"], "--threads: must be at most"),
        (["--seed", "18446744073709551616"], "--seed: must be at most"),
    ],
)
def test_run_refuses_extreme_models_in_one_line(folder, capsys, args, needle):
    refused_in(folder, capsys, ["run", "--instance", "inst5.json", *args], needle)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--decision-interval", "1e-300"], "--decision-interval must be 0"),
        (["--workers", "100000"], "--workers: must be at most"),
        (["--workers", "2e10"], "--workers: expected an integer"),
    ],
)
def test_bound_refuses_extreme_options_in_one_line(folder, capsys, args, needle):
    refused_in(folder, capsys, ["bound", "--instance", "inst5.json", *args], needle)


# --------------------------------------------------------------------------- 3. silently wrong
def test_an_instance_file_given_twice_is_refused(folder, capsys):
    refused_in(folder, capsys, ["evaluate", "--instance", "inst5.json", "./inst5.json"], "given more than once")


def test_a_checkpoint_label_never_shadows_a_method(folder, capsys):
    from mrta.cli import main

    (folder / "srpt").write_bytes((folder / "tiny.pt").read_bytes())
    inst, srpt = str(folder / "inst5.json"), str(folder / "srpt")
    code = main(["evaluate", "--instance", inst, "--methods", "srpt", "--checkpoint", srpt, "--workers", "1"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    lines = captured.out.splitlines()
    assert lines[1].startswith("srpt ") and lines[2].startswith(f"{srpt} "), captured.out  # the name is taken


@pytest.mark.parametrize(
    "change, needle",
    [
        (_nan_moments, "optimizer state has non-finite values"),
        (lambda d: d.update(best_validation="big"), "best_validation 'big' is not a completion time"),
        (lambda d: d.update(log="not a list"), "its log is not a list of rows"),
        (lambda d: d["log"][0].update(colour="red"), "unknown column(s) ['colour']"),
        (lambda d: d["log"].append(dict(d["log"][0])), "2 rows for 1 completed iterations"),
        (lambda d: d.update(torch_rng=[1, 2]), "torch_rng"),
    ],
)
def test_resume_refuses_a_damaged_checkpoint_before_advancing(folder, capsys, change, needle):
    bad = _tamper(folder / "tiny.pt", folder / "bad.pt", change)
    refused_in(folder, capsys, ["train", "--resume", "--iterations", "2", "--out", "bad.pt"], "bad.pt", needle)
    assert bad.read_bytes() == (folder / "bad.pt").read_bytes()


@pytest.mark.slow
@LINUX
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupt_stops_cpsat_at_once(folder, signum):
    proc = start_cli(["bound", "--instance", "inst5.json", "--time-limit", "25", "--wall-time"], folder)
    wait_for(lambda: "ortools" in Path(f"/proc/{proc.pid}/maps").read_text())
    time.sleep(2.0)  # the model of a 5x5 instance is built in milliseconds: the search is running
    proc.send_signal(signum)
    proc.wait(8)  # CP-SAT's search stops at once (it took 16 s to stop on SIGTERM)
    err = proc.stderr.read()
    assert proc.returncode == 130 and err.count("\n") == 1 and "interrupted" in err, err


# --------------------------------------------------------------------------- 4. limits, faults, names
def test_an_instance_beyond_the_task_robot_limit_is_refused_before_allocating(tmp_path, capsys):
    with pytest.raises(InstanceError, match="task-robot pairs"):
        Instance(10_000, tuple(TaskGroup((1.0,) * 10) for _ in range(MAX_TASK_ROBOT_PAIRS // 100_000 + 1)))
    big = {"format": "mrta-instance", "version": 1, "robots": 10000, "groups": [{"workloads": [1.0] * 1001}]}
    (tmp_path / "big.json").write_text(json.dumps(big))
    assert_refused(capsys, tmp_path, ["run", "--instance", tmp_path / "big.json"], "big.json", "task-robot pairs")


@pytest.mark.parametrize(
    "args, needle",
    [
        (["evaluate", "--robots", "10000", "--groups", "10000"], "--robots 10000 --groups 10000"),
        (["train", "--robots", "10000", "--groups", "10000", "--out", "x.pt"], "--robots"),
        (["generate", "--robots", "10000", "--groups", "10000", "--out", "x.json"], "--robots 10000 --groups 10000"),
        (["train", *TINY, "--embed", "100000", "--hidden", "100000", "--out", "x.pt"], "--embed: at most 1024"),
        (["train", *TINY, "--learning-rate", "1e308", "--out", "x.pt"], "--learning-rate: must be at most 1"),
        (["train", *TINY, "--seed", "18446744073709551616", "--out", "x.pt"], "--seed: must be at most"),
        (["run", "--instance", "/dev/zero"], "/dev/zero: larger than 64 MiB"),
        (["run", "--instance", ""], "'': an empty file name"),
        (["evaluate", "--instance", ""], "'': an empty file name"),
    ],
)
def test_sizes_beyond_the_limits_are_one_line_before_any_work(folder, capsys, args, needle):
    refused_in(folder, capsys, args, needle)


def test_a_gantt_chart_of_too_many_robots_is_refused_before_the_run(tmp_path, capsys):
    wide = {"format": "mrta-instance", "version": 1, "robots": 10000, "groups": [{"workloads": [1.0] * 10}]}
    (tmp_path / "wide.json").write_text(json.dumps(wide))
    args = ["run", "--instance", tmp_path / "wide.json", "--gantt", tmp_path / "g.png"]
    assert_refused(capsys, tmp_path, args, "--gantt", "10000 robots")


def test_calibrate_checks_its_output_before_the_fit(tmp_path, capsys):
    (tmp_path / "fit.json").write_text("{}\n")
    args = ["replication", "calibrate", "--out", tmp_path / "fit.json"]
    assert_refused(capsys, tmp_path, args, "--out", "exists already")


@pytest.mark.slow
@LINUX
def test_a_killed_evaluate_worker_is_one_line_naming_the_job(tmp_path):
    proc = start_cli(
        ["evaluate", "--robots", "20", "--groups", "40", "--instances", "50", "--workers", "2", "--out", "rows.csv"],
        tmp_path,
    )
    wait_for(lambda: len(children(proc.pid)) >= 2)
    os.kill(children(proc.pid)[0], signal.SIGKILL)
    proc.wait(60)
    err = proc.stderr.read()
    assert proc.returncode == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    assert "a worker process died" in err and "job" in err and "nothing was written" in err
    assert not (tmp_path / "rows.csv").exists()


@pytest.mark.slow
@LINUX
def test_an_interrupt_before_the_first_checkpoint_leaves_nothing(tmp_path):
    proc = start_cli(["train", "--robots", "20", "--groups", "20", "--rollouts", "64", "--out", "early.pt"], tmp_path)
    wait_for(lambda: (tmp_path / ".early.pt.lock").exists())  # the run has started
    time.sleep(1.0)  # inside the first iteration (64 rollouts of 20x20 take far longer)
    proc.send_signal(signal.SIGINT)
    proc.wait(60)
    err = proc.stderr.read().strip().splitlines()[-1]
    assert proc.returncode == 130 and "no iteration was completed; nothing was written" in err, err
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith(".")) == []  # the lock file aside


@pytest.mark.slow
@LINUX
def test_an_interrupt_while_the_command_loads_is_one_line(tmp_path):
    proc = start_cli(["evaluate", "--robots", "2", "--groups", "2", "--instances", "1"], tmp_path)
    time.sleep(0.35)  # past the interpreter's own start, inside the package's imports or the run
    proc.send_signal(signal.SIGINT)
    proc.wait(30)
    err = proc.stderr.read()
    assert "Traceback" not in err and err.count("\n") <= 1, err


@pytest.mark.slow
@LINUX
@pytest.mark.parametrize(
    "args, name",
    [
        (["generate", "--robots", "20", "--groups", "20", "--out", "i.json"], "i.json"),
        (["evaluate", "--instances", "50", "--methods", "random", "--out", "rows.csv"], "rows.csv"),
        (["run", "--instance", "inst5.json", "--gantt", "g.png"], "g.png"),
    ],
)
def test_a_full_disk_names_the_file_and_keeps_what_was_there(folder, args, name):
    import matplotlib.font_manager  # noqa: F401  (builds matplotlib's font cache now, not under the child's limit)

    before = snapshot(folder)

    def small_files() -> None:
        default_sigint()
        resource.setrlimit(resource.RLIMIT_FSIZE, (2000, 2000))  # writes past 2000 bytes fail with EFBIG

    proc = subprocess.run(
        [sys.executable, "-m", "mrta.cli", *args], cwd=folder, capture_output=True, text=True, preexec_fn=small_files
    )
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert name in proc.stderr and "File too large" in proc.stderr and "Traceback" not in proc.stderr
    assert snapshot(folder) == before
