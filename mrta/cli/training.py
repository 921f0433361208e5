"""``mrta train``: one run into ``--out``.

Its options are generated from the field metadata of :class:`~mrta.training.config.TrainConfig`
and :class:`~mrta.nn.policy.PolicyConfig` (help, type, range), so a new setting is one edit,
in the config. An option left out takes the ``--config`` file's value (the ``NAME.config.json``
beside any checkpoint), the resumed checkpoint's, or else the config's default. The
replication's registered runs are trained by ``python -m mrta.replication train GROUP``.
"""

from __future__ import annotations

import argparse
import os
from dataclasses import fields, replace
from pathlib import Path

from mrta.cli.options import (
    UsageError,
    add_force,
    add_model_options,
    add_threads,
    integer,
    model_from_args,
    number,
    set_threads,
)
from mrta.files import OutputError, check_output

SHORT_NAMES = {"embed_channels": "embed", "hidden_channels": "hidden"}
"""PolicyConfig fields whose option has a shorter name."""


def _policy_fields():
    from mrta.nn.config import PolicyConfig

    return fields(PolicyConfig)


def option_of(name: str) -> str:
    """The option of a TrainConfig or PolicyConfig field (``embed_channels`` is ``--embed``; a network switch on by
    default is turned off by ``--no-NAME``)."""
    for f in _policy_fields():
        if f.name == name and f.default is True:
            return f"--no-{name.replace('_', '-')}"
    return "--" + SHORT_NAMES.get(name, name).replace("_", "-")


def add_train(sub) -> None:
    from mrta.training.config import default_of, settings

    p = sub.add_parser(
        "train",
        help="train the policy with REINFORCE or PPO (checkpoints every iteration)",
        description="Train one run into --out. Options left out take the --config file's value, the resumed "
        "checkpoint's, or else TrainConfig's default (shown). The shipped runs: python -m mrta.replication train.",
    )
    p.add_argument(
        "--config",
        metavar="FILE",
        help="a run's settings as JSON: the NAME.config.json beside any checkpoint (results/checkpoints/20x20"
        ".config.json is the paper policy's recipe at 20x20); the options given override it",
    )
    group = p.add_argument_group("training settings (TrainConfig)")
    for f in settings():
        meta, default = f.metadata, default_of(f)
        if isinstance(default, bool) or not isinstance(default, (int, float, str)):
            raise TypeError(f"TrainConfig.{f.name}: the CLI generates options for int, float and str settings only")
        if isinstance(default, int):
            kind = integer(meta["low"], meta["high"])
        elif isinstance(default, float):
            kind = number(meta["low"], strict=bool(meta.get("positive")), high=meta["high"])
        else:
            kind = str
        extra = {"choices": sorted(meta["choices"]())} if meta.get("choices") else {}
        shown = f"{default!r}" if isinstance(default, str) else f"{default:g}"
        group.add_argument(
            option_of(f.name),
            dest=f.name,
            type=kind,
            metavar=meta.get("metavar"),
            help=f"{meta['help']} (default {shown})",
            **extra,
        )
    network = p.add_argument_group("the network (PolicyConfig)")
    for f in _policy_fields():
        if isinstance(f.default, bool):
            network.add_argument(
                option_of(f.name),
                dest=f"policy_{f.name}",
                action="store_const",
                const=not f.default,
                help=f.metadata["help"],
            )
        else:
            help_text = f"{f.metadata['help']} (default {f.default})"
            network.add_argument(
                option_of(f.name), dest=f"policy_{f.name}", type=integer(1), metavar="N", help=help_text
            )
    p.add_argument("--out", help="checkpoint file NAME.pt; its log (NAME.csv) and config (NAME.config.json) go beside")
    p.add_argument("--resume", action="store_true", help="continue the run in --out exactly where it stopped")
    add_force(p, "--overwrite", help="replace an existing --out (and its log and config) with a new run")
    add_threads(p)
    add_model_options(p, base="the --config file's, the checkpoint's or the calibrated profile")
    p.set_defaults(func=train, kept=kept_training)


def train(args: argparse.Namespace) -> int:
    if args.out is None:
        raise UsageError("train needs --out (a checkpoint file)")
    return _train_one(args, Path(args.out), _base_config(args.config))


def _base_config(path: str | None):
    """The ``--config`` file's settings, or ``None``."""
    if path is None:
        return None
    import json

    from mrta.files import read_bounded
    from mrta.training.config import ConfigError, TrainConfig, with_defaults

    try:
        data = json.loads(read_bounded(path, 2**20).decode("utf-8"))
        if not isinstance(data, dict) or not isinstance(data.get("policy", {}), dict):
            raise ValueError("expected a JSON object of TrainConfig's settings")
        return TrainConfig.from_dict(with_defaults(data))  # a setting left out takes its default
    except ConfigError as exc:
        raise UsageError(f"--config {path}: {exc.field}: {exc.problem}") from None
    except OSError as exc:
        raise UsageError(f"--config {path}: {exc.strerror or exc}") from None
    except (ValueError, TypeError) as exc:  # not JSON, not UTF-8, too large, not a mapping
        raise UsageError(f"--config {path}: {exc}") from None


def _prepare(args: argparse.Namespace, out: Path, base):
    """Every check of one run before it trains: its output, its config (from the ``--config`` file, the resumed
    checkpoint and the options) and the iterations already done. Returns ``(config, iterations done)``."""
    from mrta.training.checkpoint import OutputsExist, check_outputs, read_checkpoint
    from mrta.training.config import ConfigError, TrainConfig
    from mrta.training.plan import config_differences

    if args.resume and args.force:
        raise UsageError("--resume and --force (--overwrite) exclude each other")
    try:  # the rule's name, folder and special-file checks (existence is the run's own, below)
        check_output(out, "--out", force=True)
    except OutputError as exc:
        raise UsageError(str(exc)) from None
    try:
        check_outputs(out, resume=args.resume, overwrite=args.force)
    except OutputsExist as exc:
        raise UsageError(
            f"--out {out}: {exc.names} {exc.verb} already; add --resume to continue the run or --force to replace it"
        ) from None
    except (OSError, ValueError) as exc:
        raise UsageError(f"--out {exc}") from None
    done_before = 0
    try:
        if args.resume and out.exists():
            data, stored = read_checkpoint(out)
            done_before = data["iteration"]
            config = _config(args, base if base is not None else stored)
            differences = config_differences(config, stored, option_of)
            if differences:
                raise UsageError(
                    f"--resume {out}: {'; '.join(differences)}: a resumed run keeps its checkpoint's settings "
                    "(only --iterations may extend it); drop these options or train to another --out"
                )
        else:
            if base is None and (args.robots is None or args.groups is None):
                raise UsageError("train needs --robots and --groups, or a --config (or --resume of an existing --out)")
            config = _config(args, base if base is not None else TrainConfig())
    except ConfigError as exc:
        raise UsageError(f"{option_of(exc.field)}: {exc.problem}") from None
    if config.init_from and os.path.realpath(config.init_from) == os.path.realpath(out):
        raise UsageError(f"--init-from {config.init_from}: is the --out of this run; it is never replaced")
    return config, done_before


def _train_one(args: argparse.Namespace, out: Path, base) -> int:
    from mrta.training.config import ConfigError
    from mrta.training.loop import train

    config, done_before = _prepare(args, out, base)
    if args.resume and done_before >= config.iterations:
        # Complete: nothing will be written, so no lock is taken (a run continuing from this one may hold it).
        _report(out, done_before, done_before)
        return 0
    set_threads(args.threads)
    try:
        state = train(config, out, resume=args.resume, overwrite=args.force)
    except ConfigError as exc:  # found when the run starts, e.g. an --init-from checkpoint with another network
        raise UsageError(f"{option_of(exc.field)} {exc.problem}") from None
    _report(out, state.iteration, done_before, state.best_validation)
    return 0


def _report(out: Path, iterations: int, done_before: int, best: float | None = None) -> None:
    if iterations == done_before:
        print(f"{out}: complete at {iterations} iterations, nothing to do (a larger --iterations extends it)")
        return
    if best is not None:
        print(f"{iterations} iterations; best validation average completion {best:.1f}")
    print(f"wrote {out}")


def _config(args: argparse.Namespace, base):
    """``base`` with every training, network and model option that was given."""
    from mrta.training.config import settings

    given = {f.name: getattr(args, f.name) for f in settings() if getattr(args, f.name) is not None}
    network = {f.name: getattr(args, f"policy_{f.name}") for f in _policy_fields()}
    network = {name: value for name, value in network.items() if value is not None}
    try:
        policy = replace(base.policy, **network)
    except ValueError as exc:  # PolicyConfig's messages start with the field
        field, _, problem = str(exc).partition(": ")
        raise UsageError(f"{option_of(field)}: {problem}") from None
    return replace(base, **given, policy=policy, model=model_from_args(args, base.model))


def kept_training(args: argparse.Namespace) -> str:
    from mrta.training.checkpoint import read_checkpoint

    if args.out is None:
        return "nothing was written"
    try:
        data, _ = read_checkpoint(args.out)
    except (OSError, ValueError):
        state = "is as it was" if Path(args.out).exists() else "was not made"
        return f"no iteration was completed; nothing was written ({args.out} {state})"
    done = data["iteration"]
    return (
        f"{args.out} holds {done} completed iteration{'s' * (done != 1)} (written atomically after each one); "
        f"continue with: mrta train --resume --out {args.out}"
    )
