"""``mrta solve``: the exact search and its bounds on a user's own instance (:mod:`mrta.exact`); ``mrta exact
solve|hindsight|penalized|colgen SCALE [SCALE ...]``: the benchmark files of the exact schedules, the hindsight
bounds, plain and penalized, and the column-generation bound (:mod:`mrta.exact.protocol`); ``mrta exact sweep``:
the search checked against brute force (:mod:`mrta.exact.brute`).

Noise-free by default (the problem itself); with ``--hindsight --seed S``, episode ``S`` of the execution model
with its draws known in advance (a bound on every scheduler in that episode). The best schedule can be written
as an actions file that ``mrta run --replay`` plays back.
"""

from __future__ import annotations

import argparse
import json

from mrta.cli.options import (
    SEED,
    UsageError,
    add_force,
    add_model_options,
    integer,
    kept_nothing,
    model_from_args,
    output,
    write_gantt,
)

SOLVE_MAX_GROUPS = 12
"""The most groups the search takes: its bound's program runs over every subset of the open groups."""
SOLVE_MAX_TASKS = 200
"""The most tasks the search takes (its trees grow as the tasks' orders; beyond, it proves nothing)."""
ACTIONS_FORMAT = "mrta-actions"


def _write_actions(out, actions, about: dict, replace: bool) -> None:
    from mrta.files import atomic_write_text

    data = {"format": ACTIONS_FORMAT, **about, "actions": [list(a) for a in actions]}
    atomic_write_text(out.target, json.dumps(data, indent=1) + "\n", replace)


def read_actions(path: str) -> list[tuple[int, int]]:
    """The ``(task, robots)`` actions of an actions file (one line naming the file and the problem otherwise)."""
    from mrta.files import read_bounded

    try:
        data = json.loads(read_bounded(path, 64 * 2**20))
    except (OSError, ValueError) as exc:
        raise UsageError(f"--replay {path}: not a readable actions file ({exc})") from None
    actions = data.get("actions") if isinstance(data, dict) and data.get("format") == ACTIONS_FORMAT else None
    if not isinstance(actions, list) or not all(
        isinstance(a, list) and len(a) == 2 and all(type(x) is int for x in a) for a in actions
    ):
        raise UsageError(f"--replay {path}: not an {ACTIONS_FORMAT} file (a list of [task, robots] actions)")
    return [(a[0], a[1]) for a in actions]


def solve(args: argparse.Namespace) -> int:
    from mrta.exact.solve import SolverSettings, hindsight, play
    from mrta.exact.solve import solve as solve_instance
    from mrta.instance import load_instance

    if args.seed is not None and not args.hindsight:
        raise UsageError("--seed needs --hindsight (noise-free, there is one episode)")
    gantt_out = output(args, "--gantt", [args.instance])
    actions_out = output(args, "--schedule-out", [args.instance, args.gantt])
    if gantt_out is not None:
        from mrta.cli.options import check_image_path

        check_image_path("--gantt", args.gantt)
    instance = load_instance(args.instance)
    if instance.num_groups > SOLVE_MAX_GROUPS or instance.num_tasks > SOLVE_MAX_TASKS:
        raise UsageError(
            f"--instance {args.instance}: {instance.num_groups} groups and {instance.num_tasks} tasks; the exact "
            f"search takes at most {SOLVE_MAX_GROUPS} groups and {SOLVE_MAX_TASKS} tasks (mrta bound gives bounds "
            "at any size)"
        )
    model = model_from_args(args)
    settings = SolverSettings(nodes=args.nodes, rollout=not args.no_rollout, colgen_rounds=args.colgen_rounds)
    seed = args.seed if args.seed is not None else 0
    if args.hindsight:
        found = hindsight(instance, model, seed, settings)
        objective, bound, nodes, seconds, root = found.value, found.bound, found.nodes, found.seconds, found.colgen
        status = "optimal" if found.proven else "feasible"
        actions = found.actions
    else:
        model = model.nominal()
        result = solve_instance(instance, model, settings)
        objective, bound, nodes, seconds, root = (
            result.objective,
            result.bound,
            result.nodes,
            result.seconds,
            result.colgen,
        )
        status, actions = result.status, result.actions
    what = f"episode {seed} in hindsight (its draws known)" if args.hindsight else "noise-free"
    print(f"instance            {args.instance} ({instance.num_robots} robots, {instance.num_groups} groups, "
          f"{instance.num_tasks} tasks), {what}")  # fmt: skip
    print(f"status              {status}")
    print(f"objective           {objective:.1f}  (the best schedule's average group completion)")
    print(f"bound               {bound:.1f}  (a proven lower bound)")
    print(f"gap                 {100 * (objective - bound) / objective:.2f}%")
    cg = "not computed" if root is None else f"{root.bound:.1f} ({root.rounds} rounds, {root.seconds:.1f} s)"
    print(f"column generation   {cg}")
    print(f"nodes               {nodes:,}")
    print(f"seconds             {seconds:.1f}")
    if actions_out is not None:
        about = {"instance": args.instance, "objective": objective, "hindsight": bool(args.hindsight), "seed": seed}
        _write_actions(actions_out, actions, about, replace=args.force)
        print(f"{actions_out.wrote()} (mrta run --instance {args.instance} --replay {args.schedule_out}"
              f"{' --seed ' + str(seed) if args.hindsight else ' --noise-std 0'})")  # fmt: skip
    if gantt_out is not None:
        played = play(instance, model, actions, seed)
        write_gantt(played, instance, f"{status}: average completion {objective:.0f}", gantt_out, args.force)
    return 0


def add_solve(sub) -> None:
    p = sub.add_parser("solve", help="the exact search and its bounds on one instance (noise-free, or in hindsight)")
    p.add_argument("--instance", required=True, help="instance file (JSON)")
    p.add_argument("--nodes", type=integer(1), default=200_000,
                   help="the search's budget of nodes (default %(default)s; the benchmark's: 8,000,000 at 3x3, "
                        "else 2,000,000)")  # fmt: skip
    p.add_argument("--colgen-rounds", type=integer(0), default=300,
                   help="pricing rounds of the column-generation bound (0: none; default %(default)s)")  # fmt: skip
    p.add_argument("--no-rollout", action="store_true", help="leave the rollout search out of the incumbents")
    p.add_argument("--hindsight", action="store_true", help="solve one noisy episode with its draws known")
    p.add_argument("--seed", type=SEED, default=None, help="the episode's noise seed, with --hindsight (default 0)")
    p.add_argument("--gantt", help="write the best schedule's Gantt chart to this image file")
    p.add_argument(
        "--schedule-out", metavar="FILE", help="write the best schedule's actions (JSON) for mrta run --replay"
    )
    add_force(p)
    add_model_options(p)
    p.set_defaults(func=solve, kept=kept_nothing)


def _each_scale(args: argparse.Namespace, solve_one, hindsight: bool = False) -> int:
    """``solve_one(scale, settings) -> path`` for every scale, each checked first (one line if one is wrong);
    ``hindsight``: under the hindsight benchmarks' budgets."""
    from mrta.exact.protocol import HINDSIGHT_NODES, NODES, settings_for
    from mrta.generate import parse_scale

    for scale in args.scales:
        try:
            parse_scale(scale)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
    for scale in args.scales:
        try:
            path = solve_one(scale, settings_for(scale, args.nodes, HINDSIGHT_NODES if hindsight else NODES))
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        print(f"wrote {path}")
    return 0


def solve_benchmark(args: argparse.Namespace) -> int:
    from mrta.exact.protocol import solve_set

    return _each_scale(
        args, lambda scale, settings: solve_set(scale, args.out, settings, count=args.count, workers=args.workers)
    )


def hindsight_benchmark(args: argparse.Namespace) -> int:
    from mrta.exact.protocol import hindsight_set

    return _each_scale(
        args,
        lambda scale, settings: hindsight_set(
            scale, args.out, settings, count=args.count, seeds=args.seeds, workers=args.workers
        ),
        hindsight=True,
    )


def penalized_benchmark(args: argparse.Namespace) -> int:
    from mrta.exact.penalty import PenaltyWeights
    from mrta.exact.protocol import hindsight_set

    weights = PenaltyWeights(args.end_weight, args.work_weight, args.decisions, args.alone)
    return _each_scale(
        args,
        lambda scale, settings: hindsight_set(
            scale, args.out, settings, count=args.count, seeds=args.seeds, workers=args.workers, weights=weights
        ),
        hindsight=True,
    )


def colgen_benchmark(args: argparse.Namespace) -> int:
    from mrta.exact.protocol import colgen_set

    return _each_scale(args, lambda scale, settings: colgen_set(scale, args.out, settings, count=args.count,
                                                                exact_states=args.exact_states))  # fmt: skip


def sweep(args: argparse.Namespace) -> int:
    from mrta.exact.brute import sweep as run_sweep

    data = run_sweep(args.count, args.file)
    print(f"wrote {args.file}: {data['summary']}")
    return 0


def add_exact(sub) -> None:
    exact = sub.add_parser("exact", help="the exact benchmark's files: solve, hindsight, colgen SCALE...; sweep")
    commands = exact.add_subparsers(dest="benchmark", required=True, metavar="BENCHMARK")
    benchmarks = {
        "solve": (solve_benchmark, "solve a scale's noise-free test instances under the protocol, resuming SCALE.json"),
        "hindsight": (
            hindsight_benchmark,
            "search a scale's noisy episodes with their draws known, resuming hindsight_SCALE.json",
        ),
        "penalized": (
            penalized_benchmark,
            "the same episodes searched with each action charged for its draws' luck, resuming penalized_SCALE.json",
        ),
        "colgen": (
            colgen_benchmark,
            "the column-generation bound alone of a scale's test instances, resuming colgen_SCALE.json",
        ),
    }
    for name, (func, what) in benchmarks.items():
        p = commands.add_parser(name, help=what)
        p.add_argument("scales", nargs="+", metavar="SCALE", help="scales, e.g. 3x3 4x4 (ROBOTSxGROUPS)")
        p.add_argument("--out", default="results/exact", help="folder of the benchmark files (default %(default)s)")
        p.add_argument("--nodes", type=integer(1), default=None,
                       help="the search's node budget per instance or episode (default: the protocol's budget "
                            "at the scale, mrta.exact.protocol.settings_for)")  # fmt: skip
        p.add_argument("--count", type=integer(1), default=None, help="instances per scale (default: the benchmark's)")
        p.add_argument("--workers", type=integer(1), default=None,
                       help="instances solved at once (default: 1; MRTA_BACKEND=ray: the cluster's CPUs)")  # fmt: skip
        if name in ("hindsight", "penalized"):
            p.add_argument("--seeds", type=integer(1), default=None,
                           help="episodes per instance (default: the benchmark's)")  # fmt: skip
        if name == "colgen":
            p.add_argument("--exact-states", type=integer(0), default=0,
                           help="price each group exactly (every DAG edge, at most m robots a tick) with up to this "
                                "many states a tick, into colgen_exact_SCALE.json (default 0: the relaxation "
                                "alone)")  # fmt: skip
        if name == "penalized":
            p.add_argument(
                "--end-weight",
                type=float,
                default=1.0,
                help="charge per unit of a task's last part's work below its mean (default %(default)s)",
            )
            p.add_argument(
                "--work-weight",
                type=float,
                default=0.0,
                help="charge per unit of robot-time below its mean (default %(default)s)",
            )
            p.add_argument(
                "--decisions",
                type=integer(0),
                default=None,
                help="charge only each episode's first this many decisions (default: all)",
            )
            p.add_argument("--alone", action="store_true",
                           help="charge a task only when it is its group's only activity as it starts")  # fmt: skip
        p.set_defaults(
            func=func, kept=lambda args: f"every instance solved so far is kept in {args.out}; run it again to resume"
        )
    p = commands.add_parser("sweep", help="check the search and its bounds against brute force, resuming FILE")
    p.add_argument("--count", type=integer(1), default=1000, help="cases (default %(default)s)")
    p.add_argument("--file", default="results/exact/sweep.json", help="the sweep's file (default %(default)s)")
    p.set_defaults(func=sweep, kept=lambda args: f"every case checked so far is kept in {args.file}")
