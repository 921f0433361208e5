"""The ``mrta`` command line: generate, run, evaluate, train, methods, bound, calibrate, bench.

Every option is checked before anything runs or is written; a bad option, file or
combination is one line on stderr naming it (exit status 2, no traceback). Ctrl-C
or SIGTERM stops a command in one line that says what was kept (exit status 130).
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
from collections.abc import Callable, Sequence
from dataclasses import fields, replace
from pathlib import Path

# Only light modules here: the package's heavy imports (numpy, scipy, torch) happen inside main, so that a
# Ctrl-C while they load is handled like any other.
from mrta.files import Output, OutputError, check_output
from mrta.seeding import MAX_SEED


class UsageError(ValueError):
    """A bad option or combination of options; the message names the option."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``mrta run: error: argument --seed: ... (see mrta run --help)``."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


# ------------------------------------------------------------------ option types
def _integer(low: int, high: int | None = None) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be at least {low}, got {value}")
        if high is not None and value > high:
            raise argparse.ArgumentTypeError(f"must be at most {high}, got {value}")
        return value

    return parse


def _number(low: float | None = None, strict: bool = False, high: float | None = None) -> Callable[[str], float]:
    """A finite float, at least ``low`` (above it if ``strict``), at most ``high``."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be finite, got {text}")
        if low is not None and (value < low or (strict and value == low)):
            raise argparse.ArgumentTypeError(f"must be {'above' if strict else 'at least'} {low:g}, got {text}")
        if high is not None and value > high:
            raise argparse.ArgumentTypeError(f"must be at most {high:g}, got {text}")
        return value

    return parse


COUNT = _integer(1)
SEED = _integer(0, MAX_SEED)
MAX_THREADS = 256
"""The most torch threads or worker processes an option accepts (far more than any machine has cores)."""
THREADS = _integer(1, MAX_THREADS)
WORKERS = _integer(1, MAX_THREADS)
GANTT_MAX_ROBOTS = 500
"""The most robots a Gantt chart draws (one row each; a taller figure does not fit in memory)."""


# ------------------------------------------------------------------ execution model options
USL_FIELDS = ("alpha", "beta", "rate")


def model_options() -> dict[str, tuple[str, Callable[[str], float]]]:
    """The numeric execution-model options, by field (``alpha``, ``beta`` and ``rate`` are the USL's), each
    parsed within the range :class:`~mrta.execution.ExecutionModel` accepts."""
    from mrta.execution import CONGESTION_SPREAD_LIMIT, TIME_LIMIT, USL_LIMITS

    def usl(name: str) -> Callable[[str], float]:
        low, high = USL_LIMITS[name]
        return _number(low, high=high)

    time = _number(0.0, high=TIME_LIMIT)
    return {
        "alpha": ("USL contention", usl("alpha")),
        "beta": ("USL crosstalk", usl("beta")),
        "rate": ("workload per robot per time unit", usl("rate")),
        "noise_std": ("the paper's mu", time),
        "transfer_time": ("travel between groups", time),
        "depot_transfer_time": ("travel from the depot", time),
        "decision_interval": ("period of the decision epochs, 0 for event-driven", time),
        "congestion_spread": (
            "log-std of the hidden per-task congestion factor",
            _number(0.0, high=CONGESTION_SPREAD_LIMIT),
        ),
    }


def _model_options(parser: argparse.ArgumentParser, base: str = "the calibrated profile") -> None:
    from mrta.execution import ExecutionModel

    d = ExecutionModel()
    options = model_options()
    defaults = {f: getattr(d.duration, f) if f in USL_FIELDS else getattr(d, f) for f in options}
    g = parser.add_argument_group(f"execution model (left out: {base}, see README)")
    for name, (meaning, kind) in options.items():
        g.add_argument(f"--{name.replace('_', '-')}", type=kind, help=f"{meaning} (calibrated: {defaults[name]:g})")
    g.add_argument("--release", choices=["robot", "coalition"], help=f"when robots are freed (calibrated: {d.release})")


def _model(args: argparse.Namespace, base=None):
    """``base`` (default: the calibrated profile) with the model options that were given; a value the model
    refuses (checked once, in :class:`~mrta.execution.ExecutionModel`) is a usage error naming its option."""
    from mrta.execution import ExecutionModel, USLDuration

    base = base if base is not None else ExecutionModel()
    options = model_options()
    given = {f: getattr(args, f) for f in (*options, "release") if getattr(args, f) is not None}
    usl = {f: given.pop(f, getattr(base.duration, f)) for f in USL_FIELDS}
    try:
        return replace(base, duration=USLDuration(**usl), **given)
    except (TypeError, ValueError) as exc:
        text = str(exc)
        field = next((f for f in options if text.startswith(f)), None)
        raise UsageError(f"--{field.replace('_', '-')}{text[len(field) :]}" if field else text) from None


def _output(args: argparse.Namespace, option: str, inputs: Sequence[str | None] = ()) -> Output | None:
    """The command's output file of ``option`` (``--out``, ``--gantt``), checked by the rule of
    :mod:`mrta.files` before any work starts, or ``None`` when the option was not given."""
    path = getattr(args, option.lstrip("-").replace("-", "_"))
    if path is None:
        return None
    try:
        return check_output(path, option, [p for p in inputs if p], force=getattr(args, "force", False))
    except OutputError as exc:
        raise UsageError(str(exc)) from None


def _check_scale(robots: int, groups: int) -> None:
    from mrta.generate import check_scale

    try:
        check_scale(robots, groups)
    except ValueError as exc:
        raise UsageError(f"--robots {robots} --groups {groups}: {exc}") from None


def _set_threads(threads: int) -> None:
    """One intra-op thread by default: the graphs are tiny, and extra threads only contend on a busy machine."""
    import torch

    torch.set_num_threads(threads)


def _check_image_path(option: str, path: str) -> None:
    from matplotlib.figure import Figure

    target = Path(path)
    if target.is_dir():
        raise UsageError(f"{option} {path}: is a directory; give an image file name such as gantt.png")
    formats = Figure().canvas.get_supported_filetypes()
    suffix = target.suffix.lstrip(".").lower()
    if suffix not in formats:
        raise UsageError(
            f"{option} {path}: unsupported image format {target.suffix or '(no extension)'!r} "
            f"(use one of {', '.join('.' + f for f in sorted(formats))})"
        )


# ------------------------------------------------------------------ commands
def _generate(args: argparse.Namespace) -> int:
    from mrta.generate import GeneratorConfig, generate_instance
    from mrta.instance import save_instance

    out = _output(args, "--out")
    _check_scale(args.robots, args.groups)
    config = GeneratorConfig(edge_probability=args.edge_probability)
    instance = generate_instance(args.robots, args.groups, args.seed, config)
    save_instance(instance, out.target, replace=args.force)
    print(f"{out.wrote()}: {instance.num_robots} robots, {instance.num_groups} groups, {instance.num_tasks} tasks")
    return 0


def _run(args: argparse.Namespace) -> int:
    from mrta.evaluate import run_episode
    from mrta.instance import load_instance
    from mrta.schedulers import make_scheduler

    if args.checkpoint and args.method:
        raise UsageError("--method and --checkpoint exclude each other (a checkpoint schedules with its policy)")
    if args.sample and not args.checkpoint:
        raise UsageError("--sample needs --checkpoint (only a learned policy samples its actions)")
    gantt_out = _output(args, "--gantt", [args.instance, args.checkpoint])
    if gantt_out is not None:
        _check_image_path("--gantt", args.gantt)
    instance = load_instance(args.instance)
    if gantt_out is not None and instance.num_robots > GANTT_MAX_ROBOTS:
        raise UsageError(
            f"--gantt: a chart has one row per robot, and {args.instance} has {instance.num_robots} robots "
            f"(at most {GANTT_MAX_ROBOTS})"
        )
    model = _model(args)
    if args.checkpoint:
        from mrta.nn.policy import PolicyScheduler
        from mrta.train import load_policy

        _set_threads(args.threads)
        policy, _ = load_policy(args.checkpoint)
        scheduler = PolicyScheduler(policy, greedy=not args.sample, name=f"policy ({args.checkpoint})")
    else:
        scheduler = make_scheduler(args.method or "mininterfere")
    result, times = run_episode(instance, scheduler, model, seed=args.seed)
    print(f"method              {scheduler.name}")
    print(f"average completion  {result.average_completion:.1f}")
    print(f"makespan            {result.makespan:.1f}")
    print(f"decisions           {result.decisions}")
    print(f"mean decision time  {times.mean() * 1e3:.3f} ms")
    if args.gantt:
        import matplotlib

        matplotlib.use("Agg")  # a file is written; no screen is assumed
        from mrta.plots import gantt, save_figure

        title = f"{scheduler.name}: average completion {result.average_completion:.0f}"
        chart = gantt(result.schedule, instance.num_robots, title=title)
        save_figure(chart, gantt_out.target, close=True, replace=args.force)
        print(gantt_out.wrote())
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from mrta.evaluate import evaluate, summarize, write_csv
    from mrta.generate import instance_set
    from mrta.instance import load_instance
    from mrta.schedulers import SCHEDULERS

    duplicates = sorted({s for s in args.seeds if args.seeds.count(s) > 1})
    if duplicates:
        raise UsageError(f"--seeds: {', '.join(map(str, duplicates))} given more than once (each seed is one episode)")
    twice = sorted({m for m in args.methods or [] if args.methods.count(m) > 1})
    if twice:
        raise UsageError(f"--methods: {', '.join(twice)} given more than once")
    out = _output(args, "--out", [*(args.instance or []), *(args.checkpoint or [])])
    model = _model(args)
    if args.instance:
        clashing = [f"--{n}" for n in ("robots", "groups", "instances", "set") if getattr(args, n) is not None]
        if clashing:
            raise UsageError(f"--instance excludes {', '.join(clashing)} (those choose a generated set)")
        _refuse_repeated_files("--instance", args.instance)
        instances = [load_instance(p) for p in args.instance]
    else:
        _check_scale(args.robots or 5, args.groups or 5)
        instances = instance_set(args.set or "test", args.robots or 5, args.groups or 5, args.instances or 50)
    methods: dict = {m: m for m in args.methods or ([] if args.checkpoint else sorted(SCHEDULERS))}
    methods.update(_checkpoint_methods(args.checkpoint or [], set(SCHEDULERS)))
    rows = evaluate(methods, instances, model, seeds=args.seeds, workers=args.workers)
    width = max(14, *(len(m) + 2 for m in methods))
    print(f"{'method':<{width}}{'robots':>7}{'groups':>7}{'episodes':>9}{'mean':>12}{'95% CI':>10}{'ms/decision':>13}")
    for s in summarize(rows):
        print(
            f"{s.method:<{width}}{s.robots:>7}{s.groups:>7}{s.episodes:>9}{s.mean:>12.1f}{s.ci95:>10.1f}"
            f"{s.mean_decision_ms:>13.3f}"
        )
    if out is not None:
        write_csv(rows, out.target, replace=args.force)
        print(out.wrote())
    return 0


def _refuse_repeated_files(option: str, paths: list[str]) -> None:
    """The same file twice (by any name) would count its episodes twice and shrink the CI."""
    seen: dict[str, str] = {}
    for path in paths:
        key = os.path.realpath(path)
        if key in seen:
            raise UsageError(f"{option} {path}: given more than once (also as {seen[key]})")
        seen[key] = path


def _checkpoint_methods(paths: list[str], taken: set[str]) -> dict:
    """``--checkpoint`` files as methods labelled by file name (by path where that name is taken by a registered
    method or another checkpoint: a label never shadows a method), each checked here so that a bad file is one
    line before any episode runs."""
    from mrta.evaluate import CheckpointPolicy
    from mrta.train import load_policy

    _refuse_repeated_files("--checkpoint", paths)
    names = [Path(p).name for p in paths]
    out = {}
    for path, name in zip(paths, names, strict=True):
        load_policy(path)
        candidates = [name] if names.count(name) == 1 else []
        candidates += [path, f"checkpoint {path}"]
        label = next(c for c in candidates if c not in taken and c not in out)
        out[label] = CheckpointPolicy(path, label)
    return out


POLICY_OPTIONS = {"embed_channels": "embed", "hidden_channels": "hidden"}
"""PolicyConfig fields whose train option has a shorter name."""


def _option(field: str) -> str:
    return "--" + POLICY_OPTIONS.get(field, field).replace("_", "-")


def _train_config(args: argparse.Namespace, base):
    """``base`` with every training, policy and model option that was given."""
    from mrta.execution import model_from_dict, model_to_dict
    from mrta.train import TrainConfig

    given = {f.name: getattr(args, f.name) for f in fields(TrainConfig) if getattr(args, f.name, None) is not None}
    policy = {f: getattr(args, o) for f, o in POLICY_OPTIONS.items() if getattr(args, o) is not None}
    if args.no_message_norm:
        policy["message_norm"] = False
    if args.no_free_robot_input:
        policy["free_robot_input"] = False
    if args.decision_features:
        policy["decision_features"] = True
    if args.rule_advice:
        policy["rule_advice"] = True
    model = model_to_dict(_model(args, model_from_dict(base.model)))
    try:
        network = replace(base.policy, **policy)
    except ValueError as exc:  # PolicyConfig's messages start with the field
        field, _, problem = str(exc).partition(": ")
        raise UsageError(f"{_option(field)}: {problem}") from None
    return replace(base, **given, policy=network, model=model)


def _config_differences(wanted, stored) -> list[str]:
    """The options on which a resumed run's wanted config departs from its checkpoint's (``iterations`` may)."""
    out = []
    for f in fields(stored):
        if f.name == "iterations":
            continue
        a, b = getattr(wanted, f.name), getattr(stored, f.name)
        if f.name == "policy":
            out += [
                f"{_option(p.name)} {getattr(a, p.name)} (checkpoint: {getattr(b, p.name)})"
                for p in fields(b)
                if getattr(a, p.name) != getattr(b, p.name)
            ]
        elif f.name == "model":
            out += ["the execution-model options"] if a != b else []
        elif a != b:
            out.append(f"{_option(f.name)} {a} (checkpoint: {b})")
    return out


def _train(args: argparse.Namespace) -> int:
    from mrta.train import (
        PRESETS,
        ConfigError,
        TrainConfig,
        check_outputs,
        existing_outputs,
        read_checkpoint,
        train,
    )

    out = Path(args.out)
    if args.preset is not None and args.preset not in PRESETS:
        raise UsageError(f"--preset {args.preset!r}: unknown; the presets are {', '.join(PRESETS)}")
    if args.resume and args.force:
        raise UsageError("--resume and --force (--overwrite) exclude each other")
    _output(_with_force(args), "--out")  # the rule's name, folder and special-file checks; existence below
    try:
        check_outputs(out, resume=args.resume, overwrite=args.force)
    except FileExistsError:
        existing = existing_outputs(out)
        names = ", ".join(str(p) for p in existing)
        verb = "exists" if len(existing) == 1 else "exist"
        raise UsageError(
            f"--out {out}: {names} {verb} already; add --resume to continue the run or --force to replace it"
        ) from None
    except (OSError, ValueError) as exc:
        raise UsageError(f"--out {exc}") from None
    try:
        if args.resume and out.exists():
            _, stored = read_checkpoint(out)
            config = _train_config(args, PRESETS[args.preset] if args.preset else stored)
            differences = _config_differences(config, stored)
            if differences:
                raise UsageError(
                    f"--resume {out}: {'; '.join(differences)}: a resumed run keeps its checkpoint's settings "
                    "(only --iterations may extend it); drop these options or train to another --out"
                )
        else:
            if args.preset is None and (args.robots is None or args.groups is None):
                raise UsageError("train needs --robots and --groups, or a --preset (or --resume of an existing --out)")
            config = _train_config(args, PRESETS[args.preset] if args.preset else TrainConfig())
    except ConfigError as exc:
        raise UsageError(f"{_option(exc.field)}: {exc.problem}") from None
    if config.init_from and os.path.realpath(config.init_from) == os.path.realpath(out):
        raise UsageError(f"--init-from {config.init_from}: is the --out of this run; it is never replaced")
    _set_threads(args.threads)
    try:
        state = train(config, out, resume=args.resume, overwrite=args.force)
    except ConfigError as exc:  # found when the run starts, e.g. an --init-from checkpoint with another network
        raise UsageError(f"{_option(exc.field)} {exc.problem}") from None
    print(f"{state.iteration} iterations; best validation average completion {state.best_validation:.1f}")
    print(f"wrote {out}")
    return 0


def _with_force(args: argparse.Namespace) -> argparse.Namespace:
    """``args`` with ``force`` set: for the output rule's checks other than existence (train decides that)."""
    return argparse.Namespace(**{**vars(args), "force": True})


def _methods(args: argparse.Namespace) -> int:
    from mrta.replication import paper
    from mrta.schedulers import SCHEDULERS, describe

    width = max(map(len, SCHEDULERS))
    for name in SCHEDULERS:
        origin = "paper" if name in paper.BASELINES else "ours"
        print(f"{name:<{width}}  {'[' + origin + ']':<8} {describe(name)}")
    print(f"{'(policy)':<{width}}  {'[paper]':<8} the learned policy: mrta run --checkpoint PATH")
    return 0


def _bound(args: argparse.Namespace) -> int:
    from mrta.bounds import check_cpsat_size, closed_form_bound, cpsat_bound, nominal_model
    from mrta.instance import load_instance

    model = nominal_model(_model(args))
    _refuse_repeated_files("--instance", args.instance)
    instances = [load_instance(path) for path in args.instance]  # every file checked before any bound
    for path, instance in zip(args.instance, instances, strict=True):
        if args.time_limit > 0:
            try:
                check_cpsat_size(instance)
            except ValueError as exc:
                raise UsageError(f"--instance {path}: {exc}; --time-limit 0 gives the closed form alone") from None
    print(f"{'method':<13}{'lower bound':>13}{'status':>12}{'relaxation':>12}{'seconds':>9}  instance")
    for path, instance in zip(args.instance, instances, strict=True):
        bounds = [closed_form_bound(instance, model)]
        if args.time_limit > 0:
            bounds.append(cpsat_bound(instance, model, args.time_limit, args.workers, deterministic=not args.wall_time))
        for b in bounds:
            relaxation = "-" if b.relaxation_schedule is None else f"{b.relaxation_schedule:.1f}"
            print(f"{b.method:<13}{b.value:>13.1f}{b.status:>12}{relaxation:>12}{b.seconds:>9.2f}  {path}")
    print(
        "Lower bounds on the average group completion time without noise (mrta run --noise-std 0 to compare). "
        "'relaxation': the relaxation's best schedule, an upper bound on the relaxation only, not on the problem."
    )
    return 0


def _calibrate(args: argparse.Namespace) -> int:
    from mrta.replication.calibrate import calibrate, write_result

    out = _output(args, "--out")  # before the fit, which takes minutes
    result = calibrate(
        grid_instances=args.grid_instances,
        refine_instances=args.refine_instances,
        max_evaluations=args.max_evaluations,
        workers=args.workers,
        progress=sys.stderr.isatty(),  # bars for a person watching; none in logs and pipes
    )
    write_result(result, out.target, replace=args.force)
    best = result.best
    print(f"best loss (RMS log ratio over 12 cells): {best.loss:.4f}")
    print(f"profile: {best.profile}")
    for method, errors in best.relative_errors().items():
        print(f"  {method:<13}" + "  ".join(f"{100 * e:+6.1f}%" for e in errors))
    print(out.wrote())
    return 0


def _bench(args: argparse.Namespace) -> int:
    from mrta.bench import main as bench_main

    return bench_main(repeats=args.repeats)


# What an interrupted command leaves behind, said in its one-line farewell.
def _kept_nothing(args: argparse.Namespace) -> str:
    out = getattr(args, "out", None)
    return f"nothing was written ({out} is as it was)" if out else "nothing was written"


def _kept_training(args: argparse.Namespace) -> str:
    from mrta.train import read_checkpoint

    try:
        data, _ = read_checkpoint(args.out)
    except (OSError, ValueError):
        return f"no iteration was completed; nothing was written ({args.out} is as it was)"
    done = data["iteration"]
    return (
        f"{args.out} holds {done} completed iteration{'s' * (done != 1)} (written atomically after each one); "
        f"continue with: mrta train --resume --out {args.out}"
    )


def build_parser() -> argparse.ArgumentParser:
    from mrta import __version__
    from mrta.bounds import CPSAT_MAX_WORKERS
    from mrta.generate import GeneratorConfig
    from mrta.instance import MAX_ROBOTS
    from mrta.schedulers import SCHEDULERS

    parser = _Parser(prog="mrta", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"mrta {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    scale = _integer(1, MAX_ROBOTS)

    def threads(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--threads",
            type=THREADS,
            default=1,
            help=f"torch intra-op threads, 1 to {MAX_THREADS} (default %(default)s)",
        )

    def force(p: argparse.ArgumentParser, *aliases: str) -> None:
        p.add_argument("--force", *aliases, dest="force", action="store_true", help="replace an existing output file")

    p = sub.add_parser("generate", help="write a random instance in the paper's setting")
    p.add_argument("--robots", type=scale, required=True)
    p.add_argument("--groups", type=scale, required=True)
    p.add_argument("--seed", type=SEED, default=0)
    p.add_argument("--edge-probability", type=_number(0.0, high=1.0), default=GeneratorConfig().edge_probability)
    p.add_argument("--out", required=True, help="instance file to write (JSON)")
    force(p)
    p.set_defaults(func=_generate, kept=_kept_nothing)

    p = sub.add_parser("run", help="schedule one instance with one method")
    p.add_argument("--instance", required=True, help="instance file (JSON)")
    p.add_argument("--method", choices=sorted(SCHEDULERS), help="a heuristic (default: mininterfere)")
    p.add_argument("--checkpoint", help="schedule with the trained policy of this checkpoint instead of a --method")
    p.add_argument("--sample", action="store_true", help="sample the policy's actions instead of greedy decoding")
    p.add_argument("--seed", type=SEED, default=0, help="seed of the execution noise")
    p.add_argument("--gantt", help="write the schedule's Gantt chart to this image file (.png, .svg, .pdf, ...)")
    force(p)
    threads(p)
    _model_options(p)
    p.set_defaults(func=_run, kept=_kept_nothing)

    p = sub.add_parser("evaluate", help="compare methods on instance files or a named instance set")
    p.add_argument(
        "--methods",
        nargs="+",
        choices=sorted(SCHEDULERS),
        help="registered schedulers (default: all of them, or none when --checkpoint is given)",
    )
    p.add_argument(
        "--checkpoint",
        action="append",
        metavar="PATH",
        help="also evaluate the greedy policy of this checkpoint, labelled by its file name (repeatable)",
    )
    p.add_argument("--instance", nargs="+", help="instance files (default: a named generated set)")
    p.add_argument("--set", choices=["test", "validation"], help="the generated set (default test)")
    p.add_argument("--robots", type=scale, help="robots of the generated set (default 5)")
    p.add_argument("--groups", type=scale, help="groups of the generated set (default 5)")
    p.add_argument("--instances", type=COUNT, help="size of the generated set (default 50)")
    p.add_argument("--seeds", type=SEED, nargs="+", default=[0], help="noise seeds, one episode per instance each")
    p.add_argument("--workers", type=WORKERS, default=None, help="processes (default: one per core)")
    p.add_argument("--out", help="write the tidy per-episode table to this CSV file")
    force(p)
    _model_options(p)
    p.set_defaults(func=_evaluate, kept=_kept_nothing)

    p = sub.add_parser(
        "train",
        help="train the policy with REINFORCE (checkpoints every iteration)",
        description="Options left out take the --preset's value, the resumed checkpoint's, or else "
        "mrta.train.TrainConfig's default.",
    )
    p.add_argument(
        "--preset",
        help="the settings of a shipped checkpoint: the paper policy by its scale (20x20), the extended one as "
        "extended-20x20",
    )
    p.add_argument("--robots", type=scale)
    p.add_argument("--groups", type=scale)
    p.add_argument("--iterations", type=COUNT)
    p.add_argument("--rollouts", type=_integer(2), help="episodes per iteration (the baseline's sample; at least 2)")
    p.add_argument("--validate-every", type=COUNT)
    p.add_argument(
        "--imitation-iterations",
        type=_integer(0),
        help="warm start: clone --imitation-expert for this many iterations first (default 0: pure REINFORCE)",
    )
    p.add_argument("--imitation-expert", choices=sorted(SCHEDULERS))
    p.add_argument("--learning-rate", type=_number(0.0, strict=True), help="Adam's step size")
    p.add_argument("--entropy-start", type=_number(0.0), help="entropy bonus weight at the first RL iteration")
    p.add_argument("--entropy-end", type=_number(0.0), help="entropy bonus weight after the decay")
    p.add_argument("--entropy-decay-iterations", type=_integer(0), help="iterations of the linear decay")
    p.add_argument(
        "--update-epochs", type=COUNT, help="gradient steps per iteration's experience (1: REINFORCE; more: PPO)"
    )
    p.add_argument("--clip-ratio", type=_number(0.0, strict=True), help="PPO's clipping range")
    p.add_argument(
        "--init-from",
        metavar="CHECKPOINT",
        help="start from this checkpoint's best weights (same network) instead of random ones: a curriculum",
    )
    p.add_argument("--embed", type=COUNT, help="embedding size")
    p.add_argument("--hidden", type=COUNT, help="hidden width of every MLP")
    p.add_argument(
        "--decision-features",
        action="store_true",
        default=None,
        help="the extended policy: the heads also read the decision features (see mrta.nn.encode)",
    )
    p.add_argument(
        "--rule-advice",
        action="store_true",
        default=None,
        help="with --decision-features: also srpt's advice (residual learning on the strongest classical rule)",
    )
    p.add_argument(
        "--no-free-robot-input",
        action="store_true",
        help="the network of the first checkpoints, without the free robots as an input (ablation)",
    )
    p.add_argument(
        "--no-message-norm",
        action="store_true",
        help="the paper's task level literally, without normalizing successors' embeddings (see README)",
    )
    p.add_argument("--seed", type=SEED)
    p.add_argument("--out", required=True, help="checkpoint file; its log (.csv) and config (.config.json) go beside")
    p.add_argument("--resume", action="store_true", help="continue the run in --out exactly where it stopped")
    p.add_argument(
        "--force",
        "--overwrite",
        dest="force",
        action="store_true",
        help="replace an existing --out (and its log and config) with a new run",
    )
    threads(p)
    _model_options(p, base="the preset's, the checkpoint's or the calibrated profile")
    p.set_defaults(func=_train, kept=_kept_training)

    p = sub.add_parser("methods", help="list every registered scheduler with its one-line description")
    p.set_defaults(func=_methods, kept=_kept_nothing)

    p = sub.add_parser("bound", help="lower bounds on an instance's average completion time (noise-free)")
    p.add_argument("--instance", nargs="+", required=True, help="instance files (JSON)")
    p.add_argument(
        "--time-limit",
        type=_number(0.0),
        default=2.0,
        help="CP-SAT time limit per instance, in CP-SAT's deterministic seconds (0: closed form only; "
        "default %(default)s)",
    )
    p.add_argument("--wall-time", action="store_true", help="read --time-limit as wall seconds (not reproducible)")
    p.add_argument(
        "--workers",
        type=_integer(1, CPSAT_MAX_WORKERS),
        default=1,
        help=f"CP-SAT search workers, 1 to {CPSAT_MAX_WORKERS} (default %(default)s)",
    )
    _model_options(p)
    p.set_defaults(func=_bound, kept=_kept_nothing)

    p = sub.add_parser("calibrate", help="fit the unstated simulator parameters to Table I's baseline columns")
    p.add_argument("--grid-instances", type=COUNT, default=10, help="instances per scale in the grid stage")
    p.add_argument("--refine-instances", type=COUNT, default=50, help="instances per scale in the Nelder-Mead stage")
    p.add_argument("--max-evaluations", type=COUNT, default=120, help="Nelder-Mead budget")
    p.add_argument("--workers", type=WORKERS, default=None)
    p.add_argument("--out", default="results/calibration.json")
    force(p)
    p.set_defaults(func=_calibrate, kept=_kept_nothing)

    p = sub.add_parser("bench", help="simulator speed against the project's targets")
    p.add_argument("--repeats", type=COUNT, default=30)
    p.set_defaults(func=_bench, kept=_kept_nothing)
    return parser


_interrupted = False
"""Set by the signal handlers: an error raised after an interrupt is that interrupt (an extension interrupted
while it loads, for one, raises ImportError)."""


def _interrupt(signum: int, frame: object) -> None:
    global _interrupted
    _interrupted = True
    raise KeyboardInterrupt  # SIGTERM ends a command like Ctrl-C: cleanly, with the same farewell


def main(argv: Sequence[str] | None = None) -> int:
    """The command: its exit status (0; 2 for a refusal or an error, in one line; 130 when interrupted)."""
    global _interrupted
    _interrupted = False
    # First of all, so that an interrupt while the package loads is handled too. An ignored SIGINT (a job started
    # in the background) stays ignored.
    previous = {signal.SIGTERM: signal.signal(signal.SIGTERM, _interrupt)}
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        previous[signal.SIGINT] = signal.signal(signal.SIGINT, _interrupt)
    command = None
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        command = args
        return args.func(args)
    except BaseException as exc:
        if isinstance(exc, KeyboardInterrupt) or (_interrupted and isinstance(exc, Exception)):
            kept = command.kept(command) if command is not None else "nothing was written"
            name = f"mrta {command.command}" if command is not None else "mrta"
            print(f"{name}: interrupted; {kept}", file=sys.stderr)
            return 130
        if isinstance(exc, SystemExit) or not isinstance(exc, Exception | MemoryError):
            raise
        name = f"mrta {command.command}" if command is not None else "mrta"
        if isinstance(exc, MemoryError):
            print(f"{name}: error: out of memory; nothing was written", file=sys.stderr)
            return 2
        from mrta.parallel import WorkerDied  # here: the module loads multiprocessing, which main need not wait for

        if isinstance(exc, UsageError | ValueError | OSError | WorkerDied):  # InstanceError, CheckpointError, ...
            print(f"{name}: error: {exc}", file=sys.stderr)
            return 2
        raise
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def run() -> None:
    """The ``mrta`` console script: :func:`main`, then exit with its status. After an interrupt, exit at once:
    an interrupt inside an extension module's code can leave CPython set to kill itself with SIGINT at exit,
    whatever the status."""
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    if code == 130:
        os._exit(130)
    sys.exit(code)


if __name__ == "__main__":
    run()
