"""A Gym-trained agent as a scheduler of the project's harness: any SB3-style ``predict`` on the env's arrays."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium
import numpy as np

from mrta.gym.env import MRTAGymEnv
from mrta.instance import Instance
from mrta.schedulers.base import Scheduler
from mrta.sim import Observation, SetParallelism

Predict = Callable[..., tuple[Any, Any]]
"""``predict(observation, action_masks=mask, deterministic=True) -> (action, state)``, as SB3's models."""


class GymAgent(Scheduler):
    """A Gym-trained agent as a project :class:`~mrta.schedulers.Scheduler`.

    ``predict`` is any callable with SB3's signature (``model.predict`` of a MaskablePPO, or a function);
    ``env`` is the env it was trained on (its spaces, or any env of the same scale and options), so every
    decision sees the arrays of training. Each decision encodes the harness's observation, passes the mask,
    and takes the action; :attr:`repaired` counts actions that had to be repaired (never, for an unmasked
    flat action).
    """

    def __init__(self, predict: Predict, env: MRTAGymEnv | gymnasium.Env, name: str = "agent", deterministic=True):
        if not callable(predict):
            raise TypeError(f"predict must be callable, got {type(predict).__name__}")
        base = getattr(env, "unwrapped", env)
        if not isinstance(base, MRTAGymEnv):
            raise TypeError(f"env must be an MRTAGymEnv (or wrap one), got {type(base).__name__}")
        self.predict, self.encoding, self.name = predict, base.encoding, name
        self.deterministic = bool(deterministic)
        self.repaired = 0
        self.decisions = 0

    def reset(self, instance: Instance, seed: int | None = None) -> None:
        self.encoding.check_fits(instance, f"{self.name}")

    def act(self, obs: Observation) -> SetParallelism:
        mask = self.encoding.mask(obs)
        action, _ = self.predict(self.encoding.encode(obs), action_masks=mask, deterministic=self.deterministic)
        task, limit, repaired = self.encoding.decode(np.asarray(action).astype(np.int64), obs)
        self.repaired += repaired
        self.decisions += 1
        return SetParallelism(task, limit)
