"""REINFORCE training of the scheduling policy (paper Section IV-E), readable top to bottom.

Each iteration draws a fresh instance from a seeded stream, runs ``rollouts``
episodes of it in lockstep (one batched forward per step, no gradients), and
updates the policy with REINFORCE:

* **Return**: the undiscounted reward-to-go of eq. 1 (minus the group-time integral
  still ahead). Every episode of an instance makes exactly one decision per task,
  so the rollouts align step by step.
* **Baseline**: the mean reward-to-go of the ``rollouts`` episodes at the same
  step. All rollouts of an iteration share one noise seed (common random numbers),
  so the advantage measures the policy's choices, not the noise. Advantages are
  divided by their standard deviation over the iteration.
* **Entropy bonus**: each head's entropy over log(number of its choices), weighted
  by a coefficient that decays linearly from ``entropy_start`` to ``entropy_end``.
* **Update**: Adam at the paper's learning rate 1e-3, gradient norm clipped; the
  loss re-scores every stored state of the iteration in one batched pass.
* **Warm start** (an addition to the paper, off by default): the first
  ``imitation_iterations`` iterations clone a heuristic's decisions by maximum
  likelihood, written as the paper's ``(task, p)`` actions; REINFORCE and its
  entropy schedule start after them.

Every random draw derives from ``seed`` and the iteration number (instance, noise,
sampling), so ``--resume`` continues exactly as an uninterrupted run would. The
greedy policy is validated every ``validate_every`` iterations on a fixed
validation set (disjoint from the test sets); the best weights are kept.
"""

from __future__ import annotations

import csv
import io
import json
import math
import pickle
import time
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from mrta import generate
from mrta.evaluate import evaluate
from mrta.execution import ExecutionModel, model_from_dict, model_to_dict
from mrta.files import atomic_write_bytes, atomic_write_text
from mrta.generate import check_scale, instance_set
from mrta.instance import MAX_ROBOTS, MAX_TASKS, Instance
from mrta.nn.encode import collate, state_fields
from mrta.nn.policy import PolicyConfig, PolicyScheduler, SchedulingPolicy, UnstartedEmbeddings
from mrta.nominal import NominalTables
from mrta.seeding import MAX_SEED, derive_seed
from mrta.sim import MRTAEnv, SetParallelism

CHECKPOINT_FORMAT = "mrta-checkpoint"
CHECKPOINT_VERSION = 3  # 2: the policy config has message_norm; 3: free_robot_input, decision_features, PPO
READABLE_VERSIONS = (2, 3)
VERSION_2_DEFAULTS = {
    "policy": {"free_robot_input": False, "decision_features": False, "rule_advice": False},
    "config": {"update_epochs": 1, "clip_ratio": 0.2, "init_from": ""},
}
"""What a version-2 checkpoint's config means in the fields added since: the network and update it was made with."""
LATER_DEFAULTS = {"policy": {"rule_advice": False}, "config": {"init_from": ""}}
"""Fields added to version 3 after its first files were written, with the value those files were made with."""
CHECKPOINT_KEYS = (
    "format",
    "version",
    "config",
    "iteration",
    "policy",
    "optimizer",
    "torch_rng",
    "best_validation",
    "best_policy",
    "log",
)
"""Every key a checkpoint holds; a file missing one is refused."""


class ConfigError(ValueError):
    """A training setting is invalid; ``field`` names it (the CLI turns it into its option)."""

    def __init__(self, field: str, problem: str):
        super().__init__(f"{field}: {problem}")
        self.field = field
        self.problem = problem


class CheckpointError(ValueError):
    """A checkpoint file cannot be used; the message names the file and the problem."""


INTEGER_RANGES = {
    "robots": (1, MAX_ROBOTS),
    "groups": (1, MAX_TASKS),
    "iterations": (1, 10**7),
    "rollouts": (2, 1024),  # the baseline is the mean of the others: one rollout has no advantage
    "entropy_decay_iterations": (0, 10**7),
    "validate_every": (1, 10**7),
    "validation_instances": (1, 10_000),
    "imitation_iterations": (0, 10**7),
    "update_epochs": (1, 100),
    "seed": (0, MAX_SEED),
}
"""The accepted range of each integer setting of :class:`TrainConfig`."""
NUMBER_RANGES = {
    "learning_rate": (0.0, 1.0),  # Adam's steps are about the learning rate: above 1 the weights blow up
    "max_grad_norm": (0.0, 1e6),
    "clip_ratio": (0.0, 10.0),
    "entropy_start": (0.0, 10.0),
    "entropy_end": (0.0, 10.0),
}
"""The accepted range of each real setting (the lower end excluded for the :data:`POSITIVE` ones)."""
POSITIVE = {"learning_rate", "max_grad_norm", "clip_ratio"}


@dataclass
class TrainConfig:
    """Everything a training run depends on; stored in its checkpoint."""

    robots: int = 5
    """Robots per training instance."""
    groups: int = 5
    """Task groups per training instance."""
    iterations: int = 1000
    """Policy updates (the paper: 12000 per scale)."""
    rollouts: int = 8
    """Episodes of the same instance per iteration; their mean is the baseline."""
    learning_rate: float = 1e-3
    """Adam's learning rate (the paper's value)."""
    entropy_start: float = 0.05
    """Weight of the normalized entropy bonus at the first iteration."""
    entropy_end: float = 0.001
    """Weight of the entropy bonus after ``entropy_decay_iterations``."""
    entropy_decay_iterations: int = 500
    """Iterations over which the entropy weight decays linearly."""
    max_grad_norm: float = 1.0
    """Gradient-norm clipping threshold."""
    validate_every: int = 25
    """Iterations between greedy validations (and best-checkpoint updates)."""
    validation_instances: int = 10
    """Size of the fixed validation set."""
    imitation_iterations: int = 0
    """Warm start: the first iterations clone ``imitation_expert`` (cross-entropy on its (task, p))
    instead of REINFORCE. 0 gives the paper's pure REINFORCE."""
    imitation_expert: str = "mininterfere"
    """The heuristic cloned during the warm start."""
    update_epochs: int = 1
    """Gradient steps on each iteration's experience (demonstrations too). 1: REINFORCE (the paper). More: PPO's clipped
    surrogate (Schulman et al. 2017), which reuses the CPU-expensive rollouts for several steps."""
    clip_ratio: float = 0.2
    """PPO's clipping range of the probability ratio (used when ``update_epochs > 1``)."""
    seed: int = 0
    """Seeds the initial weights, the instance stream, the noise and the sampling."""
    init_from: str = ""
    """A checkpoint whose best weights start this run instead of random ones (a curriculum across scales: the
    networks do not depend on the instance's size); its network config must be this run's. Empty: random."""
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    """Network sizes."""
    model: dict = field(default_factory=lambda: model_to_dict(ExecutionModel()))
    """The execution model trained on (as written by ``model_to_dict``)."""

    def __post_init__(self) -> None:
        from mrta.schedulers import SCHEDULERS

        for name, (low, high) in INTEGER_RANGES.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise ConfigError(name, f"expected an integer, got {value!r}")
            if value < low:
                raise ConfigError(name, f"must be at least {low}, got {value}")
            if value > high:
                raise ConfigError(name, f"must be at most {high}, got {value}")
        for name, (low, high) in NUMBER_RANGES.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
                raise ConfigError(name, f"expected a finite number, got {value!r}")
            if value < low or (low == 0 and name in POSITIVE and value == 0):
                raise ConfigError(name, f"must be {'positive' if name in POSITIVE else 'non-negative'}, got {value}")
            if value > high:
                raise ConfigError(name, f"must be at most {high:g}, got {value:g}")
        try:
            check_scale(self.robots, self.groups)
        except ValueError as exc:
            raise ConfigError("robots", str(exc)) from None
        if self.imitation_expert not in SCHEDULERS:
            raise ConfigError("imitation_expert", f"unknown method {self.imitation_expert!r}")
        if not isinstance(self.init_from, str):
            raise ConfigError("init_from", f"expected a checkpoint path or '', got {self.init_from!r}")
        if not isinstance(self.policy, PolicyConfig):
            raise ConfigError("policy", f"expected a PolicyConfig, got {type(self.policy).__name__}")
        try:
            self.execution_model()
        except (TypeError, ValueError, KeyError) as exc:
            raise ConfigError("model", f"not a valid execution model ({exc})") from None

    def execution_model(self) -> ExecutionModel:
        return model_from_dict(self.model)

    def to_dict(self) -> dict:
        out = asdict(self)
        out["policy"] = asdict(self.policy)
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


PRESETS: dict[str, TrainConfig] = {
    f"{m}x{m}": TrainConfig(robots=m, groups=m, iterations=500, imitation_iterations=40, validate_every=20)
    for m in (5, 10, 15, 20)
}
"""The paper policy's checkpoints in ``results/checkpoints`` (``mrta train --preset 20x20``, ``make train``)."""
EXTENDED = TrainConfig(
    iterations=250,
    imitation_iterations=40,
    imitation_expert="srpt",
    rollouts=16,
    update_epochs=4,
    entropy_start=0.05,
    entropy_end=0.005,
    entropy_decay_iterations=300,
    validate_every=10,
    policy=PolicyConfig(decision_features=True, rule_advice=True),
)
PRESETS["extended-10x10"] = replace(EXTENDED, robots=10, groups=10)
PRESETS.update(
    {
        f"extended-{m}x{m}": replace(
            EXTENDED,
            robots=m,
            groups=m,
            iterations=80,
            imitation_iterations=0,
            entropy_decay_iterations=80,
            init_from="results/checkpoints/extended/10x10.pt",
        )
        for m in (5, 15, 20)
    }
)
"""The extended policy's checkpoints in ``results/checkpoints/extended`` (our addition): decision features with
srpt's advice, a warm start by cloning ``srpt``, then PPO with a larger entropy bonus and 16 rollouts, at 10x10;
5x5, 15x15 and 20x20 continue from the 10x10 policy instead of cloning again (at 5x5, the run cloning there only
tied srpt on the validation set; the continued one beats it there)."""


def _ablation_presets(m: int) -> dict[str, TrainConfig]:
    """One change at a time from the paper policy's preset towards the extended one, at ``m x m``."""
    paper_run = PRESETS[f"{m}x{m}"]
    features = PolicyConfig(decision_features=True)
    advice = PolicyConfig(decision_features=True, rule_advice=True)
    return {
        "features": replace(paper_run, policy=features),
        "features-srpt": replace(paper_run, policy=features, imitation_expert="srpt"),
        "advice-srpt": replace(paper_run, policy=advice, imitation_expert="srpt"),
        # The extended recipe's warm start alone, at this scale (the 20x20 extended run itself starts from 10x10).
        "advice-srpt-imitation-only": replace(EXTENDED, robots=m, groups=m, iterations=EXTENDED.imitation_iterations),
    }


PRESETS.update({f"ablation-{k}-{m}x{m}": c for m in (10, 20) for k, c in _ablation_presets(m).items()})
"""The ablation's runs (notebook 07, ``results/checkpoints/ablation/KEY/SCALE.pt``)."""


@dataclass
class Rollouts:
    """One iteration's experience: states, the choices made in them, and advantages."""

    states: list[dict]
    """Each decision's :func:`~mrta.nn.encode.state_fields` (what ``collate`` batches)."""
    task_choice: torch.Tensor
    limit_choice: torch.Tensor
    advantage: torch.Tensor
    episode_return: np.ndarray
    average_completion: np.ndarray
    old_log_prob: torch.Tensor | None = None
    """Log-probability of each choice under the policy that made it (``None`` for an expert's)."""


LOG_FIELDS = [
    "iteration",
    "train/phase",
    "train/mean_return",
    "train/average_completion",
    "train/entropy",
    "train/entropy_weight",
    "train/grad_norm",
    "train/loss",
    "validation/average_completion",
    "time/seconds",
    "time/env_steps_per_second",
]


def training_instance(config: TrainConfig, iteration: int) -> Instance:
    return generate.training_instance(config.robots, config.groups, iteration, config.seed)


def nominal_tables(policy: SchedulingPolicy, instance: Instance, model: ExecutionModel) -> NominalTables | None:
    """The tables the policy's encoding needs (``None`` for a policy without decision features)."""
    return NominalTables.of(instance, model) if policy.config.decision_features else None


def collect_rollouts(
    policy: SchedulingPolicy,
    instance: Instance,
    model: ExecutionModel,
    count: int,
    noise_seed: int,
    generator: torch.Generator,
) -> Rollouts:
    """Run ``count`` sampled episodes of ``instance`` in lockstep, one batched forward per step."""
    tables = nominal_tables(policy, instance, model)
    envs = [MRTAEnv(instance, model, record_schedule=False) for _ in range(count)]
    obs = [env.reset(seed=noise_seed)[0] for env in envs]
    states: list[list[dict]] = [[] for _ in envs]
    tasks: list[list[int]] = [[] for _ in envs]
    limits: list[list[int]] = [[] for _ in envs]
    rewards: list[list[float]] = [[] for _ in envs]
    log_probs: list[list[float]] = [[] for _ in envs]
    active = list(range(count))
    with torch.no_grad():
        unstarted = UnstartedEmbeddings(policy, instance)  # the weights stay fixed during the rollouts
    while active:
        encoded = [state_fields(obs[i], tables) for i in active]
        batch = collate(encoded)
        with torch.no_grad():
            decision = policy.decide(unstarted.view(batch), generator=generator)
        dense = (decision.task_node - batch.ptr[:-1]).tolist()
        chosen_log_prob = decision.log_prob.tolist()
        for slot, i in enumerate(active):
            node, limit = int(decision.task_node[slot]), int(decision.limit[slot])
            obs[i], reward, _, _, _ = envs[i].step(SetParallelism(int(batch.task_id[node]), limit))
            states[i].append(encoded[slot])
            tasks[i].append(dense[slot])
            limits[i].append(limit)
            rewards[i].append(reward)
            log_probs[i].append(chosen_log_prob[slot])
        active = [i for i in active if not envs[i].done]

    to_go = [np.cumsum(r[::-1])[::-1] for r in rewards]
    steps = len(to_go[0])
    if any(len(g) != steps for g in to_go):
        raise RuntimeError("rollouts of one instance must make the same number of decisions")
    returns = np.stack(to_go)  # (count, steps)
    advantage = returns - returns.mean(axis=0, keepdims=True)
    advantage = advantage / (advantage.std() + 1e-8)
    return Rollouts(
        states=[s for per_env in states for s in per_env],
        task_choice=torch.tensor([t for per_env in tasks for t in per_env]),
        limit_choice=torch.tensor([p for per_env in limits for p in per_env]),
        advantage=torch.from_numpy(advantage.reshape(-1).astype(np.float32)),
        episode_return=returns[:, 0],
        average_completion=np.array([env.result().average_completion for env in envs]),
        old_log_prob=torch.tensor([lp for per_env in log_probs for lp in per_env]),
    )


def expert_demonstrations(
    expert_name: str,
    instance: Instance,
    model: ExecutionModel,
    count: int,
    noise_seed: int,
    tables: NominalTables | None = None,
) -> Rollouts:
    """``count`` episodes of a heuristic, its ``Assign(task, k)`` written as the paper's ``(task, p = busy + k)``."""
    from mrta.schedulers import make_scheduler

    states, tasks, limits, completion = [], [], [], []
    for episode in range(count):
        expert = make_scheduler(expert_name)
        expert.reset(instance, (noise_seed, episode))
        env = MRTAEnv(instance, model, record_schedule=False)
        obs, _ = env.reset(seed=(noise_seed, episode))
        done = False
        while not done:
            action = expert.act(obs)
            state = state_fields(obs, tables)
            states.append(state)
            tasks.append(int(np.searchsorted(state["task_id"].numpy(), action.task)))
            limits.append(int(obs.group_busy[instance.task_group[action.task]]) + action.robots)
            obs, _, done, _, _ = env.step(action)
        completion.append(env.result().average_completion)
    return Rollouts(
        states=states,
        task_choice=torch.tensor(tasks),
        limit_choice=torch.tensor(limits),
        advantage=torch.ones(len(states)),
        episode_return=-np.array(completion) * instance.num_groups,
        average_completion=np.array(completion),
    )


def update_loss(
    policy: SchedulingPolicy,
    config: TrainConfig,
    iteration: int,
    batch,
    rollouts: Rollouts,
    imitating: bool,
    instance: Instance,
) -> tuple[torch.Tensor, torch.Tensor, float]:
    """The loss of one gradient step on an iteration's experience, its mean normalized entropy and weight.

    Every state is of ``instance``, so the network reads them through its :class:`UnstartedEmbeddings`, computed
    here with gradients: the same function as the full pass over every state's graph (tested equal), with the
    unstarted tasks' embeddings computed once instead of once per state.

    Imitation: the negative log-likelihood of the expert's actions. Otherwise the policy-gradient loss with
    the per-step mean baseline and the entropy bonus: REINFORCE's ``-A log pi`` with one update epoch, PPO's
    clipped surrogate ``-min(r A, clip(r, 1 - eps, 1 + eps) A)`` with more (``r = pi / pi_old``; on the first
    epoch ``r = 1`` and both have the same gradient)."""
    view = UnstartedEmbeddings(policy, instance).view(batch)
    decision = policy.decide(view, task_choice=rollouts.task_choice, limit_choice=rollouts.limit_choice)
    entropy = decision.normalized_entropy().mean()
    if imitating:
        return -decision.log_prob.mean(), entropy, 0.0
    weight = entropy_weight(config, iteration - config.imitation_iterations)
    advantage = rollouts.advantage
    if config.update_epochs == 1:
        surrogate = advantage * decision.log_prob
    else:
        ratio = torch.exp(decision.log_prob - rollouts.old_log_prob)
        clipped = ratio.clamp(1.0 - config.clip_ratio, 1.0 + config.clip_ratio)
        surrogate = torch.minimum(ratio * advantage, clipped * advantage)
    return -surrogate.mean() - weight * entropy, entropy, weight


def entropy_weight(config: TrainConfig, iteration: int) -> float:
    frac = min(1.0, iteration / max(1, config.entropy_decay_iterations))
    return config.entropy_start + frac * (config.entropy_end - config.entropy_start)


def validate(policy: SchedulingPolicy, config: TrainConfig, instances: list[Instance]) -> float:
    """Mean average completion time of the greedy policy on the validation set (noise seed 0)."""
    rows = evaluate({"policy": lambda: PolicyScheduler(policy)}, instances, config.execution_model(), workers=1)
    return float(np.mean([r.average_completion for r in rows]))


@dataclass
class TrainingState:
    """Everything needed to continue a run exactly."""

    config: TrainConfig
    policy: SchedulingPolicy
    optimizer: torch.optim.Optimizer
    iteration: int = 0
    best_validation: float = float("inf")
    best_policy: dict = field(default_factory=dict)
    log: list[dict] = field(default_factory=list)

    @classmethod
    def fresh(cls, config: TrainConfig) -> TrainingState:
        torch.manual_seed(config.seed)  # the one global draw: the initial weights
        policy = SchedulingPolicy(config.policy)
        if config.init_from:
            start, start_config = load_policy(config.init_from)
            if start_config.policy != config.policy:
                differences = ", ".join(
                    f"{f.name} {getattr(start_config.policy, f.name)} (this run: {getattr(config.policy, f.name)})"
                    for f in fields(PolicyConfig)
                    if getattr(start_config.policy, f.name) != getattr(config.policy, f.name)
                )
                problem = f"{config.init_from}: its network differs from this run's: {differences}"
                raise ConfigError("init_from", problem)
            policy.load_state_dict(start.state_dict())
        optimizer = torch.optim.Adam(policy.parameters(), lr=config.learning_rate)
        return cls(config, policy, optimizer, best_policy=_copy_state(policy))

    def save(self, path: str | Path) -> None:
        buffer = io.BytesIO()
        torch.save(
            {
                "format": CHECKPOINT_FORMAT,
                "version": CHECKPOINT_VERSION,
                "config": self.config.to_dict(),
                "iteration": self.iteration,
                "policy": self.policy.state_dict(),
                "optimizer": self.optimizer.state_dict(),
                "torch_rng": torch.get_rng_state(),
                "best_validation": self.best_validation,
                "best_policy": self.best_policy,
                "log": self.log,
            },
            buffer,
        )
        atomic_write_bytes(path, buffer.getvalue())

    @classmethod
    def load(cls, path: str | Path) -> TrainingState:
        data, config = read_checkpoint(path)
        policy = _policy_from(config, data["policy"], path)
        optimizer = torch.optim.Adam(policy.parameters(), lr=config.learning_rate)
        try:
            optimizer.load_state_dict(data["optimizer"])
            torch.set_rng_state(data["torch_rng"])
        except (TypeError, ValueError, KeyError, RuntimeError) as exc:
            raise CheckpointError(f"{path}: optimizer or random state does not fit ({_first_line(exc)})") from None
        return cls(
            config, policy, optimizer, data["iteration"], data["best_validation"], data["best_policy"], data["log"]
        )


def _copy_state(policy: SchedulingPolicy) -> dict:
    return {k: v.detach().clone() for k, v in policy.state_dict().items()}


def _first_line(exc: BaseException, limit: int = 200) -> str:
    text = " ".join(str(exc).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def read_checkpoint(path: str | Path) -> tuple[dict, TrainConfig]:
    """A checkpoint's contents and config, checked. It is read with ``weights_only=True``: only tensors and
    plain containers are unpickled, so a hostile file cannot run code; anything else is refused."""
    path = Path(path)
    if path.is_dir():
        raise CheckpointError(f"{path}: is a directory, not a checkpoint")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except OSError as exc:
        raise CheckpointError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except pickle.UnpicklingError as exc:
        if "GLOBAL" in str(exc):  # the weights-only unpickler met a reference to a Python callable or class
            raise CheckpointError(
                f"{path}: refused: it holds Python objects other than tensors and plain data (loading them could "
                "run code)"
            ) from None
        raise CheckpointError(f"{path}: not a PyTorch checkpoint (unreadable pickle)") from None
    except Exception as exc:  # torch.load raises many kinds (KeyError, RuntimeError, ...) on a file not its own
        raise CheckpointError(f"{path}: not a PyTorch checkpoint ({type(exc).__name__}: {_first_line(exc)})") from None
    if not isinstance(data, dict) or data.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{path}: not an mrta checkpoint")
    if data.get("version") not in READABLE_VERSIONS:
        raise CheckpointError(
            f"{path}: unsupported checkpoint version {data.get('version')!r} (this library reads "
            f"{', '.join(map(str, READABLE_VERSIONS))})"
        )
    missing = [k for k in CHECKPOINT_KEYS if k not in data]
    if missing:
        raise CheckpointError(f"{path}: incomplete checkpoint, missing {', '.join(missing)}")
    if isinstance(data["config"], dict) and isinstance(data["config"].get("policy"), dict):
        defaults = VERSION_2_DEFAULTS if data["version"] == 2 else LATER_DEFAULTS
        data["config"] = {**defaults["config"], **data["config"]}
        data["config"]["policy"] = {**defaults["policy"], **data["config"]["policy"]}
    try:
        config = TrainConfig.from_dict(data["config"])
    except (ConfigError, TypeError) as exc:
        raise CheckpointError(f"{path}: invalid config ({_first_line(exc)})") from None
    for key in ("policy", "best_policy"):
        weights = data[key]
        if not isinstance(weights, dict) or not all(isinstance(v, torch.Tensor) for v in weights.values()):
            raise CheckpointError(f"{path}: {key} is not a mapping of tensors")
        bad = [name for name, v in weights.items() if v.is_floating_point() and not torch.isfinite(v).all()]
        if bad:
            raise CheckpointError(f"{path}: {key} has non-finite weights (in {', '.join(bad[:3])})")
    if isinstance(data["iteration"], bool) or not isinstance(data["iteration"], int) or data["iteration"] < 0:
        raise CheckpointError(f"{path}: iteration {data['iteration']!r} is not a count")
    best = data["best_validation"]
    if isinstance(best, bool) or not isinstance(best, (int, float)) or math.isnan(best) or best < 0:
        raise CheckpointError(f"{path}: best_validation {_first_line(repr(best), 60)} is not a completion time")
    _check_log(data["log"], data["iteration"], path)
    _check_optimizer(data["optimizer"], path)
    if not isinstance(data["torch_rng"], torch.Tensor) or data["torch_rng"].dtype != torch.uint8:
        raise CheckpointError(f"{path}: torch_rng is not a random-number generator state")
    return data, config


def _check_log(log: object, iteration: int, path: str | Path) -> None:
    """The training log: a list of rows, one per completed iteration, with no column outside :data:`LOG_FIELDS`."""
    if not isinstance(log, list) or not all(isinstance(row, dict) for row in log):
        raise CheckpointError(f"{path}: its log is not a list of rows")
    if len(log) != iteration:
        raise CheckpointError(f"{path}: its log has {len(log)} rows for {iteration} completed iterations")
    unknown = sorted({key for row in log for key in row} - set(LOG_FIELDS))
    if unknown:
        raise CheckpointError(f"{path}: its log has unknown column(s) {unknown}")


def _check_optimizer(state: object, path: str | Path) -> None:
    """Adam's state: the shape ``torch.optim`` writes, every moment finite (a NaN one would poison the next step)."""
    if not isinstance(state, dict) or not isinstance(state.get("state"), dict) or "param_groups" not in state:
        raise CheckpointError(f"{path}: optimizer is not an optimizer state")
    for moments in state["state"].values():
        if not isinstance(moments, dict):
            raise CheckpointError(f"{path}: optimizer is not an optimizer state")
        for name, value in moments.items():
            if isinstance(value, torch.Tensor) and value.is_floating_point() and not torch.isfinite(value).all():
                raise CheckpointError(f"{path}: optimizer state has non-finite values (in {name})")


def _policy_from(config: TrainConfig, weights: dict, path: str | Path) -> SchedulingPolicy:
    policy = SchedulingPolicy(config.policy)
    try:
        policy.load_state_dict(weights)
    except RuntimeError as exc:
        raise CheckpointError(f"{path}: weights do not fit the network of its config ({_first_line(exc)})") from None
    return policy


def load_policy(path: str | Path) -> tuple[SchedulingPolicy, TrainConfig]:
    """The best validated policy of a checkpoint, ready to schedule, and the config it was trained with."""
    data, config = read_checkpoint(path)
    return _policy_from(config, data["best_policy"], path).eval(), config


def log_path(checkpoint: str | Path) -> Path:
    return Path(checkpoint).with_suffix(".csv")


def config_path(checkpoint: str | Path) -> Path:
    return Path(checkpoint).with_suffix(".config.json")


def _write_log(rows: list[dict], path: Path) -> None:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=LOG_FIELDS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(path, out.getvalue())


class RunLocked(FileExistsError):
    """Another process is training into the same checkpoint."""


class TrainingDiverged(ValueError):
    """An update made the weights non-finite; the checkpoint keeps the iterations before it."""


def outputs(checkpoint: str | Path) -> list[Path]:
    """The files a run writes: its checkpoint, its log and its config."""
    return [Path(checkpoint), log_path(checkpoint), config_path(checkpoint)]


def check_outputs(out: str | Path, resume: bool = False, overwrite: bool = False) -> None:
    """Refuse (``FileExistsError``, ``ValueError``) an ``out`` whose run would replace a file unasked: a checkpoint
    name must end in ``.pt`` (its log and config go beside it under other names); a new run never replaces an
    existing checkpoint, log or config unless ``overwrite``; ``resume`` continues the checkpoint and its files."""
    out = Path(out)
    if out.suffix != ".pt":
        raise ValueError(f"{out}: a checkpoint's name ends in .pt (its log {out.stem}.csv and config go beside it)")
    if out.is_dir():
        raise IsADirectoryError(f"{out}: is a directory, not a checkpoint file")
    if resume and out.exists() or overwrite:
        return
    existing = existing_outputs(out)
    if existing:
        names = ", ".join(str(p) for p in existing)
        verb = "exists" if len(existing) == 1 else "exist"
        raise FileExistsError(f"{names}: {verb} already; resume the run, or overwrite it explicitly")


def existing_outputs(out: str | Path) -> list[Path]:
    """Those of the run's files (:func:`outputs`) that exist already."""
    return [p for p in outputs(out) if p.exists() or p.is_symlink()]


def train(
    config: TrainConfig,
    out: str | Path,
    resume: bool = False,
    progress: bool = True,
    stop_after: int | None = None,
    overwrite: bool = False,
) -> TrainingState:
    """Train (or, with ``resume``, continue training) and checkpoint to ``out`` after every iteration.

    An existing ``out`` is continued with ``resume``, replaced with ``overwrite``, and otherwise refused,
    before anything is written (:func:`check_outputs`); while the run lasts it holds a lock beside ``out``
    (``.NAME.pt.lock``), so a second run into the same file is refused (:class:`RunLocked`) instead of
    racing it. The log and config are written with the first checkpoint, so a run stopped before its first
    iteration leaves nothing. ``stop_after`` ends this call after that many iterations (the run stays
    resumable). Deterministic kernels are used throughout: several CPU accumulation kernels of the backward
    pass otherwise sum in a thread-dependent order, and resumed runs would drift by rounding."""
    from filelock import FileLock, Timeout

    out = Path(out)
    check_outputs(out, resume, overwrite)
    lock = FileLock(out.parent / f".{out.name}.lock", timeout=0)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        lock.acquire()
    except Timeout:
        raise RunLocked(
            f"{out}: another training run is writing it now; wait for it, or train to another file"
        ) from None
    previous = torch.are_deterministic_algorithms_enabled()
    torch.use_deterministic_algorithms(True)
    try:
        return _train(config, out, resume, progress, stop_after)
    finally:
        torch.use_deterministic_algorithms(previous)
        lock.release()


def _train(config: TrainConfig, out: Path, resume: bool, progress: bool, stop_after: int | None) -> TrainingState:
    if resume and out.exists():
        state = TrainingState.load(out)
        state.config.iterations = max(config.iterations, state.iteration)  # a resumed run may be extended
    else:
        state = TrainingState.fresh(config)
    config = state.config
    model = config.execution_model()
    validation_set = instance_set("validation", config.robots, config.groups, config.validation_instances)
    start = state.iteration
    end = config.iterations if stop_after is None else min(config.iterations, state.iteration + stop_after)

    bar = tqdm(
        range(state.iteration, end),
        initial=state.iteration,
        total=config.iterations,
        disable=not progress,
        desc=f"train {config.robots}x{config.groups}",
    )
    for iteration in bar:
        started = time.perf_counter()
        generator = torch.Generator().manual_seed(derive_seed((config.seed, iteration, 1)))
        instance = training_instance(config, iteration)
        noise_seed = derive_seed((config.seed, iteration, 2))
        imitating = iteration < config.imitation_iterations
        if imitating:
            tables = nominal_tables(state.policy, instance, model)
            rollouts = expert_demonstrations(
                config.imitation_expert, instance, model, config.rollouts, noise_seed, tables
            )
        else:
            rollouts = collect_rollouts(state.policy, instance, model, config.rollouts, noise_seed, generator)
        batch = collate(rollouts.states)
        epochs = config.update_epochs  # imitation too: several steps per batch of demonstrations
        for _ in range(epochs):
            loss, entropy, weight = update_loss(state.policy, config, iteration, batch, rollouts, imitating, instance)
            state.optimizer.zero_grad()
            loss.backward()
            grad_norm = torch.nn.utils.clip_grad_norm_(state.policy.parameters(), config.max_grad_norm)
            if torch.isfinite(grad_norm):  # an overflowed gradient cannot be clipped: skip the step (logged as inf)
                state.optimizer.step()
        if not all(torch.isfinite(p).all() for p in state.policy.parameters()):
            raise TrainingDiverged(
                f"iteration {iteration + 1}: the update made the policy's weights non-finite (is the learning rate "
                f"too large?); {out} keeps the {iteration} iterations before it"
            )
        state.iteration = iteration + 1

        validation = ""
        if state.iteration % config.validate_every == 0 or state.iteration == config.iterations:
            score = validate(state.policy, config, validation_set)
            validation = score
            if score < state.best_validation:
                state.best_validation = score
                state.best_policy = _copy_state(state.policy)
        seconds = time.perf_counter() - started
        state.log.append(
            {
                "iteration": state.iteration,
                "train/phase": "imitation" if imitating else "ppo" if config.update_epochs > 1 else "reinforce",
                "train/mean_return": float(rollouts.episode_return.mean()),
                "train/average_completion": float(rollouts.average_completion.mean()),
                "train/entropy": float(entropy.detach()),
                "train/entropy_weight": weight,
                "train/grad_norm": float(grad_norm),
                "train/loss": float(loss.detach()),
                "validation/average_completion": validation,
                "time/seconds": seconds,
                "time/env_steps_per_second": len(rollouts.states) / seconds,
            }
        )
        state.save(out)
        _write_log(state.log, log_path(out))
        if iteration == start:  # with the first checkpoint of this call, so that an early stop leaves nothing
            atomic_write_text(config_path(out), json.dumps(config.to_dict(), indent=1) + "\n")
        bar.set_postfix(train=f"{rollouts.average_completion.mean():.0f}", best=f"{state.best_validation:.0f}")
    return state
