"""The Ray backend: the same numbers as the local pool, training runs as a task graph that survives a dead node,
and nothing left behind by an interrupted command."""

from __future__ import annotations

import os
import signal
import threading
import time
from dataclasses import replace
from pathlib import Path

import pytest
import torch
from conftest import start_cli, wait_for

pytestmark = pytest.mark.slow  # Ray clusters

ray = pytest.importorskip("ray", reason="the Ray backend needs the ray extra (make install adds it)")

from mrta import cluster  # noqa: E402
from mrta.evaluate import evaluate  # noqa: E402
from mrta.generate import instance_set  # noqa: E402
from mrta.replication.experiments import calibrate  # noqa: E402
from mrta.training.checkpoint import read_checkpoint  # noqa: E402
from mrta.training.config import TrainConfig  # noqa: E402
from mrta.training.loop import train  # noqa: E402
from mrta.training.plan import PlannedRun, train_graph  # noqa: E402

LINUX = pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux /proc")


@pytest.fixture
def local_ray():
    """A local Ray instance of 2 CPUs, stopped after the test."""
    os.environ.pop("RAY_ADDRESS", None)
    cluster.connect(2)
    yield
    cluster.shutdown()


def episodes(rows):
    return [(r.method, r.robots, r.groups, r.instance, r.seed, r.average_completion, r.makespan, r.decisions)
            for r in rows]  # fmt: skip


def test_evaluate_on_ray_equals_the_local_pool_bit_for_bit(local_ray):
    instances = instance_set("test", 5, 5, 5)
    methods = ["random", "gch", "mininterfere", "srpt"]
    local = evaluate(methods, instances, seeds=[0, 3], workers=2)
    for workers in (1, 2, 3):  # the result does not depend on the number of workers
        assert episodes(evaluate(methods, instances, seeds=[0, 3], workers=workers, backend="ray")) == episodes(local)


def test_a_calibration_grid_on_ray_equals_the_local_pool(local_ray, monkeypatch):
    grid = {"release": ["robot"], "decision_interval": [0.0, 1000.0], "noise_std": [500.0]}
    local = calibrate.grid_search(grid, instances_per_scale=1, workers=2)
    monkeypatch.setenv("MRTA_BACKEND", "ray")
    on_ray = calibrate.grid_search(grid, instances_per_scale=1, workers=2)
    assert [(p.profile, p.loss, p.means) for p in on_ray] == [(p.profile, p.loss, p.means) for p in local]


def test_a_bad_ray_address_is_one_line_naming_it(monkeypatch):
    monkeypatch.setenv("RAY_ADDRESS", "127.0.0.1:1")
    with pytest.raises(cluster.ClusterError, match=r"RAY_ADDRESS=127.0.0.1:1: no Ray cluster answers there"):
        cluster.connect()
    monkeypatch.setenv("RAY_ADDRESS", "nonsense")
    with pytest.raises(cluster.ClusterError, match="not host:port"):
        cluster.connect()


def test_a_run_with_several_instances_per_iteration_is_the_same_on_ray(local_ray, tmp_path, monkeypatch):
    config = TrainConfig(robots=2, groups=2, iterations=4, rollouts=2, imitation_iterations=1, validate_every=2,
                         validation_instances=1, instances_per_iteration=3)  # fmt: skip
    train(config, tmp_path / "local.pt", progress=False)
    monkeypatch.setenv("MRTA_BACKEND", "ray")
    train(config, tmp_path / "ray.pt", progress=False)
    _same_run(tmp_path / "ray.pt", tmp_path / "local.pt")
    log = read_checkpoint(tmp_path / "local.pt")[0]["log"]
    assert len(log) == 4 and all(row["time/env_steps_per_second"] > 0 for row in log)


def _same_run(a: Path, b: Path) -> None:
    """Two checkpoints of one run: equal in everything but the log's wall times."""
    (x, cx), (y, cy) = read_checkpoint(a), read_checkpoint(b)
    assert replace(cx, init_from="") == replace(cy, init_from="")  # the start's folder aside
    assert x["iteration"] == y["iteration"] and x["best_validation"] == y["best_validation"]
    for key in ("policy", "best_policy"):
        assert all(torch.equal(x[key][k], y[key][k]) for k in x[key])
    timeless = [{k: v for k, v in row.items() if not k.startswith("time/")} for row in x["log"]]
    assert timeless == [{k: v for k, v in row.items() if not k.startswith("time/")} for row in y["log"]]


def _holder(lock: Path) -> int | None:
    """The process that holds ``lock`` open (the task training that run)."""
    for fd in Path("/proc").glob("[0-9]*/fd/*"):
        try:
            if os.readlink(fd) == str(lock):
                return int(fd.parts[2])
        except OSError:
            continue
    return None


@LINUX
def test_training_runs_on_a_two_node_cluster_survive_a_dead_node(tmp_path):
    from ray.cluster_utils import Cluster

    first = TrainConfig(robots=2, groups=2, iterations=14, rollouts=2, validate_every=7, validation_instances=1)
    second_local = tmp_path / "local" / "second.pt"
    follow = TrainConfig(**{**first.__dict__, "iterations": 4, "init_from": str(tmp_path / "local" / "first.pt")})
    train(first, tmp_path / "local" / "first.pt", progress=False)
    train(follow, second_local, progress=False)

    nodes = Cluster(initialize_head=True, head_node_args={"num_cpus": 0})
    workers = [nodes.add_node(num_cpus=1) for _ in range(2)]
    os.environ.pop("RAY_ADDRESS", None)
    ray.init(address=nodes.address, include_dashboard=False, log_to_driver=False, configure_logging=False)
    try:
        out = tmp_path / "ray"
        plan = [
            PlannedRun("first", first, out / "first.pt"),
            PlannedRun("second", TrainConfig(**{**follow.__dict__, "init_from": str(out / "first.pt")}),
                       out / "second.pt", after="first"),
        ]  # fmt: skip
        done: dict = {}
        thread = threading.Thread(target=lambda: done.update(train_graph(plan)))
        thread.start()
        wait_for(lambda: (out / "first.pt").exists() and read_checkpoint(out / "first.pt")[0]["iteration"] >= 3)
        pid = _holder((out / ".first.pt.lock").resolve())
        assert pid is not None
        parent = int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
        dead = next(n for n in workers if n.all_processes["raylet"][0].process.pid == parent)
        nodes.remove_node(dead)  # the node running the first run goes away mid-run
        nodes.add_node(num_cpus=1)
        thread.join(300)
        assert not thread.is_alive() and set(done) == {"first", "second"}
        _same_run(out / "first.pt", tmp_path / "local" / "first.pt")
        _same_run(out / "second.pt", second_local)
    finally:
        ray.shutdown()
        nodes.shutdown()


def _ray_processes(session_of: int) -> list[int]:
    """Ray's processes of the session started by the process ``session_of``."""
    out = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            text = cmdline.read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if "ray" in text and f"_{session_of} " in text.replace("/", " ").replace(",", " ") + " ":
            out.append(int(cmdline.parts[2]))
    return out


@LINUX
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_an_interrupted_ray_command_leaves_no_process(tmp_path, signum):
    args = ["evaluate", "--robots", "20", "--groups", "40", "--instances", "50", "--workers", "2", "--backend", "ray"]
    proc = start_cli(args, tmp_path)
    # the instance and its workers are up (or the command ended early: then say why)
    wait_for(lambda: proc.poll() is not None or len(_ray_processes(proc.pid)) >= 3, seconds=120)
    assert proc.poll() is None, proc.stderr.read()
    time.sleep(2.0)
    proc.send_signal(signum)
    # On a loaded machine stopping Ray can take long (CI once took over 60 s here, likely a signal during ray.init):
    # the command must still end, in one line, with nothing left behind.
    proc.wait(180)
    err = proc.stderr.read()
    assert proc.returncode == 130 and err.strip().splitlines()[-1].startswith("mrta evaluate: interrupted"), err
    wait_for(lambda: not _ray_processes(proc.pid), seconds=30)
