"""The package's shape: every module imports alone, imports flow one way (no cycle), modules stay short."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # a fresh interpreter and a child per module

PACKAGE = Path(__file__).resolve().parents[1] / "mrta"
LONGEST = 400
LONG_MODULES: dict[str, str] = {
    "mrta.instance": "the file format's checks, each naming the file, the key and the limit, beside the classes",
    "mrta.replication.runs": "the registry is data, one entry per training run, each beside the recipe it uses",
}
"""The modules allowed past :data:`LONGEST` lines, each with the reason."""
"""Lines a module may have unless its docstring says why it is longer."""


def modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        if parts[-1] != "__main__":
            out[name] = path
    return out


def imported(name: str, path: Path, known: set[str]) -> set[str]:
    """The package's modules that ``name`` imports anywhere in its code (functions included: a lazy import is an
    import too), with every package above each of them: importing ``mrta.exact.search`` runs
    ``mrta/exact/__init__.py`` first. Only the packages above ``name`` itself are left out, since Python has
    imported them before ``name`` runs."""
    out = set()
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1] + [base]).strip(".")
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
        else:
            continue
        for target in targets:
            while target and target not in known:
                target = target.rpartition(".")[0]
            while target and target != name and not name.startswith(f"{target}."):
                out.add(target)
                target = target.rpartition(".")[0]
    return out


def test_the_import_graph_has_no_cycle():
    found = modules()
    graph = {name: imported(name, path, set(found)) for name, path in found.items()}
    state: dict[str, int] = {}
    cycles = []

    def visit(node: str, trail: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                cycles.append(trail[trail.index(nxt) :] + [nxt] if nxt in trail else [node, nxt])
            elif nxt not in state:
                visit(nxt, [*trail, nxt])
        state[node] = 2

    for name in graph:
        if name not in state:
            visit(name, [name])
    # The package itself is imported by every submodule (Python does it first): its own imports are lazy, so an
    # edge into "mrta" is no cycle unless mrta/__init__.py imports a submodule at its top.
    cycles = [c for c in cycles if "mrta" not in c]
    assert not cycles, " ; ".join(" -> ".join(c) for c in cycles)


def test_nothing_outside_the_replication_imports_it():
    # The library is what a user of it gets; the replication is one of its users (it may import anything below).
    found = modules()
    upward = {
        name: sorted(t for t in imported(name, path, set(found)) if t.startswith("mrta.replication"))
        for name, path in found.items()
        if not name.startswith("mrta.replication")
    }
    upward = {name: targets for name, targets in upward.items() if targets}
    assert not upward, upward


@pytest.mark.parametrize(
    ("lower", "upper"),
    [("mrta.exact", "mrta.cli"), ("mrta.warmup", "mrta.exact"), ("mrta.core", "mrta.sim")],
)
def test_a_lower_layer_never_imports_an_upper_one(lower, upper):
    found = modules()
    below = {name: path for name, path in found.items() if name == lower or name.startswith(f"{lower}.")}
    upward = {name: sorted(t for t in imported(name, path, set(found)) if t == upper or t.startswith(f"{upper}."))
              for name, path in below.items()}  # fmt: skip
    assert not {name: targets for name, targets in upward.items() if targets}


REFERENCE_MAY_IMPORT = {"mrta.instance", "mrta.execution", "mrta.observation", "mrta.schedulers.base"}
"""What the reference simulator and rules (mrta/reference/) may import: the problem and the interface, never the
live schedulers or the core they are checked against (a bug shared by both sides would pass every equality test)."""


def test_the_reference_checks_and_does_not_share():
    found = modules()
    reference = {name: path for name, path in found.items() if name.startswith("mrta.reference")}
    outside = {
        name: sorted(t for t in imported(name, path, set(found)) if not t.startswith("mrta.reference"))
        for name, path in reference.items()
    }
    extra = {
        name: sorted(set(targets) - REFERENCE_MAY_IMPORT - {"mrta.schedulers"}) for name, targets in outside.items()
    }
    assert not {name: targets for name, targets in extra.items() if targets}, extra


def test_the_references_constants_are_the_cores():
    from mrta.core import events, state
    from mrta.reference import sim

    assert (sim.WAITING, sim.EXECUTABLE, sim.RUNNING, sim.DONE) == (state.WAITING, state.EXECUTABLE, state.RUNNING,
                                                                    state.DONE)  # fmt: skip
    assert sim.CLOCK_RESOLUTION == events.CLOCK_RESOLUTION


# One fresh interpreter loads the third-party libraries once (no module of the package), then forks a child per
# module that imports it alone: each child starts with no module of the package loaded, as a fresh interpreter
# would, without paying for torch's import a hundred times.
_ALONE = """
import importlib, os, sys
import matplotlib, numba, numpy, pandas, scipy, torch, torch_geometric  # noqa: F401 (third-party only)
import gymnasium, matplotlib.pyplot, ortools.sat.python.cp_model, scipy.optimize, scipy.stats  # noqa: F401
assert not any(m == "mrta" or m.startswith("mrta.") for m in sys.modules)
for name in sys.argv[1:]:
    pid = os.fork()
    if pid == 0:
        try:
            importlib.import_module(name)
        except BaseException as exc:
            print(f"{name}: {type(exc).__name__}: {exc}", flush=True)
            os._exit(1)
        os._exit(0)
    _, status = os.waitpid(pid, 0)
    if status:
        print(f"{name}: its import ended with status {status}", flush=True)
"""


@pytest.mark.skipif(not hasattr(__import__("os"), "fork"), reason="needs fork")
def test_every_module_imports_alone():
    names = sorted(modules())
    proc = subprocess.run([sys.executable, "-c", _ALONE, *names], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert not proc.stdout.strip(), proc.stdout


@pytest.mark.parametrize("name", sorted(modules()))
def test_a_module_is_short_or_allowed_with_its_reason(name):
    path = modules()[name]
    lines = len(path.read_text().splitlines())
    assert lines <= LONGEST or name in LONG_MODULES, f"{path}: {lines} lines; split it, or allow it in LONG_MODULES"


def test_every_allowed_long_module_is_still_long():
    for name in LONG_MODULES:
        lines = len(modules()[name].read_text().splitlines())
        assert lines > LONGEST, f"{name} is short now: drop it from LONG_MODULES"
