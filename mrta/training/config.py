"""What a training run depends on: :class:`TrainConfig`, validated once, here.

Each field carries its help and its accepted range as metadata (:func:`mrta.settings.setting`), so the
CLI's training options are generated from it (``mrta train --help``): a new setting is one
edit, here. A config holds its :class:`~mrta.execution.ExecutionModel` itself; in a
checkpoint it is written as the plain data of :func:`~mrta.execution.model_to_dict`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Mapping
from dataclasses import MISSING, asdict, dataclass, field, fields
from typing import TYPE_CHECKING, Any

from mrta.execution import ExecutionModel, model_from_dict, model_to_dict
from mrta.generate import check_scale
from mrta.instance import MAX_ROBOTS, MAX_TASKS
from mrta.nn.config import PolicyConfig
from mrta.seeding import MAX_SEED
from mrta.settings import setting

if TYPE_CHECKING:
    from mrta.schedulers import Scheduler


class ConfigError(ValueError):
    """A training setting is invalid; ``field`` names it (the CLI turns it into its option)."""

    def __init__(self, field: str, problem: str):
        super().__init__(f"{field}: {problem}")
        self.field = field
        self.problem = problem


IMITATION_STATES = ("expert", "learner", "self", "search")
"""The values of :attr:`TrainConfig.imitation_states`."""


EXACT_TEACHER = "exact"
"""The teacher that is no registered scheduler: the branch and bound from each state
(:class:`mrta.exact.replan.ExactReplanning`), whose labels are optimal where its search ends."""


def _schedulers() -> tuple[str, ...]:
    from mrta.schedulers import SCHEDULERS

    return (*SCHEDULERS, EXACT_TEACHER)


def expert_factory(name: str) -> Callable[[], Scheduler]:
    """What makes the expert ``name`` (one of :func:`_schedulers`): the exact teacher's class, else the registered
    scheduler's factory (a ``ValueError`` naming the choices for an unknown name). Both are picklable."""
    if name == EXACT_TEACHER:
        from mrta.exact.replan import ExactReplanning

        return ExactReplanning
    from mrta.schedulers import SCHEDULERS, make_scheduler

    if name not in SCHEDULERS:
        make_scheduler(name)  # its error names the choices
    return SCHEDULERS[name]


@dataclass
class TrainConfig:
    """Everything a training run depends on; stored in its checkpoint."""

    robots: int = setting(5, "robots per training instance", 1, MAX_ROBOTS)
    groups: int = setting(5, "task groups per training instance", 1, MAX_TASKS)
    iterations: int = setting(1000, "policy updates (the paper: 12000 per scale)", 1, 10**7)
    rollouts: int = setting(
        8, "episodes of the same instance per iteration; their mean is the baseline (at least 2)", 2, 1024
    )
    learning_rate: float = setting(1e-3, "Adam's step size (the paper's 1e-3)", 0.0, 1.0, positive=True)
    entropy_start: float = setting(0.05, "weight of the normalized entropy bonus at the first RL iteration", 0.0, 10.0)
    entropy_end: float = setting(0.001, "weight of the entropy bonus after the decay", 0.0, 10.0)
    entropy_decay_iterations: int = setting(500, "iterations of the entropy weight's linear decay", 0, 10**7)
    max_grad_norm: float = setting(1.0, "gradient-norm clipping threshold", 0.0, 1e6, positive=True)
    validate_every: int = setting(25, "iterations between greedy validations (and best-weights updates)", 1, 10**7)
    validation_instances: int = setting(10, "size of the fixed validation set", 1, 10_000)
    imitation_iterations: int = setting(
        0, "warm start: clone --imitation-expert for this many iterations first (0: pure REINFORCE)", 0, 10**7
    )
    imitation_expert: str = setting(
        "mininterfere",
        "the scheduler cloned during the warm start (or 'exact': the branch and bound)",
        choices=_schedulers,
    )
    imitation_states: str = setting(
        "expert",
        "whose episodes the warm start learns from: 'expert' (behaviour cloning on the expert's own episodes), "
        "'learner' (DAgger: the policy's own sampled episodes, every state labelled with the expert's action) or "
        "'self' (self-labeling: the best of --rollouts episodes of the policy, the greedy one and sampled ones, and "
        "the expert's, on the model without noise, its decisions cloned) or 'search' (expert iteration: episodes "
        "of the search over the policy itself, without noise, each state labelled with the search's action)",
        choices=lambda: IMITATION_STATES,
    )
    imitation_labels: int = setting(
        0,
        "with --imitation-states learner: the expert labels this many of each episode's states, drawn at random "
        "(a costly expert's budget); 0: every state",
        0,
        MAX_TASKS,
    )
    imitation_temperature: float = setting(
        0.0,
        "with --imitation-states learner and a search expert: soft labels, every candidate weighted by "
        "softmax(-regret / T), regret its cost over the best one's minus 1; 0: the expert's choice alone",
        0.0,
        1.0,
    )
    self_label_teacher: int = setting(
        1,
        "with --imitation-states self: 1 makes --imitation-expert's episode a candidate too, 0 leaves the policy's "
        "own alone",
        0,
        1,
    )
    search_width: int = setting(
        1, "with --imitation-states search: the search's candidates per decision, each continued greedily", 1, 64
    )
    search_samples: int = setting(
        16, "with --imitation-states search: the search's episodes sampled from the policy per decision", 0, 1024
    )
    update_epochs: int = setting(
        1,
        "gradient steps per iteration's experience: 1 is REINFORCE (the paper), more is PPO's clipped surrogate",
        1,
        100,
    )
    clip_ratio: float = setting(0.2, "PPO's clipping range (with --update-epochs above 1)", 0.0, 10.0, positive=True)
    instances_per_iteration: int = setting(
        1,
        "training instances per iteration: their rollouts are collected at once on the backend's workers (the "
        "weights sent once), then one update reads them all; 1 is the shipped algorithm",
        1,
        256,
    )
    seed: int = setting(0, "seeds the initial weights, the instance stream, the noise and the sampling", 0, MAX_SEED)
    init_from: str = setting(
        "",
        "start from this checkpoint's best weights (the same network) instead of random ones: a curriculum across "
        "scales; empty: random",
        metavar="CHECKPOINT",
    )
    policy: PolicyConfig = field(default_factory=PolicyConfig, metadata={"help": "the network"})
    model: ExecutionModel = field(default_factory=ExecutionModel, metadata={"help": "the execution model trained on"})

    def __post_init__(self) -> None:
        for f in fields(self):
            _check_setting(f, getattr(self, f.name))
        if not isinstance(self.policy, PolicyConfig):
            raise ConfigError("policy", f"expected a PolicyConfig, got {type(self.policy).__name__}")
        if isinstance(self.model, dict):  # as read from a checkpoint or written by hand
            try:
                self.model = model_from_dict(self.model)
            except (TypeError, ValueError, KeyError) as exc:
                raise ConfigError("model", f"not a valid execution model ({exc})") from None
        if not isinstance(self.model, ExecutionModel):
            raise ConfigError("model", f"expected an ExecutionModel, got {type(self.model).__name__}")
        try:
            check_scale(self.robots, self.groups)
        except ValueError as exc:
            raise ConfigError("robots", str(exc)) from None

    def to_dict(self) -> dict:
        """Plain data: what a checkpoint and its ``.config.json`` hold."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["policy"] = asdict(self.policy)
        out["model"] = model_to_dict(self.model)
        return out

    @classmethod
    def from_dict(cls, data: dict) -> TrainConfig:
        """The config of a ``to_dict`` mapping; unknown or missing keys are a :class:`ConfigError`."""
        if not isinstance(data, dict):
            raise ConfigError("config", f"expected a mapping, got {type(data).__name__}")
        data = dict(data)
        for where, keys, known in (("config", data, TrainConfig), ("policy", data.get("policy"), PolicyConfig)):
            if not isinstance(keys, dict):
                raise ConfigError(where, f"expected a mapping, got {type(keys).__name__}")
            names = {f.name for f in fields(known)}
            unknown = sorted(set(keys) - names)
            missing = sorted(names - set(keys))
            if unknown or missing:
                words = [f"unknown key(s) {unknown}"] * bool(unknown) + [f"missing key(s) {missing}"] * bool(missing)
                raise ConfigError(where, ", ".join(words))
        try:
            data["policy"] = PolicyConfig(**data["policy"])
        except ValueError as exc:
            raise ConfigError("policy", str(exc)) from None
        return cls(**data)


def settings() -> list:
    """The scalar settings (every field but ``policy`` and ``model``), with their metadata: what the CLI offers."""
    return [f for f in fields(TrainConfig) if "low" in f.metadata]


def with_defaults(data: dict, required: Mapping[str, Collection[str]] | None = None) -> dict:
    """``data`` (a :meth:`TrainConfig.to_dict` mapping) with each setting it leaves out at its default, in the
    config and in its ``policy``, except those named in ``required`` (``{"config": ..., "policy": ...}``), which
    stay missing for :meth:`TrainConfig.from_dict` to refuse: the one path by which a partial config (a
    ``--config`` file, a checkpoint or config file written before a setting existed) is completed."""
    required = required or {}
    defaults = TrainConfig().to_dict()
    out = dict(data)
    policy = out.get("policy", {})
    if not isinstance(policy, dict):
        return out  # from_dict names the problem
    out["policy"] = dict(policy)
    for keys, known, section in ((out, defaults, "config"), (out["policy"], defaults["policy"], "policy")):
        for name, value in known.items():
            if name not in keys and name not in required.get(section, ()):
                keys[name] = value
    return out


def default_of(f) -> Any:
    return f.default if f.default is not MISSING else f.default_factory()


def _check_setting(f, value: Any) -> None:
    meta = f.metadata
    if "low" not in meta:
        return
    kind = type(default_of(f))
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int) and not hasattr(value, "__index__"):
            raise ConfigError(f.name, f"expected an integer, got {value!r}")
    elif kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f.name, f"expected a finite number, got {value!r}")
    elif not isinstance(value, kind):
        raise ConfigError(f.name, f"expected a {kind.__name__}, got {value!r}")
    low, high = meta["low"], meta["high"]
    if low is not None and (value < low or (meta.get("positive") and value == low)):
        raise ConfigError(f.name, f"must be {'positive' if meta.get('positive') else f'at least {low}'}, got {value}")
    if high is not None and value > high:
        raise ConfigError(f.name, f"must be at most {high:g}, got {value:g}")
    choices = meta.get("choices")
    if choices is not None and value not in choices():
        raise ConfigError(f.name, f"unknown choice {value!r} (choices: {', '.join(choices())})")
