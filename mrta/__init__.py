"""mrta: multi-robot task allocation with precedence constraints and uncertain execution times.

The names below load on first use (PEP 562), so that ``import mrta`` and the ``mrta``
command start in milliseconds and a Ctrl-C while the command loads is the command's to
handle. The Gymnasium environments ``mrta/MRTA-v0`` and ``mrta/MRTAFlat-v0`` are registered
once both ``mrta`` and ``gymnasium`` are imported, in either order (Gymnasium 1.x loads no
plugins, so ``import mrta`` registers them at once if Gymnasium is loaded, or else as soon as it
is, without importing it itself: the CLI does not wait for it); ``gymnasium.make(
"mrta.gym:mrta/MRTA-v0")`` works with no ``import mrta`` at all.
"""

from __future__ import annotations

import importlib
import sys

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
"""The Gymnasium id of :class:`mrta.gym.MRTAGymEnv` (the paper's ``(task, p)`` pair as ``MultiDiscrete``)."""
FLAT_ENV_ID = "mrta/MRTAFlat-v0"
"""The same env with ``actions="flat"``: one ``Discrete`` action and an exact mask."""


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


def register_gymnasium_env() -> None:
    """Register ``mrta/MRTA-v0`` and ``mrta/MRTAFlat-v0`` by name (the module loads when an environment is
    made); repeated calls do nothing. Called by ``import mrta.gym``."""
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="mrta.gym:MRTAGymEnv")
    if FLAT_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=FLAT_ENV_ID, entry_point="mrta.gym:MRTAGymEnv", kwargs={"actions": "flat"})


class _RegisterAfterGymnasium:
    """Registers the environments right after ``gymnasium`` is first imported (a post-import hook: it finds the
    module with the other finders and has its loader register them once the module has run), then leaves. A
    meta path finder by protocol: importlib.abc would cost ``import mrta`` a few milliseconds."""

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        sys.meta_path.remove(self)  # once, and the other finders find it
        import importlib.util

        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        run = spec.loader.exec_module

        def run_then_register(module) -> None:
            run(module)
            register_gymnasium_env()

        spec.loader.exec_module = run_then_register  # this spec's own loader, made for this import
        return spec


if "gymnasium" in sys.modules:  # free then; importing Gymnasium here would cost the CLI's start 0.15 s
    register_gymnasium_env()
elif not any(isinstance(f, _RegisterAfterGymnasium) for f in sys.meta_path):
    sys.meta_path.insert(0, _RegisterAfterGymnasium())
