"""The second hostile-input and fault audit (issue 16), one section per class of problem.

Each CLI case asserts exit status 2 (130 for an interrupt), one line on stderr naming the
option or file and the problem, no traceback, and nothing created or changed in its folder.
"""

from __future__ import annotations

import json
import math
import os
import resource
import signal
import subprocess
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import assert_refused, children, cli, default_sigint, snapshot, start_cli, wait_for

from mrta.bounds import CPSAT_MAX_TASKS, cpsat_bound
from mrta.evaluate import evaluate, run_episode
from mrta.execution import ExecutionModel, USLDuration
from mrta.files import OutputError, atomic_write_text, check_output
from mrta.generate import generate_instance
from mrta.gym import MRTAGymEnv
from mrta.instance import MAX_TASK_ROBOT_PAIRS, Instance, InstanceError, TaskGroup, save_instance
from mrta.schedulers import make_scheduler
from mrta.sim import RUNNING, MRTAEnv, SetParallelism
from mrta.training.checkpoint import RunLocked, read_checkpoint
from mrta.training.config import TrainConfig
from mrta.training.loop import train

TINY = ["--robots", "2", "--groups", "2", "--iterations", "1", "--rollouts", "2"]
LINUX = pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux /proc")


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


def test_writes_never_replace_a_file_that_appeared_meanwhile(tmp_path):
    target = tmp_path / "out.csv"
    checked = check_output(target)  # nothing there yet
    target.write_text("another process\n")
    with pytest.raises(OutputError, match="exists already"):
        atomic_write_text(checked.target, "ours\n", replace=False)
    assert target.read_text() == "another process\n" and [p.name for p in tmp_path.iterdir()] == ["out.csv"]


def test_two_runs_into_one_checkpoint_cannot_both_write_it(tmp_path):
    config = TrainConfig(robots=2, groups=2, iterations=3, rollouts=2, validation_instances=1)
    out = tmp_path / "shared.pt"
    errors: list[BaseException] = []
    started = threading.Event()

    def second() -> None:
        started.wait()
        try:
            train(replace(config, seed=2), out, progress=False)
        except BaseException as exc:
            errors.append(exc)

    from filelock import FileLock

    with FileLock(tmp_path / ".shared.pt.lock"):  # the first run holds the lock, as a running one does
        thread = threading.Thread(target=second)
        thread.start()
        started.set()
        thread.join()
    assert len(errors) == 1 and isinstance(errors[0], RunLocked) and "another training run" in str(errors[0])
    assert not out.exists()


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


# --------------------------------------------------------------------------- 2. the simulator and the bounds
def test_a_huge_interval_still_decides_only_at_ticks():
    instance = generate_instance(5, 5, 0)
    for interval in (1e11, 1e12):
        result, _ = run_episode(instance, make_scheduler("mininterfere"), ExecutionModel(decision_interval=interval))
        starts = {p.transfer_start for p in result.schedule}
        assert all(s % interval == 0 for s in starts) and max(starts) >= interval


@pytest.mark.parametrize(
    "field, value, needle",
    [
        ("decision_interval", 1e17, "decision_interval must lie in"),
        ("decision_interval", 1e-320, r"decision_interval must be 0 \(event-driven\) or at least"),
        ("noise_std", 1e308, "noise_std must lie in"),
        ("transfer_time", math.inf, "transfer_time must be finite"),
        ("depot_transfer_time", 1e308, "depot_transfer_time must lie in"),
        ("congestion_spread", 1e308, "congestion_spread must lie in"),
        ("min_time_fraction", math.nan, "min_time_fraction must be finite"),
    ],
)
def test_the_model_refuses_values_outside_its_documented_ranges(field, value, needle):
    with pytest.raises(ValueError, match=needle):
        ExecutionModel(**{field: value})


@pytest.mark.parametrize("field, value", [("alpha", 1e308), ("beta", 1e308), ("rate", 1e-320), ("rate", 1e308)])
def test_the_duration_law_refuses_values_outside_its_ranges(field, value):
    with pytest.raises(ValueError, match=f"{field} must lie in"):
        USLDuration(**{field: value})


class _Backwards:
    def __init__(self, value: float):
        self.value = value

    def mean_time(self, workload: float, k: int, congestion: float = 1.0) -> float:
        return self.value


@pytest.mark.parametrize("value", [-100.0, 0.0, math.inf, math.nan])
def test_a_duration_law_giving_an_unusable_time_is_named(value):
    env = MRTAEnv(generate_instance(2, 2, 0), ExecutionModel(duration=_Backwards(value)))
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match="a duration must be finite and positive"):
        env.step(SetParallelism(int(obs.executable[0]), 1))


def test_tiny_workloads_give_finite_observations():
    instance = Instance(2, (TaskGroup((1e-300, 1e-300), ((0, 1),)), TaskGroup((5000.0,))))
    env = MRTAEnv(instance, ExecutionModel(noise_std=0.0, depot_transfer_time=0.0, decision_interval=0.0))
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step(SetParallelism(2, 1))  # the long task first: the tiny ones run while it does
    obs, *_ = env.step(SetParallelism(0, 2))
    assert np.isfinite(obs.remaining_workload).all()
    gym = MRTAGymEnv(instance=instance, model=ExecutionModel(noise_std=0.0))
    observation, _ = gym.reset(seed=0)
    while True:
        mask = gym.action_masks()
        task = int(np.flatnonzero(mask[: gym.max_tasks])[0])
        observation, _, done, _, _ = gym.step(np.array([task, 0]))
        assert gym.observation_space.contains(observation)
        if done:
            break


def test_running_tasks_with_a_span_of_zero_are_over():
    env = MRTAEnv(Instance(1, (TaskGroup((1e-300,)),)), ExecutionModel(noise_std=0.0, depot_transfer_time=0.0))
    obs, _ = env.reset(seed=0)
    env.step(SetParallelism(0, 1))
    assert env._state.task_state[0] != RUNNING or np.isfinite(env._observation().remaining_workload).all()


@pytest.mark.parametrize("interval", [0.5, 0.001, 1e-6])
def test_cpsat_below_unit_intervals_solves_the_event_driven_relaxation(interval):
    instance = generate_instance(3, 2, 0)
    periodic = cpsat_bound(instance, ExecutionModel(decision_interval=interval).nominal(), time_limit=0.2)
    event = cpsat_bound(instance, ExecutionModel(decision_interval=0.0).nominal(), time_limit=0.2)
    assert periodic.value == event.value > 0


@pytest.mark.parametrize("workers", [0, 100000, 2e10, True])
def test_cpsat_workers_out_of_range_are_named(workers):
    with pytest.raises(ValueError, match="cp-sat workers"):
        cpsat_bound(generate_instance(2, 2, 0), workers=workers)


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


def _tamper(source: Path, target: Path, change) -> Path:
    data = torch.load(source, weights_only=True)
    change(data)
    torch.save(data, target)
    return target


def _nan_moments(data):
    moments = next(iter(data["optimizer"]["state"].values()))
    moments["exp_avg"] = torch.full_like(moments["exp_avg"], math.nan)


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


def test_a_diverging_update_stops_before_its_checkpoint(tmp_path, monkeypatch):
    import mrta.training.loop as training

    config = TrainConfig(robots=2, groups=2, iterations=3, rollouts=2, validation_instances=1)
    out = tmp_path / "run.pt"
    train(config, out, progress=False, stop_after=1)
    real_step = torch.optim.Adam.step

    def poisoned(self, *args, **kwargs):
        result = real_step(self, *args, **kwargs)
        with torch.no_grad():
            next(iter(self.param_groups[0]["params"])).fill_(math.inf)
        return result

    monkeypatch.setattr(torch.optim.Adam, "step", poisoned)
    with pytest.raises(training.TrainingDiverged, match="iteration 2: .*keeps the 1 iterations"):
        train(config, out, resume=True, progress=False)
    assert read_checkpoint(out)[0]["iteration"] == 1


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


@pytest.mark.parametrize(
    "kwargs, error, needle",
    [
        (dict(reward_scale=math.nan), ValueError, "reward_scale must be finite and positive"),
        (dict(reward_scale="big"), TypeError, "reward_scale must be a number"),
        (dict(reward_scale=-1.0), ValueError, "reward_scale"),
        (dict(groups=10**6), ValueError, "groups must be an integer from 1 to"),
        (dict(groups=10_000, robots=100), ValueError, "task-robot pairs"),
        (dict(robots=0), ValueError, "robots must be an integer"),
    ],
)
def test_the_gym_env_refuses_bad_arguments_by_name(kwargs, error, needle):
    with pytest.raises(error, match=needle):
        MRTAGymEnv(**{"robots": 2, "groups": 2, **kwargs})


def test_the_gym_limit_mask_names_a_task_out_of_range():
    env = MRTAGymEnv(robots=2, groups=2, seed=0)
    env.reset()
    with pytest.raises(ValueError, match=r"limit_mask: task 1000000 is outside"):
        env.limit_mask(10**6)
    with pytest.raises(TypeError, match="limit_mask: task must be an integer"):
        env.limit_mask(1.5)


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
