"""The env's reference client (ours): sb3-contrib's MaskablePPO, trained on ``mrta/MRTAFlat-v0`` by a library no
one here wrote, and scored by the project's harness on the same test sets and noise as every other method.

The optional extra ``sb3`` (``pip install 'mrta[sb3]'``; ``make install`` installs it). Training
(:func:`train`) writes three files, as ``mrta train`` does: ``NAME.pt``, the policy's weights only (a
``state_dict``, read back with ``torch.load(weights_only=True)``: SB3's own ``.zip`` unpickles code, so it is
never shipped), ``NAME.config.json`` (the :class:`ClientConfig`) and ``NAME.csv`` (one row per PPO rollout).
:func:`load_agent` rebuilds the model from the config and the weights, as a :class:`~mrta.gym.agent.GymAgent`.

Choices (the library's defaults otherwise): the flat action with its exact mask, normalised observations
(SB3's ``MultiInputPolicy`` does not normalise its inputs), no discount (``gamma = 1``: the undiscounted
return is the objective, minus the sum of group completion times) and the reward scaled by ``1e-4`` (so a
5x5 return is about -20).
"""

from __future__ import annotations

import io
import json
import os
import time
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from mrta.execution import ExecutionModel
from mrta.files import atomic_write_bytes, atomic_write_text
from mrta.gym.agent import GymAgent
from mrta.gym.env import MRTAGymEnv
from mrta.seeding import check_seed
from mrta.settings import setting
from mrta.stats import read_table, table_csv

LABEL = "maskable_ppo"
"""The method name of the client's rows in the episode tables."""


@dataclass(frozen=True)
class ClientConfig:
    """One MaskablePPO run: the env's scale, the budget and the few settings that differ from SB3's defaults."""

    robots: int = setting(5, "robots of the training instances")
    groups: int = setting(5, "task groups of the training instances")
    steps: int = setting(100_000, "environment steps (decisions) of training")
    seed: int = setting(0, "seeds SB3 (torch, numpy, the action space) and the env's first reset")
    n_steps: int = setting(2048, "steps per PPO rollout (SB3's default)")
    batch_size: int = setting(64, "minibatch size of the PPO update (SB3's default)")
    learning_rate: float = setting(3e-4, "Adam's learning rate (SB3's default)")
    gamma: float = setting(1.0, "discount (1: the undiscounted return is the objective)")
    reward_scale: float = setting(1e-4, "factor on the env's reward")

    def __post_init__(self) -> None:
        for name in ("robots", "groups", "steps", "n_steps", "batch_size"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        check_seed(self.seed, "seed")
        if not 0 < self.learning_rate < 1 or not 0 < self.gamma <= 1 or not 0 < self.reward_scale < np.inf:
            raise ValueError("learning_rate must lie in (0, 1), gamma in (0, 1], reward_scale be positive")

    @property
    def label(self) -> str:
        """The row label: the library, the method and the budget."""
        return f"MaskablePPO (SB3, {self.steps} steps)"


def make_env(config: ClientConfig, model: ExecutionModel | None = None) -> MRTAGymEnv:
    """The env the client trains on: generator instances at the config's scale, flat actions, normalised."""
    return MRTAGymEnv(
        robots=config.robots,
        groups=config.groups,
        model=model,
        seed=config.seed,
        reward_scale=config.reward_scale,
        actions="flat",
        observation="normalized",
    )


def _model(config: ClientConfig, env: MRTAGymEnv):
    try:
        from sb3_contrib import MaskablePPO
    except ImportError as exc:  # the extra is optional
        raise ImportError(
            "the reference client needs sb3-contrib: pip install 'mrta[sb3]' (make install does)"
        ) from exc
    return MaskablePPO(
        "MultiInputPolicy",
        env,
        n_steps=config.n_steps,
        batch_size=config.batch_size,
        learning_rate=config.learning_rate,
        gamma=config.gamma,
        seed=config.seed,
        device="cpu",
        verbose=0,
    )


def _paths(out: str | os.PathLike) -> tuple[Path, Path, Path]:
    out = Path(out)
    if out.suffix != ".pt":
        raise ValueError(f"{out}: the weights' file name must end in .pt")
    return out, out.with_suffix(".config.json"), out.with_suffix(".csv")


def train(config: ClientConfig, out: str | os.PathLike, replace: bool = False) -> list[dict]:
    """Train MaskablePPO for ``config.steps`` steps; write the weights, config and log; return the log."""
    from stable_baselines3.common.callbacks import BaseCallback

    weights, config_file, log_file = _paths(out)
    for path in (weights, config_file, log_file):
        if path.exists() and not replace:
            raise FileExistsError(f"{path} exists (pass replace=True to train again)")
    import torch

    torch.set_num_threads(1)  # one intra-op thread: the same weights on any machine (and fast on tiny inputs)
    env = make_env(config)
    model = _model(config, env)
    log: list[dict] = []
    start = time.perf_counter()

    class Rollouts(BaseCallback):
        """One log row per rollout: the episodes that ended in it."""

        def _on_rollout_start(self) -> None:
            self.completions: list[float] = []

        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                if "average_completion" in info:
                    self.completions.append(info["average_completion"])
            return True

        def _on_rollout_end(self) -> None:
            log.append(
                {
                    "steps": self.num_timesteps,
                    "episodes": len(self.completions),
                    "train/average_completion": float(np.mean(self.completions)) if self.completions else np.nan,
                    "time/seconds": time.perf_counter() - start,
                }
            )

    model.learn(config.steps, callback=Rollouts())
    buffer = io.BytesIO()
    torch.save(model.policy.state_dict(), buffer)
    atomic_write_bytes(weights, buffer.getvalue(), replace=replace)
    atomic_write_text(config_file, json.dumps(asdict(config), indent=2) + "\n", replace=replace)
    atomic_write_text(log_file, table_csv(log), replace=replace)
    return log


def read_config(path: str | os.PathLike) -> ClientConfig:
    """The config beside ``path`` (the weights), checked."""
    _, config_file, _ = _paths(path)
    try:
        data = json.loads(Path(config_file).read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"{config_file}: cannot read the client's config: {exc}") from None
    known = {f.name for f in fields(ClientConfig)}
    if not isinstance(data, dict) or set(data) - known:
        raise ValueError(f"{config_file}: not a ClientConfig (unknown keys {sorted(set(data) - known)})")
    return ClientConfig(**data)


def training_hours(path: str | os.PathLike) -> float:
    """The wall hours of the run, from the last row of its log."""
    _, _, log_file = _paths(path)
    return float(read_table(log_file)[-1]["time/seconds"]) / 3600


def load_agent(path: str | os.PathLike, model: ExecutionModel | None = None) -> GymAgent:
    """The trained client as a project scheduler (greedy), rebuilt from its config and weights."""
    import torch

    weights, _, _ = _paths(path)
    if not weights.is_file():
        raise FileNotFoundError(f"{weights}: no such checkpoint (train one with `make train-client`)")
    config = read_config(weights)
    env = make_env(config, model)
    sb3_model = _model(config, env)
    try:
        state = torch.load(weights, weights_only=True, map_location="cpu")
        sb3_model.policy.load_state_dict(state)
    except Exception as exc:  # noqa: BLE001 (any unreadable or mismatched file gets one line)
        raise ValueError(
            f"{weights}: not the weights of this config's MaskablePPO: {str(exc).splitlines()[0]}"
        ) from None
    return GymAgent(sb3_model.predict, env, name=LABEL)


@dataclass(frozen=True)
class AgentFactory:
    """A picklable factory of the trained client, for the harness's worker processes."""

    path: str

    def __call__(self) -> GymAgent:
        return load_agent(self.path)


def main(argv: list[str] | None = None) -> int:
    """``python -m mrta.gym.client --out F.pt [--steps N] ...``: train the reference client."""
    import argparse

    parser = argparse.ArgumentParser(
        prog="python -m mrta.gym.client",
        description="Train the env's reference client, sb3-contrib's MaskablePPO, on mrta/MRTAFlat-v0.",
    )
    defaults = ClientConfig()
    parser.add_argument("--out", required=True, help="the weights' file, NAME.pt (NAME.config.json, NAME.csv beside)")
    for f in fields(ClientConfig):
        parser.add_argument(
            f"--{f.name.replace('_', '-')}",
            type=type(getattr(defaults, f.name)),
            default=getattr(defaults, f.name),
            help=f"{f.metadata['help']} (default: %(default)s)",
        )
    parser.add_argument("--force", action="store_true", help="replace an existing run's files")
    args = parser.parse_args(argv)
    try:
        config = ClientConfig(**{f.name: getattr(args, f.name) for f in fields(ClientConfig)})
        log = train(config, args.out, replace=args.force)
    except (ValueError, FileExistsError, ImportError) as exc:
        parser.exit(2, f"{parser.prog}: {exc}\n")
    last = log[-1]
    print(
        f"wrote {args.out}: {last['steps']} steps in {last['time/seconds'] / 3600:.2f} h, "
        f"last rollout's average completion {last['train/average_completion']:.0f}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
