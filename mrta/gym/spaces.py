"""The Gymnasium env's spaces: how an :class:`~mrta.sim.Observation` becomes fixed-size arrays, and an action
becomes a :class:`~mrta.sim.SetParallelism`.

One :class:`Encoding` serves the env and :class:`~mrta.gym.agent.GymAgent` (a Gym-trained agent scored by the
project's harness), so an agent sees the same arrays in training and in evaluation. It is fixed by the scale
(robots, groups), the padding, and two choices:

* ``actions="flat"``: ``Discrete(max_tasks * robots)``, action ``task * robots + (p - 1)``, whose
  ``mask`` is exact: an action is unmasked exactly when the simulator takes it as it is. Use it with any
  library that takes one flat mask (sb3-contrib's MaskablePPO, RLlib's action masking, CleanRL-style code).
* ``actions="pair"``: ``MultiDiscrete([max_tasks, robots])``, ``(task, p - 1)``. Its mask (MaskablePPO's
  flat per-dimension convention) cannot tie ``p`` to the task, so a sampled pair may still be infeasible;
  :meth:`Encoding.limit_mask` gives the exact ``p`` of a task, for autoregressive heads.

* ``observation="raw"``: the simulator's quantities, in time and workload units;
* ``observation="normalized"``: every amount and count a float32 in ``[0, 1]``: workloads divided by
  ``max_workload``, robot counts by ``robots``, and the clock squashed as ``t / (t + time_scale)`` with
  ``time_scale`` the nominal time of one robot on the largest workload; the discrete parts (task states,
  groups, edges, the executable flags) stay as they are. Use it with a network that does not normalise its
  inputs (SB3's ``MultiInputPolicy``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from gymnasium import spaces

from mrta.execution import ExecutionModel
from mrta.generate import GeneratorConfig
from mrta.instance import Instance
from mrta.sim import EXECUTABLE, Observation

PADDING = 4
"""``task_state`` of the padding entries beyond the instance's tasks."""
ActionKind = Literal["flat", "pair"]
ObservationKind = Literal["raw", "normalized"]
ACTION_KINDS = ("flat", "pair")
OBSERVATION_KINDS = ("raw", "normalized")


@dataclass(frozen=True)
class Encoding:
    """The arrays of one scale: ``max_tasks`` task slots, ``max_edges`` edge slots, ``groups`` group slots."""

    robots: int
    groups: int
    max_tasks: int
    max_edges: int
    max_workload: float
    """The workloads' upper bound (the generator's largest, or a fixed instance's if larger)."""
    time_scale: float
    """The normalised clock's scale: the nominal time of one robot on ``max_workload``."""
    actions: ActionKind = "pair"
    observation: ObservationKind = "raw"

    @classmethod
    def for_scale(
        cls,
        robots: int,
        groups: int,
        model: ExecutionModel,
        generator: GeneratorConfig = GeneratorConfig(),
        max_tasks: int | None = None,
        actions: ActionKind = "pair",
        observation: ObservationKind = "raw",
        max_workload: float | None = None,
    ) -> Encoding:
        """The generator's padding at ``(robots, groups)``: every instance the generator can draw fits it."""
        if actions not in ACTION_KINDS:
            raise ValueError(f"actions must be one of {', '.join(ACTION_KINDS)}, got {actions!r}")
        if observation not in OBSERVATION_KINDS:
            raise ValueError(f"observation must be one of {', '.join(OBSERVATION_KINDS)}, got {observation!r}")
        per_group = generator.max_tasks
        if max_tasks is None:
            max_tasks = groups * per_group
        elif isinstance(max_tasks, bool) or not isinstance(max_tasks, (int, np.integer)) or max_tasks < 1:
            raise ValueError(f"max_tasks must be a positive integer, got {max_tasks!r}")
        workload = float(max(generator.max_workload, max_workload or 0.0))
        return cls(
            robots=int(robots),
            groups=int(groups),
            max_tasks=int(max_tasks),
            max_edges=max(1, groups * per_group * (per_group - 1) // 2),
            max_workload=workload,
            time_scale=float(model.nominal_time(workload, 1)),
            actions=actions,
            observation=observation,
        )

    def check_fits(self, instance: Instance, where: str) -> None:
        """A ``ValueError`` naming ``where`` unless ``instance``'s arrays fit this encoding."""
        problems = []
        if instance.num_robots != self.robots:
            problems.append(f"{instance.num_robots} robots where the env has {self.robots}")
        if instance.num_groups > self.groups:
            problems.append(f"{instance.num_groups} groups, more than the env's {self.groups}")
        if instance.num_tasks > self.max_tasks:
            problems.append(f"{instance.num_tasks} tasks, more than max_tasks={self.max_tasks}")
        if instance.edge_index.shape[1] > self.max_edges:
            problems.append(f"{instance.edge_index.shape[1]} edges, more than the env's {self.max_edges}")
        if instance.workloads.max() > self.max_workload:
            problems.append(f"a workload above the env's bound {self.max_workload:g}")
        if problems:
            raise ValueError(f"{where}: the instance does not fit the env: it has {'; '.join(problems)}")

    # ------------------------------------------------------------------ spaces
    def observation_space(self) -> spaces.Dict:
        t, e, m, g = self.max_tasks, self.max_edges, self.robots, self.groups
        discrete = {
            "task_state": spaces.MultiDiscrete(np.full(t, PADDING + 1)),
            "task_group": spaces.MultiDiscrete(np.full(t, g + 1)),
            "edges": spaces.Box(0, t - 1, (e, 2), np.int64),
            "num_edges": spaces.Discrete(e + 1),
            "executable": spaces.MultiBinary(t),
        }
        if self.observation == "normalized":
            unit = {
                name: spaces.Box(0.0, 1.0, (size,), np.float32)
                for name, size in (
                    ("workload", t),
                    ("remaining_workload", t),
                    ("robots_on_task", t),
                    ("free_robots", 1),
                    ("group_busy", g),
                    ("time", 1),
                )
            }
            return spaces.Dict({**unit, **discrete})
        return spaces.Dict(
            {
                "workload": spaces.Box(0.0, self.max_workload, (t,), np.float32),
                "remaining_workload": spaces.Box(0.0, self.max_workload, (t,), np.float32),
                "robots_on_task": spaces.Box(0, m, (t,), np.int64),
                "free_robots": spaces.Discrete(m + 1),
                "group_busy": spaces.Box(0, m, (g,), np.int64),
                # Lognormal congestion leaves the clock unbounded in law; a finite top keeps check_env quiet.
                "time": spaces.Box(0.0, np.finfo(np.float64).max, (1,), np.float64),
                **discrete,
            }
        )

    def action_space(self) -> spaces.Space:
        if self.actions == "flat":
            return spaces.Discrete(self.max_tasks * self.robots)
        return spaces.MultiDiscrete([self.max_tasks, self.robots])

    # ------------------------------------------------------------------ arrays
    def encode(self, obs: Observation) -> dict[str, np.ndarray]:
        """``obs`` as the observation space's arrays, padded."""
        inst = obs.instance
        n, t = inst.num_tasks, self.max_tasks

        def padded(values: np.ndarray, fill, dtype) -> np.ndarray:
            out = np.full(t, fill, dtype=dtype)
            out[:n] = values
            return out

        edges = np.zeros((self.max_edges, 2), dtype=np.int64)
        real = inst.edge_index.T
        edges[: len(real)] = real
        group_busy = np.zeros(self.groups, dtype=np.int64)
        group_busy[: inst.num_groups] = obs.group_busy
        out = {
            "task_state": padded(obs.task_state, PADDING, np.int64),
            "task_group": padded(inst.task_group, self.groups, np.int64),
            "edges": edges,
            "num_edges": np.int64(len(real)),
            "executable": padded(obs.task_state == EXECUTABLE, 0, np.int8),
        }
        if self.observation == "normalized":
            w, m = self.max_workload, self.robots
            out.update(
                workload=padded(inst.workloads / w, 0.0, np.float32),
                remaining_workload=padded(obs.remaining_workload / w, 0.0, np.float32),
                robots_on_task=padded(obs.robots_on_task / m, 0.0, np.float32),
                free_robots=np.array([obs.num_free / m], dtype=np.float32),
                group_busy=(group_busy / m).astype(np.float32),
                time=np.array([obs.time / (obs.time + self.time_scale)], dtype=np.float32),
            )
        else:
            out.update(
                workload=padded(inst.workloads, 0.0, np.float32),
                remaining_workload=padded(obs.remaining_workload, 0.0, np.float32),
                robots_on_task=padded(obs.robots_on_task, 0, np.int64),
                free_robots=np.int64(obs.num_free),
                group_busy=group_busy,
                time=np.array([obs.time], dtype=np.float64),
            )
        return out

    def mask(self, obs: Observation) -> np.ndarray:
        """The action mask in the library convention of :attr:`actions` (see the module docstring)."""
        feasible = self._feasible_limits(obs)  # (executable tasks, robots)
        if self.actions == "flat":
            mask = np.zeros((self.max_tasks, self.robots), dtype=bool)
            mask[obs.executable] = feasible
            return mask.reshape(-1)
        tasks = np.zeros(self.max_tasks, dtype=bool)
        tasks[obs.executable] = True
        return np.concatenate([tasks, feasible.any(axis=0)])

    def limit_mask(self, obs: Observation, task: int) -> np.ndarray:
        """The feasible ``p - 1`` for ``task``."""
        if isinstance(task, (bool, np.bool_)) or not isinstance(task, (int, np.integer)):
            raise TypeError(f"limit_mask: task must be an integer, got {task!r}")
        if not 0 <= task < obs.instance.num_tasks:
            raise ValueError(f"limit_mask: task {task} is outside 0..{obs.instance.num_tasks - 1}")
        return obs.limit_mask(int(obs.instance.task_group[task]))

    def decode(self, action, obs: Observation) -> tuple[int, int, bool]:
        """``(task, p, repaired)``: the action as a task and a limit, an infeasible one repaired (the lowest
        executable task, and the smallest ``p`` that assigns a robot)."""
        values = np.asarray(action).reshape(-1)
        if not np.issubdtype(values.dtype, np.integer):
            raise TypeError(f"an action is integers, got {action!r}")
        if self.actions == "flat":
            if values.shape != (1,):
                raise TypeError(f"a flat action is one integer, task * robots + (p - 1), got {action!r}")
            task, limit = divmod(int(values[0]), self.robots)
        elif values.shape == (2,):
            task, limit = int(values[0]), int(values[1])
        else:
            raise TypeError(f"an action is two integers (task, p - 1), got {action!r}")
        limit += 1
        repaired = False
        if not (0 <= task < obs.instance.num_tasks and obs.task_state[task] == EXECUTABLE):
            task, repaired = int(obs.executable[0]), True
        busy = int(obs.group_busy[obs.instance.task_group[task]])
        if not busy < limit <= self.robots:
            limit, repaired = busy + 1, True
        return task, limit, repaired

    def _feasible_limits(self, obs: Observation) -> np.ndarray:
        busy = obs.group_busy[obs.instance.task_group[obs.executable]]
        return np.arange(1, self.robots + 1)[None, :] > busy[:, None]
