"""``python -m mrta.exact solve|hindsight|colgen SCALE [SCALE ...]``: the exact-schedule, hindsight and
column-generation benchmarks (:mod:`mrta.exact.protocol`); ``python -m mrta.exact sweep``: the search checked
against brute force (:mod:`mrta.exact.brute`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from mrta.cli import run
from mrta.cli.options import Parser, UsageError, integer


def _each_scale(args: argparse.Namespace, solve_one) -> int:
    """``solve_one(scale, settings) -> path`` for every scale, each checked first (one line if one is wrong)."""
    from mrta.exact.protocol import settings_for
    from mrta.generate import parse_scale

    for scale in args.scales:
        try:
            parse_scale(scale)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
    for scale in args.scales:
        try:
            path: Path = solve_one(scale, settings_for(scale, args.nodes))
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        print(f"wrote {path}")
    return 0


def solve(args: argparse.Namespace) -> int:
    from mrta.exact.protocol import solve_set

    return _each_scale(
        args, lambda scale, settings: solve_set(scale, args.out, settings, count=args.count, workers=args.workers)
    )


def hindsight(args: argparse.Namespace) -> int:
    from mrta.exact.protocol import hindsight_set

    return _each_scale(
        args,
        lambda scale, settings: hindsight_set(
            scale, args.out, settings, count=args.count, seeds=args.seeds, workers=args.workers
        ),
    )


def colgen(args: argparse.Namespace) -> int:
    from mrta.exact.protocol import colgen_set

    return _each_scale(args, lambda scale, settings: colgen_set(scale, args.out, settings, count=args.count))


def sweep(args: argparse.Namespace) -> int:
    from mrta.exact.brute import sweep as run_sweep

    data = run_sweep(args.count, args.file)
    print(f"wrote {args.file}: {data['summary']}")
    return 0


def kept(args: argparse.Namespace) -> str:
    return f"every instance solved so far is kept in {args.out}; run the same command again to resume"


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="python -m mrta.exact", description="Exact schedules of the noise-free problem.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    commands = {
        "solve": (solve, "solve a scale's noise-free test instances under the protocol, resuming SCALE.json"),
        "hindsight": (
            hindsight,
            "search a scale's noisy episodes with their draws known, resuming hindsight_SCALE.json",
        ),
        "colgen": (colgen, "the column-generation bound alone of a scale's test instances, resuming colgen_SCALE.json"),
    }
    for name, (func, what) in commands.items():
        p = sub.add_parser(name, help=what)
        p.add_argument("scales", nargs="+", metavar="SCALE", help="scales, e.g. 3x3 4x4 (ROBOTSxGROUPS)")
        p.add_argument("--out", default="results/exact", help="folder of the benchmark files (default %(default)s)")
        p.add_argument("--nodes", type=integer(1), default=None,
                       help="the search's node budget per instance or episode (default: the protocol's budget "
                            "at the scale, mrta.exact.protocol.settings_for)")  # fmt: skip
        p.add_argument("--count", type=integer(1), default=None, help="instances per scale (default: the benchmark's)")
        p.add_argument("--workers", type=integer(1), default=None,
                       help="instances solved at once (default: 1; MRTA_BACKEND=ray: the cluster's CPUs)")  # fmt: skip
        if name == "hindsight":
            p.add_argument("--seeds", type=integer(1), default=None,
                           help="episodes per instance (default: the benchmark's)")  # fmt: skip
        p.set_defaults(func=func, kept=kept)
    p = sub.add_parser("sweep", help="check the search and its bounds against brute force on tiny cases, resuming FILE")
    p.add_argument("--count", type=integer(1), default=1000, help="cases (default %(default)s)")
    p.add_argument("--file", default="results/exact/sweep.json", help="the sweep's file (default %(default)s)")
    p.set_defaults(func=sweep, kept=lambda args: f"every case checked so far is kept in {args.file}")
    return parser


if __name__ == "__main__":
    run(build_parser)
