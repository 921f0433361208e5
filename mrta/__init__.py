"""mrta: multi-robot task allocation with precedence constraints and uncertain execution times.

The names below load on first use (PEP 562), so that ``import mrta`` and the ``mrta``
command start fast and a Ctrl-C while they load is the command's to handle. Importing
``mrta`` registers the Gymnasium environment ``mrta/MRTA-v0`` (by name: its module loads
when an environment is made).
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
ENV_ID = "mrta/MRTA-v0"
"""The Gymnasium id of :class:`mrta.gym.MRTAGymEnv`."""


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


def _register_gymnasium_env() -> None:
    """``gymnasium.make("mrta/MRTA-v0", ...)`` works after ``import mrta``; repeated calls do nothing."""
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="mrta.gym:MRTAGymEnv")


_register_gymnasium_env()
