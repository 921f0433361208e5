"""The checkpoint file of a training run, its log and config beside it, and the one way to load a policy.

A checkpoint (``NAME.pt``) holds everything a run needs to continue exactly: its config, the
iteration, the weights, Adam's state, the random state, the best validated weights and the
log. It is written atomically after every iteration and read with
``torch.load(weights_only=True)``, so a hostile file cannot run code, and then checked in
full (:func:`read_checkpoint`). Beside it: ``NAME.csv``, the log (:data:`LOG_FIELDS`, one
row per iteration, read back by :func:`read_log`), and ``NAME.config.json``. The harness
loads policies through :class:`PolicySchedulerFactory`; it needs nothing of the trainer.
"""

from __future__ import annotations

import csv
import io
import math
import os
import pickle
from dataclasses import dataclass, field, fields
from pathlib import Path

import torch

from mrta.files import atomic_write_bytes, atomic_write_text
from mrta.nn.policy import PolicyConfig, SchedulingPolicy
from mrta.nn.scheduler import PolicyScheduler
from mrta.schedulers import Scheduler
from mrta.training.config import ConfigError, TrainConfig

CHECKPOINT_FORMAT = "mrta-checkpoint"
CHECKPOINT_VERSION = 3  # 2: the policy config has message_norm; 3: free_robot_input, decision_features, PPO
READABLE_VERSIONS = (2, 3)
VERSION_2_DEFAULTS = {
    "policy": {"free_robot_input": False, "decision_features": False, "rule_advice": False},
    "config": {"update_epochs": 1, "clip_ratio": 0.2, "init_from": ""},
}
"""What a version-2 checkpoint's config means in the fields added since: the network and update it was made with."""
VERSION_3_FIELDS = {
    "config": ("robots", "groups", "iterations", "rollouts", "learning_rate", "entropy_start", "entropy_end",
               "entropy_decay_iterations", "max_grad_norm", "validate_every", "validation_instances",
               "imitation_iterations", "imitation_expert", "update_epochs", "clip_ratio", "seed", "policy", "model"),
    "policy": ("embed_channels", "hidden_channels", "message_norm", "free_robot_input", "decision_features"),
}  # fmt: skip
"""The settings every version-3 file holds: one missing is damage. A setting added since is filled with its
default, which by the rule of :mod:`mrta.training.config` is what files written before it were made with; so
adding a setting is one edit, in the config."""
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


class CheckpointError(ValueError):
    """A checkpoint file cannot be used; the message names the file and the problem."""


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
        return cls(config, policy, optimizer, best_policy=copy_state(policy))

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


def copy_state(policy: SchedulingPolicy) -> dict:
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
        with path.open("rb") as handle:
            head = handle.read(4)
    except OSError as exc:
        raise CheckpointError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if head[:2] != b"PK" and head[:1] != b"\x80":  # torch.save writes a zip archive (old ones: a raw pickle)
        raise CheckpointError(f"{path}: not a PyTorch checkpoint (torch.save writes a zip archive; this is not one)")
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
        data["config"] = _with_later_settings(data["config"], data["version"])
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


def _with_later_settings(config: dict, version: int) -> dict:
    """``config`` with the settings added after its file was written: for version 2 the values its network and
    update had (:data:`VERSION_2_DEFAULTS`), and any setting newer than :data:`VERSION_3_FIELDS` at its default
    (:func:`~mrta.training.config.with_defaults`; a version-3 setting it lacks stays missing, an error)."""
    from mrta.training.config import with_defaults

    if version == 2:
        config = {**VERSION_2_DEFAULTS["config"], **config}
        config["policy"] = {**VERSION_2_DEFAULTS["policy"], **config["policy"]}
    return with_defaults(config, VERSION_3_FIELDS)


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


def write_log(rows: list[dict], path: Path) -> None:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=LOG_FIELDS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(path, out.getvalue())


class RunLocked(FileExistsError):
    """Another process is training into the same checkpoint."""


def outputs(checkpoint: str | Path) -> list[Path]:
    """The files a run writes: its checkpoint, its log and its config."""
    return [Path(checkpoint), log_path(checkpoint), config_path(checkpoint)]


class OutputsExist(FileExistsError):
    """A new run would replace files of an earlier one; ``existing`` lists them."""

    def __init__(self, existing: list[Path]):
        self.existing = existing
        self.names = ", ".join(str(p) for p in existing)
        self.verb = "exists" if len(existing) == 1 else "exist"
        super().__init__(f"{self.names}: {self.verb} already; resume the run, or overwrite it explicitly")


def check_outputs(out: str | Path, resume: bool = False, overwrite: bool = False) -> None:
    """Refuse (``FileExistsError``, ``ValueError``) an ``out`` whose run would replace a file unasked: a checkpoint
    name must end in ``.pt`` (its log and config go beside it under other names); a new run never replaces an
    existing checkpoint, log or config unless ``overwrite`` (:class:`OutputsExist`); ``resume`` continues the
    checkpoint and its files."""
    out = Path(out)
    if out.suffix != ".pt":
        raise ValueError(f"{out}: a checkpoint's name ends in .pt (its log {out.stem}.csv and config go beside it)")
    if out.is_dir():
        raise IsADirectoryError(f"{out}: is a directory, not a checkpoint file")
    if resume and out.exists() or overwrite:
        return
    existing = existing_outputs(out)
    if existing:
        raise OutputsExist(existing)


def existing_outputs(out: str | Path) -> list[Path]:
    """Those of the run's files (:func:`outputs`) that exist already."""
    return [p for p in outputs(out) if p.exists() or p.is_symlink()]


def read_log(checkpoint: str | os.PathLike):
    """The training log beside ``checkpoint`` (:func:`log_path`) as a ``pandas.DataFrame``, one row per
    iteration, the columns of :data:`LOG_FIELDS` (``validation/average_completion`` empty where none ran)."""
    import pandas as pd

    path = log_path(checkpoint)
    try:
        table = pd.read_csv(path)
    except (OSError, ValueError) as exc:
        raise CheckpointError(f"{path}: cannot read the training log ({_first_line(exc)})") from None
    unknown = sorted(set(table.columns) - set(LOG_FIELDS))
    if unknown:
        raise CheckpointError(f"{path}: unknown column(s) {unknown}")
    return table


class PolicySchedulerFactory:
    """A picklable factory of a checkpoint's best policy, greedy or sampled, or a search over it (``width`` or
    ``samples``: :class:`~mrta.nn.search.PolicySearch`): the one way to make a scheduler from a checkpoint file.
    The file is read and checked once, here (a bad file is an error before any episode); the weights travel with
    the factory to the processes that run it."""

    def __init__(self, path: str | os.PathLike, name: str | None = None, greedy: bool = True, threads: int = 1,
                 width: int = 0, samples: int = 0):  # fmt: skip
        self.path = os.fspath(path)
        self.name = name or os.path.basename(self.path)
        self.greedy = greedy
        self.threads = threads
        self.width, self.samples = width, samples
        data, self.config = read_checkpoint(self.path)
        self.weights = data["best_policy"]

    def __call__(self) -> Scheduler:
        torch.set_num_threads(self.threads)  # tiny graphs: more threads only contend (see mrta run --threads)
        policy = _policy_from(self.config, self.weights, self.path).eval()
        if self.width or self.samples:
            from mrta.nn.search import PolicySearch

            return PolicySearch(policy, width=max(1, self.width), samples=self.samples, name=self.name)
        return PolicyScheduler(policy, greedy=self.greedy, name=self.name)
