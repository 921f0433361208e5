"""mrta: multi-robot task allocation with precedence constraints and uncertain execution times."""

from mrta.execution import ExecutionModel, USLDuration
from mrta.gym import register as _register_gymnasium_env
from mrta.instance import Instance, InstanceError, TaskGroup, load_instance, save_instance
from mrta.sim import Assign, EpisodeResult, MRTAEnv, Observation, SetParallelism

__version__ = "0.1.0"

_register_gymnasium_env()  # gymnasium.make("mrta/MRTA-v0", ...) works after ``import mrta``

__all__ = [
    "Assign",
    "EpisodeResult",
    "ExecutionModel",
    "Instance",
    "InstanceError",
    "MRTAEnv",
    "Observation",
    "SetParallelism",
    "TaskGroup",
    "USLDuration",
    "load_instance",
    "save_instance",
]
