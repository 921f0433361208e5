"""The problem as a registered Gymnasium environment, ``mrta/MRTA-v0``, for any RL library.

:class:`~mrta.sim.MRTAEnv` stays the fast core; :class:`MRTAGymEnv` wraps it with
Gymnasium's spaces, seeding and checks::

    import gymnasium
    import mrta.gym  # registers mrta/MRTA-v0

    env = gymnasium.make("mrta/MRTA-v0", robots=20, groups=20, seed=0)

**Instances.** A fixed :class:`~mrta.instance.Instance` (``instance=``), or a fresh
one per episode from the generator (``robots``, ``groups``, ``generator``), drawn
from the environment's ``np_random``: ``reset(seed=s)`` fixes the instance and the
execution noise of that episode and of the ones after it, as Gymnasium specifies.

**Observation**: a ``spaces.Dict`` of fixed-size arrays, padded to ``max_tasks``
tasks (the generator's ``max_tasks`` per group times ``groups``, or the fixed
instance's count) and ``max_edges`` edges (every order-respecting pair of a
group). Task ``i`` is the instance's global task ``i``; padding has state
:data:`PADDING` and group ``groups``. We chose padded arrays over ``spaces.Graph``
because every RL library batches fixed shapes, and a GNN reads the edge list as is:

* ``workload``, ``remaining_workload``: the paper's ``w2`` and ``w1`` per task;
* ``robots_on_task``: the paper's ``q``;
* ``task_state``: 0 waiting, 1 executable, 2 running, 3 done, :data:`PADDING`;
* ``task_group``: each task's group;
* ``edges`` ``(max_edges, 2)``: predecessor and successor, the first
  ``num_edges`` rows real, the rest zeros;
* ``executable``: 1 for the executable tasks;
* ``free_robots``; ``group_busy``: robots engaged per group; ``time``.

**Action**: the paper's ``(task, p)`` as ``MultiDiscrete([max_tasks, robots])``:
the task index and ``p - 1``. It assigns ``min(free, p - busy)`` robots of the
task's group (see :class:`~mrta.sim.SetParallelism`). ``action_masks()`` (and
``info["action_mask"]``) is the flat mask of MaskablePPO's convention: the
executable tasks, then the ``p`` feasible for at least one of them. The ``p``
part is per dimension, so a sampled ``p`` can still be infeasible for the sampled
task; ``limit_mask(task)`` gives the exact one.

**Infeasible actions** never raise (``check_env`` samples the whole action
space): a task that is not executable is replaced by the executable task with
the lowest index, and a ``p`` that would assign no robot by the smallest feasible
one (one robot). ``info["invalid_action"]`` says when that happened.

**Reward**: the core's, paper eq. 1, times ``reward_scale``: minus the integral of
the number of unfinished groups between decisions, so the undiscounted return is
minus the sum of group completion times (times the scale). Episodes terminate
after one decision per task and are never truncated.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from mrta import register_gymnasium_env
from mrta.execution import ExecutionModel
from mrta.generate import GeneratorConfig, check_scale, generate_instance
from mrta.instance import MAX_WORKLOAD, Instance
from mrta.sim import EXECUTABLE, MRTAEnv, Observation, SetParallelism

PADDING = 4
"""``task_state`` of the padding entries beyond the instance's tasks."""


class MRTAGymEnv(gymnasium.Env):
    """Multi-robot task allocation with priority constraints and uncertainty, as a ``gymnasium.Env``."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        robots: int | None = None,
        groups: int | None = None,
        instance: Instance | None = None,
        model: ExecutionModel | None = None,
        generator: GeneratorConfig = GeneratorConfig(),
        seed: int | None = None,
        reward_scale: float = 1.0,
    ):
        if instance is None:
            if robots is None or groups is None:
                raise ValueError("give either an instance, or robots and groups for the generator")
            check_scale(robots, groups, generator)  # the generator's largest instance must fit the limits
            self.num_robots, self.num_groups = int(robots), int(groups)
            self.max_tasks = self.num_groups * generator.max_tasks
            self.max_edges = self.num_groups * generator.max_tasks * (generator.max_tasks - 1) // 2
        else:
            if not isinstance(instance, Instance):
                raise TypeError(f"instance must be an Instance, got {type(instance).__name__}")
            if (robots, groups) not in ((None, None), (instance.num_robots, instance.num_groups)):
                raise ValueError("robots and groups contradict the given instance")
            self.num_robots, self.num_groups = instance.num_robots, instance.num_groups
            self.max_tasks = instance.num_tasks
            self.max_edges = max(1, instance.edge_index.shape[1])
        self.fixed_instance = instance
        self.model = model if model is not None else ExecutionModel()
        self.generator = generator
        if isinstance(reward_scale, bool) or not isinstance(reward_scale, (int, float, np.integer, np.floating)):
            raise TypeError(f"reward_scale must be a number, got {reward_scale!r}")
        if not 0 < reward_scale < np.inf:
            raise ValueError(f"reward_scale must be finite and positive, got {reward_scale!r}")
        self.reward_scale = float(reward_scale)
        self._first_seed = seed
        self._core: MRTAEnv | None = None
        self._obs: Observation | None = None

        t, e, m, g = self.max_tasks, self.max_edges, self.num_robots, self.num_groups
        self.observation_space = spaces.Dict(
            {
                "workload": spaces.Box(0.0, MAX_WORKLOAD, (t,), np.float32),
                "remaining_workload": spaces.Box(0.0, MAX_WORKLOAD, (t,), np.float32),
                "robots_on_task": spaces.Box(0, m, (t,), np.int64),
                "task_state": spaces.MultiDiscrete(np.full(t, PADDING + 1)),
                "task_group": spaces.MultiDiscrete(np.full(t, g + 1)),
                "edges": spaces.Box(0, t - 1, (e, 2), np.int64),
                "num_edges": spaces.Discrete(e + 1),
                "executable": spaces.MultiBinary(t),
                "free_robots": spaces.Discrete(m + 1),
                "group_busy": spaces.Box(0, m, (g,), np.int64),
                "time": spaces.Box(0.0, np.inf, (1,), np.float64),
            }
        )
        self.action_space = spaces.MultiDiscrete([t, m])

    # ------------------------------------------------------------------ gymnasium
    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict[str, Any]]:
        if seed is None and self._core is None:
            seed = self._first_seed
        super().reset(seed=seed)
        if self.fixed_instance is not None:
            instance = self.fixed_instance
        else:
            instance = generate_instance(self.num_robots, self.num_groups, self.np_random, self.generator)
        self._core = MRTAEnv(instance, self.model, record_schedule=False)
        self._obs, _ = self._core.reset(seed=int(self.np_random.integers(2**63 - 1)))
        return self._observation(), self._info(invalid=False)

    def step(self, action) -> tuple[dict, float, bool, bool, dict[str, Any]]:
        if self._core is None or self._obs is None:
            raise RuntimeError("call reset() before step()")
        if self._core.done:
            raise RuntimeError("the episode is over; call reset()")
        task, limit, invalid = self._feasible(action)
        self._obs, reward, done, _, core_info = self._core.step(SetParallelism(task, limit))
        info = self._info(invalid)
        info.update({k: v for k, v in core_info.items() if k in ("average_completion", "makespan")})
        return self._observation(), float(reward) * self.reward_scale, done, False, info

    # ------------------------------------------------------------------ masks
    def action_masks(self) -> np.ndarray:
        """Flat mask over ``max_tasks + robots`` (MaskablePPO's convention for ``MultiDiscrete``)."""
        obs = self._require_obs()
        tasks = np.zeros(self.max_tasks, dtype=bool)
        tasks[obs.executable] = True
        limits = np.zeros(self.num_robots, dtype=bool)
        if len(obs.executable):
            least_busy = int(obs.group_busy[obs.instance.task_group[obs.executable]].min())
            limits[least_busy:] = True
        return np.concatenate([tasks, limits])

    def limit_mask(self, task: int) -> np.ndarray:
        """The feasible ``p - 1`` for executable ``task``."""
        obs = self._require_obs()
        if isinstance(task, (bool, np.bool_)) or not isinstance(task, (int, np.integer)):
            raise TypeError(f"limit_mask: task must be an integer, got {task!r}")
        if not 0 <= task < obs.instance.num_tasks:
            raise ValueError(f"limit_mask: task {task} is outside 0..{obs.instance.num_tasks - 1}")
        return obs.limit_mask(int(obs.instance.task_group[task]))

    @property
    def core(self) -> MRTAEnv:
        """The wrapped simulator (for its ``result()`` and schedule)."""
        if self._core is None:
            raise RuntimeError("call reset() first")
        return self._core

    # ------------------------------------------------------------------ helpers
    def _require_obs(self) -> Observation:
        if self._obs is None:
            raise RuntimeError("call reset() first")
        return self._obs

    def _feasible(self, action) -> tuple[int, int, bool]:
        obs = self._require_obs()
        values = np.asarray(action).reshape(-1)
        if values.shape != (2,) or not np.issubdtype(values.dtype, np.integer):
            raise TypeError(f"an action is two integers (task, p - 1), got {action!r}")
        task, limit = int(values[0]), int(values[1]) + 1
        invalid = False
        if not (0 <= task < obs.instance.num_tasks and obs.task_state[task] == EXECUTABLE):
            task, invalid = int(obs.executable[0]), True
        busy = int(obs.group_busy[obs.instance.task_group[task]])
        if not busy < limit <= self.num_robots:
            limit, invalid = busy + 1, True
        return task, limit, invalid

    def _info(self, invalid: bool) -> dict[str, Any]:
        return {"action_mask": self.action_masks(), "invalid_action": invalid, "time": self._require_obs().time}

    def _observation(self) -> dict[str, np.ndarray]:
        obs = self._require_obs()
        inst = obs.instance
        n, t = inst.num_tasks, self.max_tasks

        def padded(values: np.ndarray, fill, dtype) -> np.ndarray:
            out = np.full(t, fill, dtype=dtype)
            out[:n] = values
            return out

        edges = np.zeros((self.max_edges, 2), dtype=np.int64)
        real = inst.edge_index.T
        edges[: len(real)] = real
        return {
            "workload": padded(inst.workloads, 0.0, np.float32),
            "remaining_workload": padded(obs.remaining_workload, 0.0, np.float32),
            "robots_on_task": padded(obs.robots_on_task, 0, np.int64),
            "task_state": padded(obs.task_state, PADDING, np.int64),
            "task_group": padded(inst.task_group, self.num_groups, np.int64),
            "edges": edges,
            "num_edges": np.int64(len(real)),
            "executable": padded(obs.task_state == EXECUTABLE, 0, np.int8),
            "free_robots": np.int64(obs.num_free),
            "group_busy": obs.group_busy.astype(np.int64),
            "time": np.array([obs.time], dtype=np.float64),
        }


register_gymnasium_env()  # gymnasium.make("mrta/MRTA-v0", ...) works after ``import mrta.gym``
