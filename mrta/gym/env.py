"""The problem as registered Gymnasium environments, for any RL library.

:class:`~mrta.sim.MRTAEnv` stays the fast core; :class:`MRTAGymEnv` wraps it with
Gymnasium's spaces, seeding and checks (the spaces are :mod:`mrta.gym.spaces`)::

    import gymnasium
    import mrta.gym  # registers mrta/MRTA-v0 and mrta/MRTAFlat-v0

    env = gymnasium.make("mrta/MRTAFlat-v0", robots=5, groups=5, observation="normalized", seed=0)

``mrta/MRTAFlat-v0`` is ``mrta/MRTA-v0`` with ``actions="flat"``: a ``Discrete`` action whose
``action_masks()`` is exact, for libraries that take one flat mask (sb3-contrib's MaskablePPO);
``mrta/MRTA-v0`` keeps the paper's ``(task, p - 1)`` pair as ``MultiDiscrete``.

**Instances.** A fresh one per episode from the generator (``robots``, ``groups``, ``generator``),
drawn from the environment's ``np_random``: ``reset(seed=s)`` fixes the instance and the execution
noise of that episode and of the ones after it, as Gymnasium specifies. Or a fixed
:class:`~mrta.instance.Instance` (``instance=``), padded like the generator's instances of its scale,
so an agent trained on the generator scores the fixed instance with the same arrays.
``reset(options={"instance": inst})`` plays ``inst`` in that episode (it must fit the padding: same
robots, at most ``groups`` groups and ``max_tasks`` tasks); any other option is refused.

**Observation**: a ``spaces.Dict`` of fixed-size arrays, padded to ``max_tasks`` tasks (the
generator's ``max_tasks`` per group times ``groups``, unless given) and the generator's
most edges (every order-respecting pair of a group). Task ``i`` is the instance's global task ``i``;
padding has state :data:`PADDING` and group ``groups``. We chose padded arrays over
``spaces.Graph`` because every RL library batches fixed shapes, and a GNN reads the edge list as is:

* ``workload``, ``remaining_workload``: the paper's ``w2`` and ``w1`` per task;
* ``robots_on_task``: the paper's ``q``;
* ``task_state``: 0 waiting, 1 executable, 2 running, 3 done, :data:`PADDING`;
* ``task_group``: each task's group;
* ``edges`` ``(max_edges, 2)``: predecessor and successor, the first ``num_edges`` rows real,
  the rest zeros;
* ``executable``: 1 for the executable tasks;
* ``free_robots``; ``group_busy``: robots engaged per group; ``time``.

``observation="normalized"`` puts every amount and count in ``[0, 1]`` (see :mod:`mrta.gym.spaces`);
``"raw"`` (the default) keeps time and workload units.

**Action**: the paper's ``(task, p)``: start the task with ``min(free, p - busy)`` robots of its
group (see :class:`~mrta.sim.SetParallelism`), flat (``task * robots + p - 1``) or as a pair.
``action_masks()`` (and ``info["action_mask"]``) is the mask of MaskablePPO's convention.

**Infeasible actions** never raise (``check_env`` samples the whole action space): a task that is
not executable is replaced by the executable task with the lowest index, and a ``p`` that would
assign no robot by the smallest feasible one (one robot). ``info["invalid_action"]`` says when that
happened; under the flat mask it never does for an unmasked action.

**Reward**: the core's, paper eq. 1, times ``reward_scale``: minus the integral of the number of
unfinished groups between decisions, so the undiscounted return is minus the sum of group
completion times (times the scale). Episodes terminate after one decision per task and are never
truncated.

**Scoring an agent with the project's harness**: :class:`~mrta.gym.agent.GymAgent` turns any
``predict(observation, action_masks=mask, deterministic=True)`` (SB3's signature) into a
:class:`~mrta.schedulers.Scheduler`, so :func:`mrta.evaluate.evaluate` runs it on the same
instances and noise as every other method.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np

from mrta.execution import ExecutionModel
from mrta.generate import GeneratorConfig, check_scale, generate_instance
from mrta.gym.spaces import PADDING, ActionKind, Encoding, ObservationKind
from mrta.instance import Instance
from mrta.sim import MRTAEnv, Observation, SetParallelism

__all__ = ["DEFAULT_SCALE", "PADDING", "RENDER_MODES", "MRTAGymEnv"]
RENDER_MODES = ("ansi", "rgb_array")


DEFAULT_SCALE = (5, 5)
"""``(robots, groups)`` of an env made with neither an instance nor a scale (the smallest of the paper's)."""


class MRTAGymEnv(gymnasium.Env):
    """Multi-robot task allocation with priority constraints and uncertainty, as a ``gymnasium.Env``."""

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 1}

    def __init__(
        self,
        robots: int | None = None,
        groups: int | None = None,
        instance: Instance | None = None,
        model: ExecutionModel | None = None,
        generator: GeneratorConfig = GeneratorConfig(),
        seed: int | None = None,
        reward_scale: float = 1.0,
        actions: ActionKind = "pair",
        observation: ObservationKind = "raw",
        max_tasks: int | None = None,
        render_mode: str | None = None,
    ):
        if instance is None:
            if robots is None and groups is None:  # gymnasium.make("mrta/MRTA-v0") with no argument
                robots, groups = DEFAULT_SCALE
            if robots is None or groups is None:
                raise ValueError("give either an instance, or robots and groups for the generator (or neither: "
                                 f"{DEFAULT_SCALE[0]}x{DEFAULT_SCALE[1]})")  # fmt: skip
            check_scale(robots, groups, generator)  # the generator's largest instance must fit the limits
        else:
            if not isinstance(instance, Instance):
                raise TypeError(f"instance must be an Instance, got {type(instance).__name__}")
            if (robots, groups) not in ((None, None), (instance.num_robots, instance.num_groups)):
                raise ValueError("robots and groups contradict the given instance")
            robots, groups = instance.num_robots, instance.num_groups
        if model is not None and not isinstance(model, ExecutionModel):
            raise TypeError(f"model must be an ExecutionModel, got {type(model).__name__}")
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode must be one of {', '.join(RENDER_MODES)} or None, got {render_mode!r}")
        self.model = model if model is not None else ExecutionModel()
        largest = float(instance.workloads.max()) if instance is not None else None
        self.encoding = Encoding.for_scale(
            int(robots), int(groups), self.model, generator, max_tasks, actions, observation, largest
        )
        if instance is not None:
            self.encoding.check_fits(instance, "instance")
        elif self.encoding.max_tasks < groups * generator.max_tasks:
            raise ValueError(f"max_tasks={max_tasks} is below the generator's {groups * generator.max_tasks} tasks")
        self.num_robots, self.num_groups = self.encoding.robots, self.encoding.groups
        self.max_tasks, self.max_edges = self.encoding.max_tasks, self.encoding.max_edges
        self.fixed_instance = instance
        self.generator = generator
        if isinstance(reward_scale, bool) or not isinstance(reward_scale, (int, float, np.integer, np.floating)):
            raise TypeError(f"reward_scale must be a number, got {reward_scale!r}")
        if not 0 < reward_scale < np.inf:
            raise ValueError(f"reward_scale must be finite and positive, got {reward_scale!r}")
        self.reward_scale = float(reward_scale)
        self.render_mode = render_mode
        self._first_seed = seed
        self._core: MRTAEnv | None = None
        self._obs: Observation | None = None
        self.observation_space = self.encoding.observation_space()
        self.action_space = self.encoding.action_space()

    # ------------------------------------------------------------------ gymnasium
    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict[str, Any]]:
        if seed is None and self._core is None:
            seed = self._first_seed
        super().reset(seed=seed)
        instance = self._episode_instance(options)
        self._core = MRTAEnv(instance, self.model, record_schedule=self.render_mode == "rgb_array")
        self._obs, _ = self._core.reset(seed=int(self.np_random.integers(2**63 - 1)))
        return self._observation(), self._info(invalid=False)

    def step(self, action) -> tuple[dict, float, bool, bool, dict[str, Any]]:
        if self._core is None or self._obs is None:
            raise RuntimeError("call reset() before step()")
        if self._core.done:
            raise RuntimeError("the episode is over; call reset()")
        task, limit, invalid = self.encoding.decode(action, self._obs)
        self._obs, reward, done, _, core_info = self._core.step(SetParallelism(task, limit))
        info = self._info(invalid)
        info.update({k: v for k, v in core_info.items() if k in ("average_completion", "makespan")})
        return self._observation(), float(reward) * self.reward_scale, done, False, info

    def render(self):
        """``"ansi"``: one line of the state; ``"rgb_array"``: the schedule so far as a Gantt image (robots as
        rows, each part's planned end, the clock as a line), ``(height, width, 3)`` ``uint8``."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() without a render_mode: pass render_mode='ansi' or 'rgb_array'")
            return None
        obs = self._require_obs()
        if self.render_mode == "ansi":
            states = np.bincount(obs.task_state, minlength=4)
            return (
                f"t={obs.time:.1f} free robots {obs.num_free}/{self.num_robots} tasks waiting {states[0]}, "
                f"executable {states[1]}, running {states[2]}, done {states[3]} of {obs.instance.num_tasks}"
            )
        return _gantt_image(self.core.schedule, self.num_robots, obs.time)

    # ------------------------------------------------------------------ masks
    def action_masks(self) -> np.ndarray:
        """The action mask (flat: exact; pair: MaskablePPO's per-dimension convention)."""
        return self.encoding.mask(self._require_obs())

    def limit_mask(self, task: int) -> np.ndarray:
        """The feasible ``p - 1`` for executable ``task``."""
        return self.encoding.limit_mask(self._require_obs(), task)

    @property
    def core(self) -> MRTAEnv:
        """The wrapped simulator (for its ``result()`` and schedule)."""
        if self._core is None:
            raise RuntimeError("call reset() first")
        return self._core

    # ------------------------------------------------------------------ helpers
    def _episode_instance(self, options: dict | None) -> Instance:
        options = dict(options or {})
        instance = options.pop("instance", None)
        if options:
            raise ValueError(f"reset: unknown option(s) {', '.join(map(repr, options))} (known: 'instance')")
        if instance is not None:
            if not isinstance(instance, Instance):
                raise TypeError(f"reset: options['instance'] must be an Instance, got {type(instance).__name__}")
            self.encoding.check_fits(instance, "reset: options['instance']")
            return instance
        if self.fixed_instance is not None:
            return self.fixed_instance
        return generate_instance(self.num_robots, self.num_groups, self.np_random, self.generator)

    def _require_obs(self) -> Observation:
        if self._obs is None:
            raise RuntimeError("call reset() first")
        return self._obs

    def _info(self, invalid: bool) -> dict[str, Any]:
        return {"action_mask": self.action_masks(), "invalid_action": invalid, "time": self._require_obs().time}

    def _observation(self) -> dict[str, np.ndarray]:
        return self.encoding.encode(self._require_obs())


def _gantt_image(schedule, num_robots: int, now: float) -> np.ndarray:
    import matplotlib

    matplotlib.use("Agg")  # an array, never a window
    import matplotlib.pyplot as plt

    from mrta.plots import gantt

    ax = gantt(schedule, num_robots, title=f"t = {now:.0f}")
    ax.axvline(now, color="black", linewidth=1)
    figure = ax.figure
    figure.canvas.draw()
    image = np.asarray(figure.canvas.buffer_rgba())[..., :3].copy()
    plt.close(figure)
    return image
