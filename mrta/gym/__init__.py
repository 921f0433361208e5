"""The problem as Gymnasium environments (ours): the env (:mod:`mrta.gym.env`), its spaces
(:mod:`mrta.gym.spaces`), a Gym-trained agent as a scheduler of the harness (:mod:`mrta.gym.agent`) and the
env's reference client, sb3-contrib's MaskablePPO (:mod:`mrta.gym.client`, loaded only when imported).

Importing this package registers ``mrta/MRTA-v0`` and ``mrta/MRTAFlat-v0`` with Gymnasium by string entry
points, as Gymnasium's own packages do; ``gymnasium.make("mrta.gym:mrta/MRTA-v0")`` imports it itself::

    import gymnasium
    import mrta.gym

    gymnasium.register_envs(mrta.gym)  # a no-op that tells linters the import is used
    env = gymnasium.make("mrta/MRTAFlat-v0", robots=5, groups=5)

``import mrta`` alone never loads Gymnasium, so the command line does not wait for it.
"""

from __future__ import annotations

import gymnasium

from mrta.gym.agent import GymAgent
from mrta.gym.env import DEFAULT_SCALE, RENDER_MODES, MRTAGymEnv
from mrta.gym.spaces import PADDING, Encoding

ENV_ID = "mrta/MRTA-v0"
"""The id of :class:`~mrta.gym.env.MRTAGymEnv` with the paper's ``(task, p)`` pair as ``MultiDiscrete``."""
FLAT_ENV_ID = "mrta/MRTAFlat-v0"
"""The same env with ``actions="flat"``: one ``Discrete`` action and an exact mask."""
ENTRY_POINT = "mrta.gym.env:MRTAGymEnv"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point=ENTRY_POINT)
if FLAT_ENV_ID not in gymnasium.registry:
    gymnasium.register(id=FLAT_ENV_ID, entry_point=ENTRY_POINT, kwargs={"actions": "flat"})

__all__ = ["DEFAULT_SCALE", "ENV_ID", "FLAT_ENV_ID", "PADDING", "RENDER_MODES", "Encoding", "GymAgent", "MRTAGymEnv"]
