"""Regression tests for hostile files, faults and careless input, one class of the audit per section.

Every CLI case asserts the exit status, a one-line message on stderr naming the file or option, no
traceback, and that no file in its folder was created or changed."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from conftest import alive, assert_refused, children, cli, start_cli, wait_for

from mrta.instance import InstanceError, load_instance
from mrta.training.checkpoint import load_policy, read_checkpoint
from mrta.training.config import TrainConfig
from mrta.training.loop import train


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ckpt") / "tiny.pt"
    config = TrainConfig(robots=3, groups=2, iterations=1, rollouts=2, validate_every=1, validation_instances=1)
    train(config, out, progress=False)
    return out


@pytest.fixture
def instance_file(tmp_path) -> Path:
    path = tmp_path / "inst.json"
    path.write_text(json.dumps(VALID))
    return path


# --------------------------------------------------------------------------- 1. a checkpoint never runs code
class _Hostile:
    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


VALID = {
    "format": "mrta-instance",
    "version": 1,
    "robots": 2,
    "groups": [{"workloads": [3000, 1000], "edges": [[0, 1]]}],
}


def _tamper(source: Path, target: Path, change) -> Path:
    data = torch.load(source, weights_only=True)
    change(data)
    torch.save(data, target)
    return target


def _nan_weights(data):
    name = next(iter(data["best_policy"]))
    data["best_policy"][name] = torch.full_like(data["best_policy"][name], math.nan)


EVALUATE = ["evaluate", "--robots", "20", "--groups", "40", "--instances", "50", "--workers", "2", "--seeds", "0", "1"]


def test_a_hostile_checkpoint_is_refused_without_running_code(tmp_path, capsys, instance_file):
    marker = tmp_path / "PWNED"
    evil = tmp_path / "evil.pt"
    torch.save({"format": "mrta-checkpoint", "version": 2, "payload": _Hostile(marker)}, evil)
    assert_refused(capsys, tmp_path, ["run", "--instance", instance_file, "--checkpoint", evil], "evil.pt", "refused")
    assert_refused(capsys, tmp_path, ["train", "--resume", "--out", evil], "evil.pt", "refused")
    with pytest.raises(ValueError, match="refused"):
        load_policy(evil)
    assert not marker.exists()


@pytest.mark.slow
def test_the_hostile_checkpoint_is_refused_by_a_real_process(tmp_path, instance_file):
    marker = tmp_path / "PWNED"
    evil = tmp_path / "evil.pt"
    torch.save({"payload": _Hostile(marker)}, evil)
    proc = subprocess.run(
        [sys.executable, "-m", "mrta.cli", "run", "--instance", str(instance_file), "--checkpoint", str(evil)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and "refused" in proc.stderr and "Traceback" not in proc.stderr
    assert not marker.exists()


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--seeds", "0", "0"], "--seeds: 0 given more than once"),
        (["--alpha", "nan"], "--alpha: must be finite"),
        (["--rate", "inf"], "--rate: must be finite"),
        (["--beta", "inf"], "--beta: must be finite"),
        (["--rate", "0"], "--rate: must be at least 1e-06"),
        (["--noise-std", "-1"], "--noise-std: must be at least 0"),
        (["--workers", "-2"], "--workers: must be at least 1"),
        (["--instances", "0"], "--instances: must be at least 1"),
        (["--instances", "-3"], "--instances: must be at least 1"),
        (["--robots", "0"], "--robots: must be at least 1"),
        (["--seeds", "-1"], "--seeds: must be at least 0"),
    ],
)
def test_evaluate_refuses_options_that_change_results(tmp_path, capsys, args, needle):
    out = tmp_path / "rows.csv"
    assert_refused(capsys, tmp_path, ["evaluate", "--instances", "1", "--out", out, *args], needle)


@pytest.mark.parametrize("extra", [["--robots", "3"], ["--groups", "3"], ["--instances", "4"], ["--set", "test"]])
def test_evaluate_refuses_instance_files_with_set_options(tmp_path, capsys, instance_file, extra):
    assert_refused(capsys, tmp_path, ["evaluate", "--instance", instance_file, *extra], "--instance excludes")


def test_run_refuses_contradictory_method_options(tmp_path, capsys, instance_file, checkpoint):
    args = ["run", "--instance", instance_file]
    assert_refused(
        capsys, tmp_path, [*args, "--method", "random", "--checkpoint", checkpoint], "--method and --checkpoint"
    )
    assert_refused(capsys, tmp_path, [*args, "--sample"], "--sample needs --checkpoint")
    assert_refused(capsys, tmp_path, [*args, "--best-of", "4"], "--best-of needs --checkpoint")
    assert_refused(capsys, tmp_path, [*args, "--checkpoint", checkpoint, "--sample", "--best-of", "4"],
                   "--sample and --best-of exclude each other")  # fmt: skip
    assert_refused(capsys, tmp_path, [*args, "--checkpoint", checkpoint, "--best-of", "0"], "--best-of")


@pytest.mark.parametrize(
    "text, needle",
    [
        ('{"format":"mrta-instance","version":1,"robots":2,"robots":7,"groups":[{"workloads":[1]}]}', "'robots'"),
        (
            '{"format":"mrta-instance","version":1,"robots":2,"groups":[{"workloads":[1],"workloads":[2]}]}',
            "'workloads'",
        ),
        ('{"format":"mrta-instance","version":true,"robots":2,"groups":[{"workloads":[1]}]}', "version True"),
        ('{"format":"mrta-instance","version":1.0,"robots":2,"groups":[{"workloads":[1]}]}', "version 1.0"),
        ('{"format":"mrta-instance","version":1,"robots":2,"groups":[{"workloads":[1e308]}]}', "above the limit"),
        ('{"format":"mrta-instance","version":1,"robots":1000000000000000000000000000000,"groups":[]}', "robots"),
        ('{"format":"mrta-instance","version":1,"robots":1' + "0" * 400 + ',"groups":[]}', "400 digits"),
        ('{"format":"mrta-instance","version":1,"robots":2,"groups":[{"workloads":[1' + "0" * 400 + "]}]}", "workload"),
        ('{"format":"mrta-instance","version":1,"robots":1' + "0" * 5000 + "}", "not valid JSON"),
        ("[" * 100000, "nested too deeply"),
    ],
)
def test_instance_files_that_would_mislead_are_refused(tmp_path, capsys, text, needle):
    bad = tmp_path / "bad.json"
    bad.write_text(text)
    with pytest.raises(InstanceError, match="bad.json") as err:
        load_instance(bad)
    assert needle in str(err.value) and len(str(err.value)) < 300
    assert_refused(capsys, tmp_path, ["run", "--instance", bad], "bad.json", needle)


# --------------------------------------------------------------------------- 3. nothing lost
def test_train_never_overwrites_a_checkpoint_silently(tmp_path, capsys, checkpoint):
    out = tmp_path / "run.pt"
    out.write_bytes(checkpoint.read_bytes())
    assert_refused(capsys, tmp_path, ["train", "--robots", "3", "--groups", "2", "--out", out], "exists already")
    assert_refused(capsys, tmp_path, ["train", "--resume", "--overwrite", "--out", out], "exclude each other")


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--iterations", "0"], "--iterations: must be at least 1"),
        (["--iterations", "-5"], "--iterations: must be at least 1"),
        (["--rollouts", "0"], "--rollouts: must be at least 2"),
        (["--rollouts", "1"], "--rollouts: must be at least 2"),
        (["--validate-every", "0"], "--validate-every: must be at least 1"),
        (["--hidden", "-4"], "--hidden: must be at least 1"),
        (["--embed", "0"], "--embed: must be at least 1"),
        (["--imitation-iterations", "-1"], "--imitation-iterations: must be at least 0"),
        (["--robots", "0"], "--robots: must be at least 1"),
        (["--seed", "-1"], "--seed: must be at least 0"),
        (["--alpha", "nan"], "--alpha: must be finite"),
        (["--config", "missing.json"], "--config missing.json: No such file or directory"),
        (["--threads", "0"], "--threads: must be at least 1"),
    ],
)
def test_train_checks_every_option_before_writing_anything(tmp_path, capsys, args, needle):
    base = {"--robots": "3", "--groups": "2", "--iterations": "1"}
    for flag in args[::2]:
        base.pop(flag, None)
    flat = [x for kv in base.items() for x in kv]
    assert_refused(capsys, tmp_path, ["train", *flat, *args, "--out", tmp_path / "new.pt"], needle)


def test_resume_with_contradicting_options_is_refused(tmp_path, capsys, checkpoint):
    out = tmp_path / "run.pt"
    out.write_bytes(checkpoint.read_bytes())
    assert_refused(
        capsys, tmp_path, ["train", "--resume", "--out", out, "--rollouts", "4"], "--rollouts 4 (checkpoint: 2)"
    )
    shipped = "results/checkpoints/20x20.config.json"
    assert_refused(capsys, tmp_path, ["train", "--resume", "--out", out, "--config", shipped], "--robots 20")
    assert_refused(capsys, tmp_path, ["train", "--resume", "--out", out, "--beta", "0.2"], "execution-model")


def test_resume_takes_its_configuration_from_the_checkpoint(tmp_path, capsys, checkpoint):
    out = tmp_path / "run.pt"
    out.write_bytes(checkpoint.read_bytes())
    code, err = cli(capsys, "train", "--resume", "--out", out, "--iterations", "2")
    assert code == 0, err
    data, config = read_checkpoint(out)
    assert data["iteration"] == 2 and (config.robots, config.groups, config.rollouts) == (3, 2, 2)


@pytest.mark.parametrize(
    "change, needle",
    [
        (_nan_weights, "non-finite weights"),
        (lambda d: d.pop("optimizer"), "missing optimizer"),
        (lambda d: d["config"]["policy"].update(embed_channels=16), "weights do not fit"),
        (lambda d: d["config"].update(colour="red"), "unknown key(s) ['colour']"),
        (lambda d: d["config"].pop("robots"), "missing key(s) ['robots']"),
        (lambda d: d["config"].update(rollouts=0), "rollouts: must be at least 2"),
        (lambda d: d.update(version=1), "unsupported checkpoint version 1"),
    ],
)
def test_a_damaged_checkpoint_is_one_line_naming_it(tmp_path, capsys, instance_file, checkpoint, change, needle):
    bad = _tamper(checkpoint, tmp_path / "bad.pt", change)
    assert_refused(capsys, tmp_path, ["run", "--instance", instance_file, "--checkpoint", bad], "bad.pt", needle)


@pytest.mark.parametrize("content", [b"hello, I am text\n", b"", b"\x00\x01\x02" * 50])
def test_a_file_that_is_no_checkpoint_is_named(tmp_path, capsys, instance_file, content):
    bad = tmp_path / "notes.pt"
    bad.write_bytes(content)
    assert_refused(
        capsys, tmp_path, ["run", "--instance", instance_file, "--checkpoint", bad], "notes.pt", "checkpoint"
    )
    assert_refused(capsys, tmp_path, ["run", "--instance", instance_file, "--checkpoint", tmp_path], "is a directory")


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux /proc")
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT, signal.SIGKILL])
def test_evaluate_workers_end_with_their_parent(tmp_path, signum):
    proc = start_cli([*EVALUATE, "--out", "rows.csv"], tmp_path)
    wait_for(lambda: len(children(proc.pid)) >= 2)
    workers = children(proc.pid)
    proc.send_signal(signum)
    proc.wait(30)
    wait_for(lambda: not any(alive(w) for w in workers), seconds=10)
    if signum != signal.SIGKILL:
        err = proc.stderr.read()
        assert proc.returncode == 130 and err.count("\n") == 1, err
        assert "interrupted; nothing was written (rows.csv was not made)" in err
    assert not (tmp_path / "rows.csv").exists()


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux /proc")
def test_interrupted_training_stops_in_one_line_and_resumes(tmp_path):
    args = ["train", "--robots", "3", "--groups", "2", "--iterations", "10000", "--rollouts", "2", "--out", "run.pt"]
    proc = start_cli(args, tmp_path)
    wait_for(lambda: (tmp_path / "run.csv").exists())
    proc.send_signal(signal.SIGTERM)
    proc.wait(30)
    err = proc.stderr.read().strip().splitlines()[-1]
    assert proc.returncode == 130 and "mrta train: interrupted; run.pt holds " in err
    data, _ = read_checkpoint(tmp_path / "run.pt")
    assert data["iteration"] >= 1


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux /proc")
def test_interrupted_calibration_writes_nothing(tmp_path):
    args = ["calibrate", "--grid-instances", "1", "--workers", "2", "--out", "fit.json"]
    proc = start_cli(args, tmp_path, module="mrta.replication")
    wait_for(lambda: len(children(proc.pid)) >= 2)
    workers = children(proc.pid)
    proc.send_signal(signal.SIGINT)
    proc.wait(30)
    wait_for(lambda: not any(alive(w) for w in workers), seconds=10)
    err = proc.stderr.read()
    assert proc.returncode == 130 and err.count("\n") == 1, err
    assert "python -m mrta.replication calibrate: interrupted; nothing was written (fit.json was not made)" in err
    assert not (tmp_path / "fit.json").exists()


# --------------------------------------------------------------------------- 4. messages that name the culprit
@pytest.mark.parametrize(
    "change, needle",
    [
        (lambda d: d.update(robots=0), "robots: 0 is out of range"),
        (lambda d: d.update(robots=-1), "robots: -1 is out of range"),
        (lambda d: d.update(robots=1.5), "expected an integer number of robots, got 1.5"),
        (lambda d: d.update(robots="3"), "got '3'"),
        (lambda d: d.update(robots=True), "got True"),
        (lambda d: d.update(robots=None), "got None"),
        (lambda d: d.update(robots=2.0), "got 2.0"),
        (lambda d: d.update(groups=[]), "at least one task group"),
    ],
)
def test_instance_errors_in_evaluate_name_the_file(tmp_path, capsys, instance_file, change, needle):
    data = json.loads(json.dumps(VALID))
    change(data)
    bad = tmp_path / "b.json"
    bad.write_text(json.dumps(data))
    assert_refused(capsys, tmp_path, ["evaluate", "--instance", instance_file, bad], "b.json", needle)


@pytest.mark.parametrize(
    "content, needle", [(b"\x89PNG\r\n\x1a\n\x00\x00", "not UTF-8"), ('{"a": 1}'.encode("utf-16"), "not UTF-8")]
)
def test_binary_and_utf16_instance_files_are_named(tmp_path, capsys, instance_file, content, needle):
    bad = tmp_path / "b.json"
    bad.write_bytes(content)
    assert_refused(capsys, tmp_path, ["evaluate", "--instance", instance_file, bad], "b.json", needle)


@pytest.mark.parametrize(
    "args",
    [
        ["generate", "--robots", "2", "--groups", "2", "--out", "x.json", "--seed", "-1"],
        ["run", "--instance", "INSTANCE", "--seed", "-1"],
        ["train", "--robots", "2", "--groups", "2", "--out", "x.pt", "--seed", "-1"],
    ],
)
def test_a_negative_seed_names_the_option(tmp_path, capsys, instance_file, args):
    args = [str(instance_file) if a == "INSTANCE" else a for a in args]
    assert_refused(capsys, tmp_path, args, "--seed: must be at least 0")


def test_gantt_paths_are_checked_before_the_run(tmp_path, capsys, instance_file):
    folder = tmp_path / "somedir.json"
    folder.mkdir()
    args = ["run", "--instance", instance_file, "--gantt"]
    assert_refused(capsys, tmp_path, [*args, folder], "--gantt", "is a directory")
    assert_refused(capsys, tmp_path, [*args, tmp_path / "chart.json"], "--gantt", "unsupported image format '.json'")
