"""The ``mrta`` command line: generate, import, run, evaluate, train, methods, bound, solve, exact, bench.

Every option is checked before anything runs or is written; a bad option, file or
combination is one line on stderr naming it (exit status 2, no traceback). Ctrl-C
or SIGTERM stops a command in one line that says what was kept (exit status 130).
"""

from __future__ import annotations

# Only light modules here: the package's heavy imports (numpy, scipy, torch) happen inside main, so that a
# Ctrl-C while they load is handled like any other.
import argparse
import os
import signal
import sys
from collections.abc import Callable, Sequence

from mrta.cli.options import Parser, UsageError

__all__ = ["UsageError", "build_parser", "main", "run"]


def build_parser() -> argparse.ArgumentParser:
    from mrta import __version__
    from mrta.cli import commands, evaluation, exact, training

    parser = Parser(prog="mrta", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"mrta {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    commands.add_generate(sub)
    commands.add_import(sub)
    commands.add_run(sub)
    evaluation.add_evaluate(sub)
    training.add_train(sub)
    commands.add_methods(sub)
    commands.add_bound(sub)
    exact.add_solve(sub)
    exact.add_exact(sub)
    commands.add_bench(sub)
    return parser


_interrupted = False
"""Set by the signal handlers: an error raised after an interrupt is that interrupt (an extension interrupted
while it loads, for one, raises ImportError)."""


def _interrupt(signum: int, frame: object) -> None:
    global _interrupted
    _interrupted = True
    raise KeyboardInterrupt  # SIGTERM ends a command like Ctrl-C: cleanly, with the same farewell


def main(argv: Sequence[str] | None = None, build: Callable[[], argparse.ArgumentParser] = build_parser) -> int:
    """The command: its exit status (0; 2 for a refusal or an error, in one line; 130 when interrupted). ``build``
    makes its parser (another command, the replication's, runs under the same rules)."""
    global _interrupted
    _interrupted = False
    # First of all, so that an interrupt while the package loads is handled too. An ignored SIGINT (a job started
    # in the background) stays ignored.
    previous = {signal.SIGTERM: signal.signal(signal.SIGTERM, _interrupt)}
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        previous[signal.SIGINT] = signal.signal(signal.SIGINT, _interrupt)
    command, prog = None, "mrta"
    try:
        parser = build()
        prog = parser.prog
        args = parser.parse_args(argv)
        command = args
        return args.func(args)
    except BaseException as exc:
        name = f"{prog} {command.command}" if command is not None else prog
        if isinstance(exc, KeyboardInterrupt) or (_interrupted and isinstance(exc, Exception)):
            kept = command.kept(command) if command is not None else "nothing was written"
            print(f"{name}: interrupted; {kept}", file=sys.stderr)
            return 130
        if isinstance(exc, SystemExit) or not isinstance(exc, Exception | MemoryError):
            raise
        if isinstance(exc, MemoryError):
            print(f"{name}: error: out of memory; nothing was written", file=sys.stderr)
            return 2
        from mrta.parallel import WorkerDied  # here: the module loads multiprocessing, which main need not wait for

        if isinstance(exc, UsageError | ValueError | OSError | WorkerDied):  # InstanceError, CheckpointError, ...
            print(f"{name}: error: {exc}", file=sys.stderr)
            return 2
        raise
    finally:
        if "mrta.cluster" in sys.modules:  # a local Ray instance started by this command ends with it
            sys.modules["mrta.cluster"].shutdown()
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def run(build: Callable[[], argparse.ArgumentParser] = build_parser) -> None:
    """The ``mrta`` console script: :func:`main`, then exit with its status. After an interrupt, exit at once:
    an interrupt inside an extension module's code can leave CPython set to kill itself with SIGINT at exit,
    whatever the status."""
    code = main(build=build)
    sys.stdout.flush()
    sys.stderr.flush()
    if code == 130:
        os._exit(130)
    sys.exit(code)
