"""``python -m mrta.exact solve SCALE [SCALE ...]``: the exact-schedule benchmark (:mod:`mrta.exact.protocol`)."""

from __future__ import annotations

import argparse

from mrta.cli import run
from mrta.cli.options import Parser, UsageError, integer
from mrta.exact.solve import SolverSettings


def solve(args: argparse.Namespace) -> int:
    from mrta.exact.protocol import solve_set
    from mrta.generate import parse_scale

    for scale in args.scales:
        try:
            parse_scale(scale)
        except ValueError as exc:
            raise UsageError(f"solve: {exc}") from None
    settings = SolverSettings(nodes=args.nodes)
    for scale in args.scales:
        try:
            path = solve_set(scale, args.out, settings, count=args.count)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        print(f"wrote {path}")
    return 0


def kept(args: argparse.Namespace) -> str:
    return f"every instance solved so far is kept in {args.out}; run the same command again to resume"


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="python -m mrta.exact", description="Exact schedules of the noise-free problem.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p = sub.add_parser("solve", help="solve a scale's test instances under the protocol, resuming its file")
    p.add_argument("scales", nargs="+", metavar="SCALE", help="scales, e.g. 3x3 4x4 (ROBOTSxGROUPS)")
    p.add_argument("--out", default="results/exact", help="folder of the SCALE.json files (default %(default)s)")
    p.add_argument("--nodes", type=integer(1), default=SolverSettings().nodes,
                   help="the search's node budget per instance (default %(default)s)")  # fmt: skip
    p.add_argument("--count", type=integer(1), default=None, help="instances per scale (default: the benchmark's)")
    p.set_defaults(func=solve, kept=kept)
    return parser


if __name__ == "__main__":
    run(build_parser)
