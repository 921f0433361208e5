"""Every code block of the README and of ``docs/`` runs as written: the Python blocks, each ``mrta`` command of a
page's shell blocks (in order, in a scratch directory of the page's own that sees the shipped ``results/``) and the
instance-format example. The ``make`` lines are what CI itself runs."""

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
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCKS = [(page, language, block) for page in PAGES
          for language, block in re.findall(r"```(\w+)\n(.*?)```", page.read_text(), flags=re.S)]  # fmt: skip
MRTA = str(Path(sys.executable).with_name("mrta"))


@pytest.fixture
def scratch(tmp_path):
    for shipped in ("results", "tests"):  # the pages run from the repository's root: its files are there
        (tmp_path / shipped).symlink_to(ROOT / shipped)
    return tmp_path


def commands(page: Path) -> list[str]:
    lines = [line.split(" #")[0].strip() for p, language, block in BLOCKS if p == page and language == "bash"
             for line in block.splitlines()]  # fmt: skip
    return [line for line in lines if line.startswith("mrta")]


def test_the_pages_have_the_blocks_this_test_runs():
    languages = [language for _, language, _ in BLOCKS]
    assert languages.count("python") >= 4 and "json" in languages
    assert len(commands(ROOT / "README.md")) >= 5 and len(commands(ROOT / "docs" / "cli.md")) >= 10


@pytest.mark.parametrize(
    "index",
    [i for i, (_, language, _) in enumerate(BLOCKS) if language == "python"],
    ids=lambda i: f"{BLOCKS[i][0].name}-{i}",
)
def test_python_block_runs(index, scratch):
    env = {**os.environ, "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1"}
    run = subprocess.run([sys.executable, "-c", BLOCKS[index][2]], cwd=scratch, env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-2000:]


@pytest.mark.parametrize("page", [p for p in PAGES if commands(p)], ids=lambda p: p.name)
def test_every_mrta_command_of_a_page_runs_in_order(page, scratch):
    for line in commands(page):
        argv = [MRTA, *shlex.split(line)[1:]]
        run = subprocess.run(argv, cwd=scratch, capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, f"{line}: {run.stderr[-1000:]}"


def test_the_instance_format_example_is_a_valid_instance():
    (block,) = [b for _, language, b in BLOCKS if language == "json"]
    instance = Instance.from_dict(json.loads(block))
    assert instance.num_robots == 2 and instance.num_groups == 2
