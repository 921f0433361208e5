"""Shared helpers: scripted schedulers, the CLI run in-process or as a child, and its refusals."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from mrta.schedulers import Scheduler
from mrta.sim import Action, Observation


class Scripted(Scheduler):
    """Plays a fixed list of actions, in order."""

    name = "scripted"

    def __init__(self, actions: Sequence[Action]):
        self.actions = list(actions)
        self.seen: list[Observation] = []

    def reset(self, instance, seed=None) -> None:
        self._next = iter(self.actions)
        self.seen = []

    def act(self, obs: Observation) -> Action:
        self.seen.append(obs)
        return next(self._next)


class RandomParallelism(Scheduler):
    """A random executable task with a random feasible parallelism limit: exercises the paper's (t, p)."""

    name = "random-p"

    def reset(self, instance, seed=None) -> None:
        import numpy as np

        self._rng = np.random.default_rng(seed)

    def act(self, obs: Observation) -> Action:
        from mrta.sim import SetParallelism

        task = int(self._rng.choice(obs.executable))
        feasible = [p for p, ok in enumerate(obs.limit_mask(int(obs.instance.task_group[task])), start=1) if ok]
        return SetParallelism(task, int(self._rng.choice(feasible)))


def episode_rows(values, robots=5, groups=5, makespan_factor=1.0, decisions=30, ms=0.1):
    """Hand-made harness rows: ``{method: [average completion per instance]}``, noise seed 0."""
    from mrta.evaluate import EpisodeRecord

    return [
        EpisodeRecord(m, robots, groups, i, 0, v, v * makespan_factor, decisions, ms)
        for m, vs in values.items()
        for i, v in enumerate(vs)
    ]


def default_sigint() -> None:
    """A child process's ``preexec_fn``: the default SIGINT. A test run started in the background (``make test &``)
    gives its children an ignored SIGINT, which a command rightly keeps ignoring; tests of Ctrl-C need the default
    that an interactive Ctrl-C meets."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


# ----------------------------------------------------------------- the CLI
def snapshot(folder: Path) -> dict:
    return {p: (p.stat().st_mtime_ns, p.read_bytes()) for p in folder.rglob("*") if p.is_file()}


def cli(capsys, *args: str) -> tuple[int, str]:
    """Run the CLI in-process (``"replication", COMMAND, ...``: ``python -m mrta.replication COMMAND ...``); return
    its exit status and its stderr."""
    from mrta.cli import build_parser, main
    from mrta.replication import commands

    build = build_parser
    if args and args[0] == "replication":
        build, args = commands.build_parser, args[1:]
    try:
        code = main([str(a) for a in args], build=build)
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    return code, capsys.readouterr().err


def assert_refused(capsys, folder: Path, args, *needles: str, code: int = 2) -> None:
    before = snapshot(folder)
    status, err = cli(capsys, *args)
    assert status == code, err
    assert err.count("\n") == 1 and err.endswith("\n"), f"not one line: {err!r}"
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, f"{needle!r} not in {err!r}"
    assert snapshot(folder) == before, "a file was created or changed"


def children(pid: int) -> list[int]:
    out = []
    for status in Path("/proc").glob("[0-9]*/status"):
        try:
            fields = dict(line.split(":\t", 1) for line in status.read_text().splitlines() if ":\t" in line)
        except OSError:
            continue
        if fields.get("PPid", "").strip() == str(pid):
            out.append(int(status.parent.name))
    return out


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/status").read_text().split("State:\t", 1)[1][0]
    except (OSError, IndexError):
        return False
    return state != "Z"


def start_cli(args: list[str], cwd: Path, module: str = "mrta.cli") -> subprocess.Popen:
    """The command of ``python -m module`` (the ``mrta`` command by default) started in ``cwd``."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen(
        [sys.executable, "-m", module, *args],
        cwd=cwd,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        preexec_fn=default_sigint,
    )


def wait_for(condition, seconds: float = 60.0) -> None:
    deadline = time.monotonic() + seconds
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.1)


LONGEST = ("tests/test_readme.py::test_every_mrta_command_of_a_page_runs_in_order",)
"""The longest single tests (a minute each, one process at a time), which run first, one on each worker."""


def pytest_collection_modifyitems(items) -> None:
    """The longest tests first: with ``-n 2`` the workers then end together, rather than one running a long test
    alone at the end while the other waits. (All the slow tests first is slower: Ray clusters and process pools
    then run side by side.)"""
    items.sort(key=lambda item: not item.nodeid.startswith(LONGEST))
