"""The compiled simulation core (numba): the state as flat arrays, the event logic, the classical rules and
rollouts, each written once. :class:`mrta.sim.MRTAEnv` is its Python interface; nothing here knows about
observations' Python objects or schedulers' classes.

Compiled functions are cached on disk, so only the first process on a machine compiles (``python -m
mrta.warmup``). The cache lives in a folder named by a hash of this package's sources, in the user's cache folder
(``$XDG_CACHE_HOME`` or ``~/.cache``, ``mrta-numba/HASH``), not beside the sources: numba checks a cached
function against its own file only, so a function cached beside the sources would keep the old code of a
function it calls from another file after that file changes; and a read-only install works as it is.
``NUMBA_CACHE_DIR`` chooses another folder (for example one shared by a cluster's nodes).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def _cache_folder() -> Path:
    digest = hashlib.sha256()
    for source in sorted(Path(__file__).parent.glob("*.py")):
        digest.update(source.name.encode() + b"\0" + source.read_bytes())
    root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return root / "mrta-numba" / digest.hexdigest()[:16]


if not os.environ.get("NUMBA_CACHE_DIR"):
    try:
        folder = _cache_folder()
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:  # no writable cache folder: numba's own choice (beside the sources, or none)
        pass
    else:
        from numba.core import config

        config.CACHE_DIR = str(folder)
