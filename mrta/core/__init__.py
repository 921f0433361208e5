"""The compiled simulation core (numba): the state as flat arrays, the event logic, the classical rules and
rollouts, each written once. :class:`mrta.sim.MRTAEnv` is its Python interface; nothing here knows about
observations' Python objects or schedulers' classes.

Compiled functions are cached on disk, so only the first process on a machine compiles (``python -m
mrta.warmup``). The cache lives in a folder named by a hash of the sources of every module of the package that
uses numba (here and in :mod:`mrta.exact`): numba checks a cached function against its own file only, so a cached
function would keep the old code of a function it calls from another file after that file changes. The folder is
``mrta-numba/HASH`` in the user's cache folder (``$XDG_CACHE_HOME`` or ``~/.cache``), or under ``NUMBA_CACHE_DIR``
where that is set (for example a folder a cluster's nodes share), never beside the sources, so a read-only install
works as it is. Every module with cached code imports this package first, so the folder is set before numba
decorates any of them.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def compiled_sources() -> list[Path]:
    """The package's modules that use numba: the sources the cache folder is keyed on."""
    package = Path(__file__).resolve().parents[1]
    return sorted(p for p in package.rglob("*.py") if b"numba" in p.read_bytes())


def cache_folder() -> Path:
    """Where the compiled code of these sources is cached (module docstring)."""
    package = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for source in compiled_sources():
        digest.update(source.relative_to(package).as_posix().encode() + b"\0" + source.read_bytes())
    root = os.environ.get("NUMBA_CACHE_DIR")
    base = Path(root) if root else Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "mrta-numba"
    return base / digest.hexdigest()[:16]


try:
    _folder = cache_folder()
    _folder.mkdir(parents=True, exist_ok=True)
except OSError:  # no writable cache folder: numba's own choice (beside the sources, or none)
    pass
else:
    from numba.core import config

    config.CACHE_DIR = str(_folder)
