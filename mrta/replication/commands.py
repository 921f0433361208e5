"""``python -m mrta.replication``: the replication's own commands, beside the library's ``mrta`` command.

* ``train GROUP|RUN ...``: the registry's runs (:mod:`.runs`) into their checkpoints, each after the run it
  continues, resuming where each stopped (the Makefile's train targets);
* ``calibrate``: the fit of the simulator's unstated parameters to Table I's baselines (:mod:`.calibrate`);
* ``execute NOTEBOOK OUT``: one notebook through papermill with only the parameters it declares (the Makefile's
  notebook targets);
* ``check-notebooks DIR``: the executed notebooks in ``DIR`` show their figures and no stray warning
  (:mod:`.notebook_check`; ``make test`` runs it on the quick path).

They run under the ``mrta`` command's rules (:func:`mrta.cli.main`): every option checked before anything runs, a
refusal in one line naming the option or file (exit status 2), an interrupt in one line saying what was kept
(130).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mrta.cli.options import (
    COUNT,
    WORKERS,
    Parser,
    UsageError,
    add_backend,
    add_force,
    add_threads,
    kept_nothing,
    output,
    set_threads,
    use_backend,
)

PROG = "python -m mrta.replication"


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog=PROG, description="The replication's commands, beside the library's mrta command.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    add_train(sub)
    add_calibrate(sub)
    add_check_notebooks(sub)
    add_execute(sub)
    add_dependencies(sub)
    return parser


def train(args: argparse.Namespace) -> int:
    from mrta.replication.checkpoints import plan  # torch: not for the notebooks' execute
    from mrta.training.plan import train_plan

    try:
        planned = plan(args.runs)
    except KeyError as exc:
        raise UsageError(f"train {exc.args[0]}") from None
    set_threads(args.threads)
    train_plan(planned, backend=args.backend)
    return 0


def add_train(sub) -> None:
    from mrta.replication.runs import GROUPS, RUNS

    p = sub.add_parser(
        "train",
        help="train (or continue) the registry's runs into results/checkpoints",
        description="Train the registry's runs (mrta.replication.runs) into results/checkpoints, each after the run "
        "it continues, resuming where each stopped; a run whose checkpoint holds other settings is refused.",
    )
    p.add_argument(
        "runs",
        nargs="+",
        metavar="RUN",
        help=f"groups ({', '.join(GROUPS)}) or runs by name ({len(RUNS)}: 5x5, extended/20x20, dagger/5x5-ppo, ...)",
    )
    add_threads(p)
    add_backend(p, "the runs (all submitted at once, each after the run it continues)")
    p.set_defaults(func=train, kept=kept_checkpoints)


def kept_checkpoints(args: argparse.Namespace) -> str:
    return "each checkpoint holds its completed iterations (written atomically after each one); run again to continue"


def calibrate(args: argparse.Namespace) -> int:
    use_backend(args)
    from mrta.replication.experiments.calibrate import calibrate, write_result

    out = output(args, "--out")  # before the fit, which takes minutes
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


def add_calibrate(sub) -> None:
    p = sub.add_parser("calibrate", help="fit the unstated simulator parameters to Table I's baseline columns")
    p.add_argument(
        "--grid-instances", type=COUNT, default=10, help="instances per scale in the grid stage (default %(default)s)"
    )
    p.add_argument(
        "--refine-instances",
        type=COUNT,
        default=50,
        help="instances per scale in the Nelder-Mead stage (default %(default)s)",
    )
    p.add_argument("--max-evaluations", type=COUNT, default=120, help="Nelder-Mead budget (default %(default)s)")
    p.add_argument("--workers", type=WORKERS, default=None, help="processes (default: one per core)")
    p.add_argument("--out", default="results/calibration.json", help="the fit's JSON file (default %(default)s)")
    add_force(p)
    add_backend(p, "the grid's and the refinement's episodes")
    p.set_defaults(func=calibrate, kept=kept_nothing)


def check_notebooks(args: argparse.Namespace) -> int:
    from mrta.replication.notebook_check import check

    executed = Path(args.executed)
    if not executed.is_dir():
        raise UsageError(f"check-notebooks {executed}: not a folder of executed notebooks")
    found = check(executed)
    for line in found:
        print(line)
    if not found:
        print(f"{executed}: every executed notebook shows its figures, with no error or stray warning")
    return 1 if found else 0


def add_check_notebooks(sub) -> None:
    p = sub.add_parser("check-notebooks", help="the executed notebooks show their figures and no stray warning")
    p.add_argument("executed", metavar="DIR", help="the folder of executed notebooks (.quick or results)")
    p.set_defaults(func=check_notebooks, kept=kept_nothing)


def notebook_parameters(notebook: str | Path, given: dict) -> dict:
    """The ones of ``given`` that ``notebook`` declares in its ``parameters`` cell: a notebook is passed only what
    it reads, so that its injected cell says what it ran with."""
    import papermill

    declared = papermill.inspect_notebook(str(notebook))
    return {name: value for name, value in given.items() if name in declared}


def _papermill_value(text: str):
    """A ``-p`` value read as papermill's command reads one: none, a boolean, an integer, a float, else the text."""
    named = {"None": None, "none": None, "null": None, "True": True, "true": True, "False": False, "false": False}
    if text in named:
        return named[text]
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def execute(args: argparse.Namespace) -> int:
    import papermill
    import yaml

    notebook = Path(args.notebook)
    if not notebook.is_file():
        raise UsageError(f"execute {notebook}: no such notebook")
    given: dict = {}
    for text in args.yaml or []:
        try:
            found = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise UsageError(f"-y {text[:40]!r}: not YAML ({exc.__class__.__name__})") from None
        if not isinstance(found, dict):
            raise UsageError(f"-y {text[:40]!r}: not a mapping of parameters")
        given.update(found)
    for name, value in args.parameter or []:
        given[name] = _papermill_value(value)
    parameters = notebook_parameters(notebook, given)
    try:
        papermill.execute_notebook(str(notebook), args.out, parameters=parameters, cwd=args.cwd, progress_bar=False)
    except papermill.PapermillExecutionError as exc:
        print(exc)
        return 1
    return 0


def add_execute(sub) -> None:
    p = sub.add_parser("execute", help="run one notebook with only the parameters it declares (papermill)")
    p.add_argument("notebook", metavar="NOTEBOOK", help="the notebook (notebooks/X.ipynb)")
    p.add_argument("out", metavar="OUT", help="the executed notebook to write")
    p.add_argument("-p", dest="parameter", nargs=2, action="append", metavar=("NAME", "VALUE"),
                   help="a parameter, as papermill's -p")  # fmt: skip
    p.add_argument("-y", dest="yaml", action="append", metavar="YAML", help="parameters as YAML, as papermill's -y")
    p.add_argument("--cwd", default=".", help="the folder the notebook runs in (default %(default)s)")
    p.set_defaults(func=execute, kept=kept_nothing)


def dependencies(args: argparse.Namespace) -> int:
    from mrta.replication.artifacts import makefile_rules

    print(makefile_rules(), end="")
    return 0


def add_dependencies(sub) -> None:
    p = sub.add_parser(
        "dependencies", help="the Makefile's order of the notebooks, from the manifest (notebooks/dependencies.mk)"
    )
    p.set_defaults(func=dependencies, kept=kept_nothing)


def main(argv: list[str] | None = None) -> int:
    from mrta.cli import main as run_command

    return run_command(argv, build=build_parser)
