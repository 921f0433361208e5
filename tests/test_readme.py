"""Every code block of the README runs as written: the Python blocks, each ``mrta`` command of the shell blocks
(in order, in a scratch directory that sees the shipped ``results/``) and the instance-format example.
The ``make`` lines are what CI itself runs."""

import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from mrta.instance import Instance

pytestmark = pytest.mark.slow  # the README's commands, each a process

ROOT = Path(__file__).resolve().parents[1]
BLOCKS = re.findall(r"```(\w+)\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)
MRTA = str(Path(sys.executable).with_name("mrta"))


@pytest.fixture
def scratch(tmp_path):
    (tmp_path / "results").symlink_to(ROOT / "results")
    return tmp_path


def commands(language: str) -> list[str]:
    lines = [line.split(" #")[0].strip() for _, block in BLOCKS if _ == language for line in block.splitlines()]
    return [line for line in lines if line.startswith("mrta")]


def test_the_readme_has_the_blocks_this_test_runs():
    languages = [language for language, _ in BLOCKS]
    assert languages.count("python") >= 3 and "json" in languages and len(commands("bash")) >= 10


@pytest.mark.parametrize("index", [i for i, (language, _) in enumerate(BLOCKS) if language == "python"])
def test_python_block_runs(index, scratch):
    env = {**os.environ, "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1"}
    run = subprocess.run([sys.executable, "-c", BLOCKS[index][1]], cwd=scratch, env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-2000:]


def test_every_mrta_command_runs_in_order(scratch):
    for line in commands("bash"):
        argv = [MRTA, *shlex.split(line)[1:]]
        run = subprocess.run(argv, cwd=scratch, capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, f"{line}: {run.stderr[-1000:]}"


def test_the_instance_format_example_is_a_valid_instance():
    (block,) = [b for language, b in BLOCKS if language == "json"]
    instance = Instance.from_dict(json.loads(block))
    assert instance.num_robots == 2 and instance.num_groups == 2
