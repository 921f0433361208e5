"""mrta: multi-robot task allocation with precedence constraints and uncertain execution times.

The names below load on first use (PEP 562), so that ``import mrta`` and the ``mrta``
command start in milliseconds and a Ctrl-C while the command loads is the command's to
handle. The Gymnasium environments are registered by ``import mrta.gym`` (:mod:`mrta.gym`).
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_EXPORTS = {
    "Assign": "mrta.sim",
    "EpisodeResult": "mrta.sim",
    "ExecutionModel": "mrta.execution",
    "Instance": "mrta.instance",
    "InstanceError": "mrta.instance",
    "MRTAEnv": "mrta.sim",
    "Observation": "mrta.sim",
    "SetParallelism": "mrta.sim",
    "TaskGroup": "mrta.instance",
    "USLDuration": "mrta.execution",
    "load_instance": "mrta.instance",
    "save_instance": "mrta.instance",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value  # once loaded, an ordinary attribute
        return value
    try:
        return importlib.import_module(f"mrta.{name}")  # submodules: mrta.plots after import mrta, as before
    except ModuleNotFoundError:
        raise AttributeError(f"module 'mrta' has no attribute {name!r}") from None


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
