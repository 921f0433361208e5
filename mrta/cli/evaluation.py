"""``mrta evaluate``: methods (registered schedulers, checkpoints) on instance files or a named set, with common
random numbers, a progress bar on a terminal and, with ``--versus``, paired differences to one of them."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mrta.cli.options import (
    COUNT,
    SEED,
    WORKERS,
    UsageError,
    add_backend,
    add_force,
    add_model_options,
    check_scale,
    kept_nothing,
    model_from_args,
    output,
    refuse_repeated_files,
    scale_size,
    use_backend,
)


def evaluate(args: argparse.Namespace) -> int:
    use_backend(args)
    from mrta.evaluate import evaluate, write_csv
    from mrta.generate import instance_set
    from mrta.instance import load_instance
    from mrta.schedulers import SCHEDULERS
    from mrta.seeding import check_seeds
    from mrta.stats import summarize

    try:
        check_seeds(args.seeds)  # the harness's own check, before anything runs, named by its option
    except ValueError as exc:
        raise UsageError(f"--{exc}") from None
    twice = sorted({m for m in args.methods or [] if args.methods.count(m) > 1})
    if twice:
        raise UsageError(f"--methods: {', '.join(twice)} given more than once")
    out = output(args, "--out", [*(args.instance or []), *(args.checkpoint or [])])
    model = model_from_args(args)
    if args.instance:
        clashing = [f"--{n}" for n in ("robots", "groups", "instances", "set") if getattr(args, n) is not None]
        if clashing:
            raise UsageError(f"--instance excludes {', '.join(clashing)} (those choose a generated set)")
        refuse_repeated_files("--instance", args.instance)
        instances = [load_instance(p) for p in args.instance]
    else:
        check_scale(args.robots or 5, args.groups or 5)
        instances = instance_set(args.set or "test", args.robots or 5, args.groups or 5, args.instances or 50)
    methods: dict = {m: m for m in args.methods or ([] if args.checkpoint else list(SCHEDULERS))}
    methods.update(checkpoint_methods(args.checkpoint or [], set(SCHEDULERS)))
    if args.versus is not None and args.versus not in methods:
        raise UsageError(f"--versus {args.versus}: not among the evaluated methods ({', '.join(methods)})")
    progress = sys.stderr.isatty()  # a bar for a person watching; none in logs and pipes
    rows = evaluate(methods, instances, model, seeds=args.seeds, workers=args.workers, progress=progress)
    width = max(14, *(len(m) + 2 for m in methods))
    versus = f"vs {args.versus} (paired)" if args.versus else ""
    print(
        f"{'method':<{width}}{'robots':>7}{'groups':>7}{'episodes':>9}{'mean':>12}{'95% CI':>10}{'ms/decision':>13}"
        + (f"  {versus}" if versus else "")
    )
    for s in summarize(rows):
        line = (
            f"{s.method:<{width}}{s.robots:>7}{s.groups:>7}{s.episodes:>9}{s.mean:>12.1f}{s.ci95:>10.1f}"
            f"{s.mean_decision_ms:>13.3f}"
        )
        if args.versus:
            line += f"  {_versus_cell(rows, s, args.versus)}"
        print(line)
    if args.versus:
        print(f"vs {args.versus}: the paired difference method - {args.versus} in % of its mean, ± its 95% CI; "
              "negative: better")  # fmt: skip
    if out is not None:
        write_csv(rows, out.target, replace=args.force)
        print(out.wrote())
    return 0


def _versus_cell(rows, summary, reference: str) -> str:
    """``summary``'s method against ``reference`` at its scale: the paired difference in % and its word."""
    from mrta.stats import compared, paired_difference

    if summary.method == reference:
        return "(reference)"
    scale = [r for r in rows if (r.robots, r.groups) == (summary.robots, summary.groups)]
    base = [r.average_completion for r in scale if r.method == reference]
    diff, half = paired_difference(scale, summary.method, reference)
    mean = sum(base) / len(base)
    return f"{100 * diff / mean:+.1f}% ± {100 * half / mean:.1f} ({compared(diff, half)})"


def checkpoint_methods(paths: list[str], taken: set[str]) -> dict:
    """``--checkpoint`` files as methods labelled by file name (by path where that name is taken by a registered
    method or another checkpoint: a label never shadows a method), each checked here so that a bad file is one
    line before any episode runs."""
    if not paths:
        return {}  # without importing the network (torch and PyG: seconds of a command that needs neither)
    from mrta.training.checkpoint import PolicySchedulerFactory

    refuse_repeated_files("--checkpoint", paths)
    names = [Path(p).name for p in paths]
    out = {}
    for path, name in zip(paths, names, strict=True):
        candidates = [name] if names.count(name) == 1 else []
        candidates += [path, f"checkpoint {path}"]
        label = next(c for c in candidates if c not in taken and c not in out)
        out[label] = PolicySchedulerFactory(path, label)  # reads and checks the file, once
    return out


def add_evaluate(sub) -> None:
    from mrta.schedulers import SCHEDULERS

    p = sub.add_parser("evaluate", help="compare methods on instance files or a named instance set")
    p.add_argument(
        "--methods",
        nargs="+",
        choices=sorted(SCHEDULERS),
        help="registered schedulers, reported in the order given (default: all of them, paper's first, or none "
        "when --checkpoint is given)",
    )
    p.add_argument(
        "--versus",
        metavar="METHOD",
        help="add the paired difference of every method to this one (a method or checkpoint label evaluated here)",
    )
    p.add_argument(
        "--checkpoint",
        action="append",
        metavar="PATH",
        help="also evaluate the greedy policy of this checkpoint, labelled by its file name (repeatable)",
    )
    p.add_argument("--instance", nargs="+", help="instance files (default: a named generated set)")
    p.add_argument("--set", choices=["test", "validation"], help="the generated set (default test)")
    p.add_argument("--robots", type=scale_size(), help="robots of the generated set (default 5)")
    p.add_argument("--groups", type=scale_size(), help="groups of the generated set (default 5)")
    p.add_argument("--instances", type=COUNT, help="size of the generated set (default 50)")
    p.add_argument(
        "--seeds", type=SEED, nargs="+", default=[0], help="noise seeds, one episode per instance each (default 0)"
    )
    p.add_argument("--workers", type=WORKERS, default=None, help="processes (default: one per core)")
    p.add_argument("--out", help="write the tidy per-episode table to this CSV file")
    add_force(p)
    add_backend(p, "the episodes")
    add_model_options(p)
    p.set_defaults(func=evaluate, kept=kept_nothing)
