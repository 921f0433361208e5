"""Check executed notebooks: each one that draws shows its figures inline, and none shows warnings meant for us.

``python -m mrta.replication check-notebooks .quick`` (run by ``make test`` after the quick
reproduction) checks every ``notebooks/NAME.ipynb`` against its executed copy
``DIR/NAME.ipynb``: a notebook whose code calls ``plots.`` must hold at least one
``image/png`` output, no figure may be shown twice, no output may hold an error or one of
:data:`FORBIDDEN_TEXT`, and no figure file in ``DIR`` may be wider than :data:`WIDEST` pixels (a page's width).
Prints one line per problem; exit status 1 if any.
"""

from __future__ import annotations

import json
from pathlib import Path

FORBIDDEN_TEXT = ("IProgress not found", "TqdmWarning", "Passed unknown parameter", "MissingIDFieldWarning")
"""Output text that means a notebook runs in an environment or with parameters it was not written for."""
WIDEST = 2000
"""The widest figure, in pixels, that reads at a page's width."""


def _code(notebook: dict) -> str:
    return "\n".join("".join(c["source"]) for c in notebook["cells"] if c["cell_type"] == "code")


def _outputs(notebook: dict) -> list[dict]:
    return [o for c in notebook["cells"] if c["cell_type"] == "code" for o in c.get("outputs", [])]


def _text(output: dict) -> str:
    if "text" in output:
        return "".join(output["text"])
    data = output.get("data", {})
    return "".join(data.get("text/plain", ""))


def problems(source: Path, executed: Path) -> list[str]:
    """What is wrong with the executed copy of one notebook (empty when nothing is)."""
    if not executed.exists():
        return [f"{executed}: missing (was {source} executed?)"]
    notebook = json.loads(executed.read_text())
    outputs = _outputs(notebook)
    found = []
    if "plots." in _code(json.loads(source.read_text())) and not any("image/png" in o.get("data", {}) for o in outputs):
        found.append(f"{executed}: draws figures but shows none inline")
    images = [o["data"]["image/png"] for o in outputs if "image/png" in o.get("data", {})]
    if len(set(map(str, images))) < len(images):
        found.append(f"{executed}: shows the same figure twice")
    for o in outputs:
        if o.get("output_type") == "error":
            found.append(f"{executed}: error output {o.get('ename')}: {o.get('evalue', '')[:100]}")
        text = _text(o)
        found += [f"{executed}: output contains {t!r}" for t in FORBIDDEN_TEXT if t in text]
    return found


def too_wide(folder: Path) -> list[str]:
    """Each PNG figure in ``folder`` wider than :data:`WIDEST` pixels."""
    from PIL import Image

    found = []
    for path in sorted(folder.glob("*.png")):
        with Image.open(path) as image:
            width, height = image.size
        if width > WIDEST:
            found.append(f"{path}: {width} x {height} pixels, wider than {WIDEST}")
    return found


def check(executed_dir: Path, notebooks_dir: Path = Path("notebooks")) -> list[str]:
    """:func:`problems` of every notebook in ``notebooks_dir`` against its copy in ``executed_dir``, and the figures
    there too wide to read (:func:`too_wide`)."""
    found = [
        p for source in sorted(notebooks_dir.glob("*.ipynb")) for p in problems(source, executed_dir / source.name)
    ]
    return found + too_wide(executed_dir)
