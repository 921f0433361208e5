"""What a scheduler sees and does: the observation of a decision epoch, the two actions, and an episode's schedule
and result. Defined once, next to the simulator (:mod:`mrta.sim`, which re-exports every name), and shared by every
scheduler, heuristic or learned."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numpy as np

from mrta.core import build, rules
from mrta.core.rules import Seen
from mrta.core.state import DONE, EXECUTABLE, Static
from mrta.execution import ExecutionModel
from mrta.instance import Instance


def _index(value: object, what: str, smallest: int) -> int:
    """``value`` as an int: an integer (Python or numpy), not a bool, a float or a string, at least ``smallest``."""
    if type(value) is int and value >= smallest:  # the common case, checked first: actions are made per decision
        return value
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{what} must be an integer, got {type(value).__name__} {value!r}")
    if value < smallest:
        raise ValueError(f"{what} must be at least {smallest}, got {value}")
    return int(value)


@dataclass(frozen=True, slots=True)
class Assign:
    """Give ``robots`` free robots to executable task ``task`` (a global task id)."""

    task: int
    robots: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "task", _index(self.task, "Assign.task", 0))
        object.__setattr__(self, "robots", _index(self.robots, "Assign.robots", 1))


@dataclass(frozen=True, slots=True)
class SetParallelism:
    """The paper's action ``(t, p)``: start ``task`` with up to ``limit`` robots busy in its group."""

    task: int
    limit: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "task", _index(self.task, "SetParallelism.task", 0))
        object.__setattr__(self, "limit", _index(self.limit, "SetParallelism.limit", 1))


Action = Assign | SetParallelism


class SchedulePart(NamedTuple):
    """One robot's part of one task."""

    robot: int
    task: int
    group: int
    transfer_start: float
    work_start: float
    end: float


@dataclass(frozen=True, eq=False)
class Observation:
    """What a scheduler sees at a decision epoch. Arrays are indexed by global task id
    (see :attr:`Instance.group_offsets`) or by group; they are copies, safe to keep."""

    time: float
    instance: Instance
    model: ExecutionModel
    """The execution model; schedulers may use only its nominal parts (``nominal_time``, ``transfer``)."""
    task_state: np.ndarray
    """``WAITING``, ``EXECUTABLE``, ``RUNNING`` or ``DONE`` per task."""
    robots_on_task: np.ndarray
    """Robots currently travelling to or working on each task (the paper's ``q``)."""
    task_start: np.ndarray
    """Assignment time per task (``nan`` before)."""
    task_expected_end: np.ndarray
    """Nominal end estimate of assigned tasks (actual end once done; ``nan`` before)."""
    group_busy: np.ndarray
    """Robots currently engaged on each group's tasks."""
    free_robots: np.ndarray
    """Ids of the free robots, ascending."""
    free_robot_location: np.ndarray
    """Location (group, or ``-1`` for the depot) of each free robot."""
    robot_task: np.ndarray
    """The task each robot is engaged on (its dispatcher knows whom it sent where), ``-1`` when free."""
    robot_work_start: np.ndarray
    """When each engaged robot's work begins (its assignment plus its travel: both known), ``nan`` when free."""
    robot_expected_end: np.ndarray
    """Each engaged robot's nominal end of its part (``robot_work_start`` plus the nominal time), ``nan`` when
    free or when its part is over and it waits for its coalition (``release="coalition"``)."""

    @property
    def num_free(self) -> int:
        return len(self.free_robots)

    @cached_property
    def executable(self) -> np.ndarray:
        """Global ids of the executable tasks, ascending."""
        return np.flatnonzero(self.task_state == EXECUTABLE)

    @cached_property
    def core_view(self) -> tuple[Seen, Static]:
        """What the compiled rules (:mod:`mrta.core.rules`) read of this observation: its observable state, and the
        instance's arrays with the nominal model."""
        return build.seen(self), build.rule_static(self.instance, self.model)

    @cached_property
    def group_done(self) -> np.ndarray:
        done = self.task_state == DONE
        return np.logical_and.reduceat(done, self.instance.group_offsets[:-1])

    @cached_property
    def remaining_workload(self) -> np.ndarray:
        """The paper's ``w1``: the full workload before a task starts, 0 once done, and while it
        runs the workload times the nominal fraction of its time still ahead (at least 0), as the
        simulator's rules read it (:func:`mrta.core.rules.remaining_workload`)."""
        return rules.remaining_workloads(self.task_state, self.instance.workloads, self.task_start,
                                         self.task_expected_end, float(self.time))  # fmt: skip

    def task_features(self) -> np.ndarray:
        """The paper's node features ``x = (w1, w2, q)``, unscaled, shape ``(num_tasks, 3)``."""
        return np.stack(
            [self.remaining_workload, self.instance.workloads, self.robots_on_task.astype(np.float64)],
            axis=1,
        )

    def robots_for_limit(self, task: int, limit: int) -> int:
        """How many robots ``SetParallelism(task, limit)`` would assign."""
        busy = int(self.group_busy[self.instance.task_group[task]])
        return max(0, min(self.num_free, limit - busy))

    def limit_mask(self, group: int) -> np.ndarray:
        """Feasible ``p`` for a task of ``group``: ``mask[p - 1]`` for ``p = 1..num_robots``."""
        p = np.arange(1, self.instance.num_robots + 1)
        return p > self.group_busy[group]


@dataclass
class EpisodeResult:
    """Outcome of one episode."""

    group_completion: np.ndarray
    schedule: list[SchedulePart] = field(repr=False)
    decisions: int

    @property
    def average_completion(self) -> float:
        """The paper's objective: mean completion time of the task groups."""
        return float(self.group_completion.mean())

    @property
    def makespan(self) -> float:
        return float(self.group_completion.max())


def checked_model(instance: object, model: object) -> ExecutionModel:
    """A simulator's arguments checked: ``instance`` an :class:`~mrta.instance.Instance`, ``model`` an
    :class:`~mrta.execution.ExecutionModel` or ``None`` (the calibrated default, returned then)."""
    if not isinstance(instance, Instance):
        raise TypeError(f"MRTAEnv needs an Instance, got {type(instance).__name__}")
    if model is not None and not isinstance(model, ExecutionModel):
        raise TypeError(f"model must be an ExecutionModel, got {type(model).__name__}")
    return model if model is not None else ExecutionModel()


def check_action(action: object) -> None:
    if not isinstance(action, (Assign, SetParallelism)):
        raise TypeError(f"an action is an Assign or a SetParallelism, got {type(action).__name__} {action!r}")


def resolve_action(
    action: Action, instance: Instance, task_state: np.ndarray, free: int, group_busy: np.ndarray
) -> tuple[int, int]:
    """The ``(task, robots)`` an action starts in a state (each task's state, the free robots, each group's busy
    robots); a ``ValueError`` saying why if it starts none."""
    task = int(action.task)
    if not 0 <= task < instance.num_tasks or task_state[task] != EXECUTABLE:
        raise ValueError(f"task {task} is not executable now")
    if isinstance(action, Assign):
        k = int(action.robots)
        if not 1 <= k <= free:
            raise ValueError(f"cannot assign {k} robots: {free} are free")
        return task, k
    if isinstance(action, SetParallelism):
        limit = int(action.limit)
        if not 1 <= limit <= instance.num_robots:
            raise ValueError(f"parallelism limit {limit} is outside 1..{instance.num_robots}")
        k = min(free, limit - int(group_busy[instance.task_group[task]]))
        if k < 1:
            raise ValueError(f"parallelism limit {limit} assigns no robot to task {task}")
        return task, k
    raise TypeError(f"unknown action {action!r}")
