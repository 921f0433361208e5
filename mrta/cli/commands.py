"""The commands other than ``train`` and ``evaluate``: generate, run, methods, bound, calibrate, bench.

Each command is a function ``args -> exit status`` and an ``add_*`` that declares its options
(every one with its help and default). Every check happens before anything runs or is written.
"""

from __future__ import annotations

import argparse

from mrta.cli.options import (
    COUNT,
    SEED,
    UsageError,
    add_backend,
    add_force,
    add_model_options,
    add_threads,
    check_image_path,
    check_scale,
    integer,
    kept_nothing,
    model_from_args,
    number,
    output,
    refuse_repeated_files,
    scale_size,
    use_backend,
    write_gantt,
)

GANTT_MAX_ROBOTS = 500
"""The most robots a Gantt chart draws (one row each; a taller figure does not fit in memory)."""


def generate(args: argparse.Namespace) -> int:
    from mrta.generate import GeneratorConfig, generate_instance
    from mrta.instance import save_instance

    out = output(args, "--out")
    check_scale(args.robots, args.groups)
    config = GeneratorConfig(edge_probability=args.edge_probability)
    instance = generate_instance(args.robots, args.groups, args.seed, config)
    save_instance(instance, out.target, replace=args.force)
    print(f"{out.wrote()}: {instance.num_robots} robots, {instance.num_groups} groups, {instance.num_tasks} tasks")
    return 0


def import_file(args: argparse.Namespace) -> int:
    from mrta.formats import read_project_file
    from mrta.instance import InstanceError, save_instance

    out = output(args, "--out", [args.file])
    try:
        instance = read_project_file(args.file, args.robots, args.format, args.workload_per_period)
    except InstanceError as exc:
        raise UsageError(str(exc)) from None
    save_instance(instance, out.target, replace=args.force)
    sizes = sorted(g.num_tasks for g in instance.groups)
    groups = f"{instance.num_groups} group{'s' * (instance.num_groups > 1)}"
    print(f"{out.wrote()}: {instance.num_robots} robots, {groups} of {sizes[0]} to {sizes[-1]} tasks; the resources, "
          "other modes and release dates are dropped (docs/library.md)")  # fmt: skip
    return 0


def add_import(sub) -> None:
    from mrta.formats import FORMATS, WORKLOAD_PER_PERIOD

    p = sub.add_parser("import", help="write the instance of a PSPLIB, Patterson or MPLIB file (one group per project)")
    p.add_argument("file", help="the project-scheduling file")
    p.add_argument("--robots", type=scale_size(), required=True, help="robots of the instance (the files have none)")
    p.add_argument("--format", choices=tuple(FORMATS), default=None,
                   help="the file's format (default: the one its ending names, .sm .mm: psplib, .rcp: patterson, "
                        ".rcmp: mplib)")  # fmt: skip
    p.add_argument("--workload-per-period", type=number(0.0, strict=True), default=WORKLOAD_PER_PERIOD,
                   help="a task's workload per period of its activity's duration (default %(default)g)")  # fmt: skip
    p.add_argument("--out", required=True, help="instance file to write (JSON)")
    add_force(p)
    p.set_defaults(func=import_file, kept=kept_nothing)


def add_generate(sub) -> None:
    from mrta.generate import GeneratorConfig

    p = sub.add_parser("generate", help="write a random instance in the paper's setting")
    p.add_argument("--robots", type=scale_size(), required=True, help="robots of the instance")
    p.add_argument("--groups", type=scale_size(), required=True, help="task groups of the instance")
    p.add_argument("--seed", type=SEED, default=0, help="the generator's seed (default %(default)s)")
    p.add_argument(
        "--edge-probability",
        type=number(0.0, high=1.0),
        default=GeneratorConfig().edge_probability,
        help="probability of each extra precedence edge (default %(default)s)",
    )
    p.add_argument("--out", required=True, help="instance file to write (JSON)")
    add_force(p)
    p.set_defaults(func=generate, kept=kept_nothing)


def run(args: argparse.Namespace) -> int:
    from mrta.evaluate import run_episode
    from mrta.instance import load_instance
    from mrta.schedulers import make_scheduler

    if args.checkpoint and args.method:
        raise UsageError("--method and --checkpoint exclude each other (a checkpoint schedules with its policy)")
    if (args.sample or args.best_of) and not args.checkpoint:
        option = "--sample" if args.sample else "--best-of"
        raise UsageError(f"{option} needs --checkpoint (only a learned policy samples its actions)")
    if args.sample and args.best_of:
        raise UsageError("--sample and --best-of exclude each other (the search plays the greedy policy too)")
    if args.replay and (args.method or args.checkpoint):
        raise UsageError("--replay excludes --method and --checkpoint (the file's actions are the schedule)")
    gantt_out = output(args, "--gantt", [args.instance, args.checkpoint])
    schedule_out = output(args, "--schedule-out", [args.instance, args.checkpoint, args.gantt])
    if schedule_out is not None and schedule_out.path.suffix.lower() not in (".csv", ".json"):
        raise UsageError(f"--schedule-out {args.schedule_out}: give a .csv or a .json file name")
    if gantt_out is not None:
        check_image_path("--gantt", args.gantt)
    instance = load_instance(args.instance)
    if gantt_out is not None and instance.num_robots > GANTT_MAX_ROBOTS:
        raise UsageError(
            f"--gantt: a chart has one row per robot, and {args.instance} has {instance.num_robots} robots "
            f"(at most {GANTT_MAX_ROBOTS})"
        )
    model = model_from_args(args)
    if args.replay:
        return _replay(args, instance, model, schedule_out, gantt_out)
    if args.checkpoint:
        from mrta.training.checkpoint import PolicySchedulerFactory

        name = f"policy ({args.checkpoint})"
        scheduler = PolicySchedulerFactory(args.checkpoint, name, greedy=not args.sample, threads=args.threads,
                                           samples=args.best_of or 0)()  # fmt: skip
    else:
        scheduler = make_scheduler(args.method or "mininterfere")
    from mrta import warmup

    warmup.load(announce=True)  # before the clock starts: the decision times never count compilation
    result, times = run_episode(instance, scheduler, model, seed=args.seed)
    return _report(args, instance, model, result, scheduler.name, schedule_out, gantt_out, times.mean())


def _replay(args: argparse.Namespace, instance, model, schedule_out, gantt_out) -> int:
    """``mrta run --replay FILE``: the actions ``mrta solve --schedule-out`` wrote, played in episode ``--seed``."""
    from mrta.cli.exact import read_actions
    from mrta.exact.solve import play

    actions = read_actions(args.replay)
    try:
        result = play(instance, model, actions, args.seed)
    except ValueError as exc:
        raise UsageError(f"--replay {args.replay}: {exc} (another instance or model?)") from None
    return _report(args, instance, model, result, f"replay of {args.replay}", schedule_out, gantt_out)


def _report(args, instance, model, result, method: str, schedule_out, gantt_out,
            decision_seconds: float | None = None) -> int:  # fmt: skip
    """What ``mrta run`` prints of an episode, and its schedule and chart where asked."""
    print(f"method              {method}")
    # Said because a noisy episode's value is not comparable with mrta solve's noise-free objective and bound.
    print(f"episode             {'noise-free' if model.is_nominal else f'seed {args.seed} of the noisy model'}")
    print(f"average completion  {result.average_completion:.1f}")
    print(f"makespan            {result.makespan:.1f}")
    print(f"decisions           {result.decisions}")
    if decision_seconds is not None:
        print(f"mean decision time  {decision_seconds * 1e3:.3f} ms")
    if schedule_out is not None:
        _write_schedule(result.schedule, schedule_out, replace=args.force)
        print(schedule_out.wrote())
    if gantt_out is not None:
        write_gantt(result, instance, f"{method}: average completion {result.average_completion:.0f}", gantt_out,
                    args.force)  # fmt: skip
    return 0


def _write_schedule(schedule, out, replace: bool) -> None:
    """The schedule, one row per robot's part of a task (robot, task, group, transfer_start, work_start, end): a
    CSV table, or a JSON list of objects."""
    import json

    from mrta.files import atomic_write_text
    from mrta.stats import table_csv

    parts = [part._asdict() for part in schedule]
    if out.path.suffix.lower() == ".json":
        atomic_write_text(out.target, json.dumps(parts, indent=1) + "\n", replace)
    else:
        atomic_write_text(out.target, table_csv(parts), replace)


def add_run(sub) -> None:
    from mrta.schedulers import SCHEDULERS

    p = sub.add_parser("run", help="schedule one instance with one method")
    p.add_argument("--instance", required=True, help="instance file (JSON)")
    p.add_argument("--method", choices=sorted(SCHEDULERS), help="a registered scheduler (default: mininterfere)")
    p.add_argument("--checkpoint", help="schedule with the trained policy of this checkpoint instead of a --method")
    p.add_argument("--sample", action="store_true", help="sample the policy's actions instead of greedy decoding")
    p.add_argument("--best-of", type=COUNT, metavar="K",
                   help="search over the policy: at each decision, the first action of the best of the greedy episode "
                        "and K sampled ones on the noise-free copy (tenths of a second per decision)")  # fmt: skip
    p.add_argument("--replay", metavar="FILE", help="play the actions of this file (mrta solve --schedule-out)")
    p.add_argument("--seed", type=SEED, default=0, help="seed of the execution noise (default %(default)s)")
    p.add_argument("--gantt", help="write the schedule's Gantt chart to this image file (.png, .svg, .pdf, ...)")
    p.add_argument(
        "--schedule-out",
        metavar="FILE",
        help="write the schedule, one row per robot's part of a task, to this .csv or .json file",
    )
    add_force(p)
    add_threads(p)
    add_model_options(p)
    p.set_defaults(func=run, kept=kept_nothing)


def methods(args: argparse.Namespace) -> int:
    from mrta.schedulers import SCHEDULERS, describe, origin

    width = max(map(len, SCHEDULERS))
    for name in SCHEDULERS:
        print(f"{name:<{width}}  {'[' + origin(name) + ']':<8} {describe(name)}")
    print(f"{'(policy)':<{width}}  {'[paper]':<8} the learned policy: mrta run --checkpoint PATH")
    return 0


def add_methods(sub) -> None:
    p = sub.add_parser("methods", help="list every registered scheduler with its one-line description")
    p.set_defaults(func=methods, kept=kept_nothing)


def _bound_one(job: tuple) -> list:
    """The bounds of one instance file: the closed form, CP-SAT's and the column generation's where asked (a job
    of :func:`bound`, through :func:`mrta.bounds.bound`)."""
    from mrta.bounds import bound

    instance, model, time_limit, workers, deterministic, rounds = job
    bounds = [bound(instance, model, "closed-form")]
    if time_limit > 0:
        bounds.append(bound(instance, model, "cp-sat", time_limit=time_limit, workers=workers,
                            deterministic=deterministic))  # fmt: skip
    if rounds > 0:
        import contextlib

        # Event-driven decisions, or too long a horizon: the column generation does not apply, and is left out.
        with contextlib.suppress(ValueError):
            bounds.append(bound(instance, model, "colgen", rounds=rounds))
    return bounds


def bound(args: argparse.Namespace) -> int:
    from mrta.bounds import check_cpsat_size
    from mrta.instance import load_instance
    from mrta.parallel import backend_name, parallel_map

    use_backend(args)
    model = model_from_args(args).nominal()
    refuse_repeated_files("--instance", args.instance)
    instances = [load_instance(path) for path in args.instance]  # every file checked before any bound
    for path, instance in zip(args.instance, instances, strict=True):
        if args.time_limit > 0:
            try:
                check_cpsat_size(instance)
            except ValueError as exc:
                raise UsageError(f"--instance {path}: {exc}; --time-limit 0 gives the closed form alone") from None
    jobs = [(instance, model, args.time_limit, args.workers, not args.wall_time, args.colgen_rounds)
            for instance in instances]  # fmt: skip
    # Locally one instance after another (CP-SAT's --workers are its parallelism); on Ray, every file at once.
    results = parallel_map(_bound_one, jobs, len(jobs) if backend_name() == "ray" else 1)
    print(f"{'method':<13}{'lower bound':>13}{'status':>12}{'relaxation':>12}{'seconds':>9}  instance")
    for path, bounds in zip(args.instance, results, strict=True):
        for b in bounds:
            relaxation = "-" if b.relaxation_schedule is None else f"{b.relaxation_schedule:.1f}"
            print(f"{b.method:<13}{b.value:>13.1f}{b.status:>12}{relaxation:>12}{b.seconds:>9.2f}  {path}")
        best = max(bounds, key=lambda b: b.value)  # every line is a proven bound: the largest holds
        print(f"{'best':<13}{best.value:>13.1f}{best.method:>12}{'-':>12}{'':>9}  {path}")
    print(
        "Lower bounds on the average group completion time without noise (mrta run --noise-std 0 to compare). "
        "'relaxation': the relaxation's best schedule, an upper bound on the relaxation only, not on the problem."
    )
    return 0


def add_bound(sub) -> None:
    from mrta.bounds import CPSAT_MAX_WORKERS

    p = sub.add_parser("bound", help="lower bounds on an instance's average completion time (noise-free)")
    p.add_argument("--instance", nargs="+", required=True, help="instance files (JSON)")
    p.add_argument(
        "--time-limit",
        type=number(0.0),
        default=2.0,
        help="CP-SAT time limit per instance, in CP-SAT's deterministic seconds (0: closed form only; "
        "default %(default)s)",
    )
    p.add_argument("--wall-time", action="store_true", help="read --time-limit as wall seconds (not reproducible)")
    p.add_argument("--colgen-rounds", type=integer(0), default=300,
                   help="pricing rounds of the column-generation bound, the tightest (0: none; default %(default)s; "
                        "periodic decisions only)")  # fmt: skip
    p.add_argument(
        "--workers",
        type=integer(1, CPSAT_MAX_WORKERS),
        default=1,
        help=f"CP-SAT search workers, 1 to {CPSAT_MAX_WORKERS} (default %(default)s)",
    )
    add_backend(p, "the instances' bounds")
    add_model_options(p)
    p.set_defaults(func=bound, kept=kept_nothing)


def bench(args: argparse.Namespace) -> int:
    from mrta.bench import main as bench_main

    return bench_main(repeats=args.repeats)


def add_bench(sub) -> None:
    p = sub.add_parser("bench", help="simulator speed against the project's targets")
    p.add_argument("--repeats", type=COUNT, default=30, help="timed repeats of each case (default %(default)s)")
    p.set_defaults(func=bench, kept=kept_nothing)
