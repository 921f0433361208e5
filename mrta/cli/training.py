"""``mrta train``: one run into ``--out``, or the registry's runs into their checkpoints (``--runs``).

Its options are generated from the field metadata of :class:`~mrta.training.config.TrainConfig`
and :class:`~mrta.nn.policy.PolicyConfig` (help, type, range), so a new setting is one edit,
in the config. An option left out takes the ``--preset``'s value, the resumed checkpoint's,
or else the config's default.
"""

from __future__ import annotations

import argparse
import os
from dataclasses import fields, replace
from pathlib import Path

from mrta.cli.options import (
    UsageError,
    add_backend,
    add_force,
    add_model_options,
    add_threads,
    integer,
    model_from_args,
    model_options,
    number,
    set_threads,
)
from mrta.files import OutputError, check_output
from mrta.parallel import backend_name

SHORT_NAMES = {"embed_channels": "embed", "hidden_channels": "hidden"}
"""PolicyConfig fields whose option has a shorter name."""


def _policy_fields():
    from mrta.nn.policy import PolicyConfig

    return fields(PolicyConfig)


def option_of(name: str) -> str:
    """The option of a TrainConfig or PolicyConfig field (``embed_channels`` is ``--embed``; a network switch on by
    default is turned off by ``--no-NAME``)."""
    for f in _policy_fields():
        if f.name == name and f.default is True:
            return f"--no-{name.replace('_', '-')}"
    return "--" + SHORT_NAMES.get(name, name).replace("_", "-")


def add_train(sub) -> None:
    from mrta.replication.runs import GROUPS, RUNS
    from mrta.training.config import default_of, settings

    p = sub.add_parser(
        "train",
        help="train the policy with REINFORCE or PPO (checkpoints every iteration)",
        description="Train one run into --out, or the registry's runs (--runs) into results/checkpoints. Options "
        "left out take the --preset's value, the resumed checkpoint's, or else TrainConfig's default (shown).",
    )
    p.add_argument(
        "--preset",
        metavar="RUN",
        help="the recipe of a shipped run, by its name: 5x5 .. 20x20 (the paper policy: a MinInterfere warm start, "
        "then REINFORCE), extended/20x20 (ours: cloning srpt, then PPO, i.e. --update-epochs above 1), "
        f"ablation/features/10x10, ... ({len(RUNS)} runs, listed in mrta.replication.runs; - may stand for /)",
    )
    p.add_argument(
        "--runs",
        nargs="+",
        metavar="RUN",
        help=f"train these shipped runs or groups ({', '.join(GROUPS)}) into their checkpoints, each after the run "
        "it continues, resuming where each stopped",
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
    add_backend(p, "--runs")
    add_model_options(p, base="the preset's, the checkpoint's or the calibrated profile")
    p.set_defaults(func=train, kept=kept_training)


def train(args: argparse.Namespace) -> int:
    from mrta.replication import runs

    if not args.runs:
        if args.out is None:
            raise UsageError("train needs --out (a checkpoint file), or --runs of the shipped runs")
        preset = _preset(args.preset)
        return _train_one(args, Path(args.out), preset)
    given = (
        [f"--{o}" for o in ("out", "preset", "force") if getattr(args, o)]
        + [
            option_of(name.removeprefix("policy_"))
            for name in _settings_and_network()
            if getattr(args, name) is not None
        ]
        + [f"--{name.replace('_', '-')}" for name in (*model_options(), "release") if getattr(args, name) is not None]
    )
    if given:
        raise UsageError(f"--runs trains each run with its registered recipe, into its checkpoint; drop {given[0]}")
    try:
        selected = runs.selected(args.runs)
    except KeyError as exc:
        raise UsageError(f"--runs {exc.args[0]}") from None
    args.resume = True
    if backend_name(args.backend) == "ray":  # every run at once, as one graph of Ray tasks
        from mrta.training.graph import train_graph

        plan, before = [], {}
        for run in selected:
            args.out = str(run.path)
            config, before[run.name] = _prepare(args, run.path, run.config)
            plan.append((run.name, config, run.path, run.after))
        print(f"mrta train: {len(plan)} runs submitted to Ray: {', '.join(name for name, *_ in plan)}")
        for name, (path, iterations) in train_graph(plan).items():
            _report(Path(path), iterations, before[name])
        return 0
    for run in selected:
        print(f"mrta train --preset {run.name} --resume --out {run.path}")
        args.out = str(run.path)
        _train_one(args, run.path, run.config)
    return 0


def _settings_and_network() -> list[str]:
    from mrta.training.config import settings

    return [f.name for f in settings()] + [f"policy_{f.name}" for f in _policy_fields()]


def _preset(name: str | None):
    if name is None:
        return None
    from mrta.replication import runs

    try:
        return runs.run(name).config
    except KeyError as exc:
        raise UsageError(f"--preset {exc.args[0]}") from None


def _prepare(args: argparse.Namespace, out: Path, preset):
    """Every check of one run before it trains: its output, its config (from the preset, the resumed checkpoint
    and the options) and the iterations already done. Returns ``(config, iterations done)``."""
    from mrta.training.checkpoint import OutputsExist, check_outputs, read_checkpoint
    from mrta.training.config import ConfigError, TrainConfig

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
            config = _config(args, preset if preset is not None else stored)
            differences = _differences(config, stored)
            if differences:
                raise UsageError(
                    f"--resume {out}: {'; '.join(differences)}: a resumed run keeps its checkpoint's settings "
                    "(only --iterations may extend it); drop these options or train to another --out"
                )
        else:
            if preset is None and (args.robots is None or args.groups is None):
                raise UsageError("train needs --robots and --groups, or a --preset (or --resume of an existing --out)")
            config = _config(args, preset if preset is not None else TrainConfig())
    except ConfigError as exc:
        raise UsageError(f"{option_of(exc.field)}: {exc.problem}") from None
    if config.init_from and os.path.realpath(config.init_from) == os.path.realpath(out):
        raise UsageError(f"--init-from {config.init_from}: is the --out of this run; it is never replaced")
    return config, done_before


def _train_one(args: argparse.Namespace, out: Path, preset) -> int:
    from mrta.training.config import ConfigError
    from mrta.training.loop import train

    config, done_before = _prepare(args, out, preset)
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


def _differences(wanted, stored) -> list[str]:
    """The options on which a resumed run's wanted config departs from its checkpoint's (``iterations`` may)."""
    out = []
    for f in fields(stored):
        if f.name == "iterations":
            continue
        a, b = getattr(wanted, f.name), getattr(stored, f.name)
        if f.name == "policy":
            out += [
                f"{option_of(p.name)} {getattr(a, p.name)} (checkpoint: {getattr(b, p.name)})"
                for p in fields(b)
                if getattr(a, p.name) != getattr(b, p.name)
            ]
        elif f.name == "model":
            out += ["the execution-model options"] if a != b else []
        elif a != b:
            out.append(f"{option_of(f.name)} {a} (checkpoint: {b})")
    return out


def kept_training(args: argparse.Namespace) -> str:
    from mrta.training.checkpoint import read_checkpoint

    if args.out is None:
        return "nothing was written"
    try:
        data, _ = read_checkpoint(args.out)
    except (OSError, ValueError):
        return f"no iteration was completed; nothing was written ({args.out} is as it was)"
    done = data["iteration"]
    return (
        f"{args.out} holds {done} completed iteration{'s' * (done != 1)} (written atomically after each one); "
        f"continue with: mrta train --resume --out {args.out}"
    )
