"""The CLI's shared parts: one-line errors, option types within the library's limits, the execution-model
options, and the output rule applied to every file a command writes."""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

from mrta.files import Output, OutputError, check_output
from mrta.seeding import MAX_SEED


class UsageError(ValueError):
    """A bad option or combination of options; the message names the option."""


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``mrta run: error: argument --seed: ... (see mrta run --help)``."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


# ------------------------------------------------------------------ option types


def integer(low: int, high: int | None = None) -> Callable[[str], int]:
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


def number(low: float | None = None, strict: bool = False, high: float | None = None) -> Callable[[str], float]:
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


COUNT = integer(1)
SEED = integer(0, MAX_SEED)
MAX_THREADS = 256
"""The most torch threads or worker processes an option accepts (far more than any machine has cores)."""
THREADS = integer(1, MAX_THREADS)
WORKERS = integer(1, MAX_THREADS)
USL_FIELDS = ("alpha", "beta", "rate")


def model_options() -> dict[str, tuple[str, Callable[[str], float]]]:
    """The numeric execution-model options, by field (``alpha``, ``beta`` and ``rate`` are the USL's), each
    parsed within the range :class:`~mrta.execution.ExecutionModel` accepts."""
    from mrta.execution import CONGESTION_SPREAD_LIMIT, TIME_LIMIT, USL_LIMITS

    def usl(name: str) -> Callable[[str], float]:
        low, high = USL_LIMITS[name]
        return number(low, high=high)

    time = number(0.0, high=TIME_LIMIT)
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
            number(0.0, high=CONGESTION_SPREAD_LIMIT),
        ),
    }


def add_model_options(parser: argparse.ArgumentParser, base: str = "the calibrated profile") -> None:
    from mrta.execution import ExecutionModel

    d = ExecutionModel()
    options = model_options()
    defaults = {f: getattr(d.duration, f) if f in USL_FIELDS else getattr(d, f) for f in options}
    g = parser.add_argument_group(f"execution model (left out: {base}, see README)")
    for name, (meaning, kind) in options.items():
        g.add_argument(f"--{name.replace('_', '-')}", type=kind, help=f"{meaning} (calibrated: {defaults[name]:g})")
    g.add_argument("--release", choices=["robot", "coalition"], help=f"when robots are freed (calibrated: {d.release})")


def model_from_args(args: argparse.Namespace, base=None):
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


def output(args: argparse.Namespace, option: str, inputs: Sequence[str | None] = ()) -> Output | None:
    """The command's output file of ``option`` (``--out``, ``--gantt``), checked by the rule of
    :mod:`mrta.files` before any work starts, or ``None`` when the option was not given."""
    path = getattr(args, option.lstrip("-").replace("-", "_"))
    if path is None:
        return None
    try:
        return check_output(path, option, [p for p in inputs if p], force=getattr(args, "force", False))
    except OutputError as exc:
        raise UsageError(str(exc)) from None


def check_scale(robots: int, groups: int) -> None:
    from mrta.generate import check_scale

    try:
        check_scale(robots, groups)
    except ValueError as exc:
        raise UsageError(f"--robots {robots} --groups {groups}: {exc}") from None


def set_threads(threads: int) -> None:
    """One intra-op thread by default: the graphs are tiny, and extra threads only contend on a busy machine."""
    import torch

    torch.set_num_threads(threads)


def check_image_path(option: str, path: str) -> None:
    """An image format matplotlib writes (the output rule has already refused a directory)."""
    from matplotlib.figure import Figure

    target = Path(path)
    formats = Figure().canvas.get_supported_filetypes()
    suffix = target.suffix.lstrip(".").lower()
    if suffix not in formats:
        raise UsageError(
            f"{option} {path}: unsupported image format {target.suffix or '(no extension)'!r} "
            f"(use one of {', '.join('.' + f for f in sorted(formats))})"
        )


def refuse_repeated_files(option: str, paths: list[str]) -> None:
    """The same file twice (by any name) would count its episodes twice and shrink the CI."""
    seen: dict[str, str] = {}
    for path in paths:
        key = os.path.realpath(path)
        if key in seen:
            raise UsageError(f"{option} {path}: given more than once (also as {seen[key]})")
        seen[key] = path


def add_threads(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--threads", type=THREADS, default=1, help=f"torch intra-op threads, 1 to {MAX_THREADS} (default %(default)s)"
    )


def add_force(p: argparse.ArgumentParser, *aliases: str, help: str = "replace an existing output file") -> None:
    p.add_argument("--force", *aliases, dest="force", action="store_true", help=help)


def kept_nothing(args: argparse.Namespace) -> str:
    out = getattr(args, "out", None)
    if not out:
        return "nothing was written"
    return (
        f"nothing was written ({out} is as it was)"
        if Path(out).exists()
        else f"nothing was written ({out} was not made)"
    )


def add_backend(p: argparse.ArgumentParser, what: str = "the jobs") -> None:
    p.add_argument(
        "--backend",
        choices=["local", "ray"],
        help=f"where {what} run: local processes, or Ray (RAY_ADDRESS's cluster, else a local Ray instance); "
        "default: MRTA_BACKEND, else local",
    )


def use_backend(args: argparse.Namespace) -> None:
    """A ``--backend`` given holds for the whole command (every map inside it reads ``MRTA_BACKEND``)."""
    if getattr(args, "backend", None):
        os.environ["MRTA_BACKEND"] = args.backend


def scale_size():
    """The parser of ``--robots`` and ``--groups``: 1 to the instance format's most robots."""
    from mrta.instance import MAX_ROBOTS

    return integer(1, MAX_ROBOTS)


def write_gantt(result, instance, title: str, out, replace: bool) -> None:
    """``result``'s Gantt chart into the checked output ``out``."""
    import matplotlib

    matplotlib.use("Agg")  # a file is written; no screen is assumed
    from mrta.plots import gantt, save_figure

    chart = gantt(result.schedule, instance.num_robots, title=title)
    save_figure(chart, out.target, close=True, replace=replace)
    print(out.wrote())
