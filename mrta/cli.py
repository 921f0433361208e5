"""The ``mrta`` command line: generate, run, evaluate, bench."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import fields, replace

from mrta.execution import ExecutionModel
from mrta.instance import InstanceError


def _model_options(parser: argparse.ArgumentParser) -> None:
    d = ExecutionModel()
    u = d.duration
    g = parser.add_argument_group("execution model (defaults: the calibrated profile, see README)")
    g.add_argument("--alpha", type=float, default=u.alpha, help="USL contention (default %(default)s)")
    g.add_argument("--beta", type=float, default=u.beta, help="USL crosstalk (default %(default)s)")
    g.add_argument("--rate", type=float, default=u.rate, help="workload per robot per time unit (default %(default)s)")
    g.add_argument("--noise-std", type=float, default=d.noise_std, help="the paper's mu (default %(default)s)")
    g.add_argument("--transfer-time", type=float, default=d.transfer_time, help="between groups (default %(default)s)")
    g.add_argument(
        "--depot-transfer-time", type=float, default=d.depot_transfer_time, help="from the depot (default %(default)s)"
    )
    g.add_argument(
        "--release",
        choices=["robot", "coalition"],
        default=d.release,
        help="when robots are freed (default %(default)s)",
    )
    g.add_argument(
        "--decision-interval",
        type=float,
        default=d.decision_interval,
        help="period of the decision epochs, 0 for event-driven (default %(default)s)",
    )
    g.add_argument(
        "--congestion-spread",
        type=float,
        default=d.congestion_spread,
        help="log-std of the hidden per-task congestion factor (default %(default)s)",
    )


def _model(args: argparse.Namespace) -> ExecutionModel:
    return ExecutionModel.with_usl(
        args.alpha,
        args.beta,
        args.rate,
        noise_std=args.noise_std,
        transfer_time=args.transfer_time,
        depot_transfer_time=args.depot_transfer_time,
        release=args.release,
        congestion_spread=args.congestion_spread,
        decision_interval=args.decision_interval,
    )


def _generate(args: argparse.Namespace) -> int:
    from mrta.generate import GeneratorConfig, generate_instance
    from mrta.instance import save_instance

    config = GeneratorConfig(edge_probability=args.edge_probability)
    instance = generate_instance(args.robots, args.groups, args.seed, config)
    save_instance(instance, args.out)
    print(f"wrote {args.out}: {instance.num_robots} robots, {instance.num_groups} groups, {instance.num_tasks} tasks")
    return 0


def _run(args: argparse.Namespace) -> int:
    from mrta.evaluate import run_episode
    from mrta.instance import load_instance
    from mrta.schedulers import make_scheduler

    instance = load_instance(args.instance)
    if args.checkpoint:
        from mrta.nn.policy import PolicyScheduler
        from mrta.train import load_policy

        policy, _ = load_policy(args.checkpoint)
        scheduler = PolicyScheduler(policy, greedy=not args.sample, name=f"policy ({args.checkpoint})")
    else:
        scheduler = make_scheduler(args.method)
    result, times = run_episode(instance, scheduler, _model(args), seed=args.seed)
    print(f"method              {scheduler.name}")
    print(f"average completion  {result.average_completion:.1f}")
    print(f"makespan            {result.makespan:.1f}")
    print(f"decisions           {result.decisions}")
    print(f"mean decision time  {times.mean() * 1e3:.3f} ms")
    if args.gantt:
        from mrta.plots import gantt, save_figure

        title = f"{scheduler.name}: average completion {result.average_completion:.0f}"
        save_figure(gantt(result.schedule, instance.num_robots, title=title), args.gantt)
        print(f"wrote {args.gantt}")
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from mrta.evaluate import evaluate, summarize, write_csv
    from mrta.generate import instance_set
    from mrta.instance import load_instance

    if args.instance:
        instances = [load_instance(p) for p in args.instance]
    else:
        instances = instance_set(args.set, args.robots, args.groups, args.instances)
    rows = evaluate(args.methods, instances, _model(args), seeds=args.seeds, workers=args.workers)
    print(f"{'method':<14}{'robots':>7}{'groups':>7}{'episodes':>9}{'mean':>12}{'95% CI':>10}{'ms/decision':>13}")
    for s in summarize(rows):
        print(
            f"{s.method:<14}{s.robots:>7}{s.groups:>7}{s.episodes:>9}{s.mean:>12.1f}{s.ci95:>10.1f}"
            f"{s.mean_decision_ms:>13.3f}"
        )
    if args.out:
        write_csv(rows, args.out)
        print(f"wrote {args.out}")
    return 0


def _train(args: argparse.Namespace) -> int:
    from mrta.execution import model_to_dict
    from mrta.train import PRESETS, TrainConfig, train

    if args.preset is not None and args.preset not in PRESETS:
        raise ValueError(f"unknown preset {args.preset!r}; the presets are {', '.join(PRESETS)}")
    if args.preset is None and (args.robots is None or args.groups is None):
        raise ValueError("train needs --robots and --groups, or a --preset")
    base = PRESETS[args.preset] if args.preset else TrainConfig()
    # The TrainConfig fields that have a flag of their own name; the policy and the model come from their flags below.
    given = {f.name: getattr(args, f.name) for f in fields(TrainConfig) if getattr(args, f.name, None) is not None}
    policy = replace(
        base.policy,
        embed_channels=args.embed or base.policy.embed_channels,
        hidden_channels=args.hidden or base.policy.hidden_channels,
        message_norm=base.policy.message_norm and not args.no_message_norm,
    )
    config = replace(base, **given, policy=policy, model=model_to_dict(_model(args)))
    state = train(config, args.out, resume=args.resume)
    print(f"{state.iteration} iterations; best validation average completion {state.best_validation:.1f}")
    print(f"wrote {args.out}")
    return 0


def _calibrate(args: argparse.Namespace) -> int:
    from mrta.calibrate import calibrate, write_result

    result = calibrate(
        grid_instances=args.grid_instances,
        refine_instances=args.refine_instances,
        max_evaluations=args.max_evaluations,
        workers=args.workers,
    )
    write_result(result, args.out)
    best = result.best
    print(f"best loss (RMS log ratio over 12 cells): {best.loss:.4f}")
    print(f"profile: {best.profile}")
    for method, errors in best.relative_errors().items():
        print(f"  {method:<13}" + "  ".join(f"{100 * e:+6.1f}%" for e in errors))
    print(f"wrote {args.out}")
    return 0


def _bench(args: argparse.Namespace) -> int:
    from mrta.bench import main as bench_main

    return bench_main(repeats=args.repeats)


def build_parser() -> argparse.ArgumentParser:
    from mrta.generate import GeneratorConfig
    from mrta.schedulers import SCHEDULERS

    parser = argparse.ArgumentParser(prog="mrta", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("generate", help="write a random instance in the paper's setting")
    p.add_argument("--robots", type=int, required=True)
    p.add_argument("--groups", type=int, required=True)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--edge-probability", type=float, default=GeneratorConfig().edge_probability)
    p.add_argument("--out", required=True, help="instance file to write (JSON)")
    p.set_defaults(func=_generate)

    p = sub.add_parser("run", help="schedule one instance with one method")
    p.add_argument("--instance", required=True, help="instance file (JSON)")
    p.add_argument("--method", choices=sorted(SCHEDULERS), default="mininterfere")
    p.add_argument("--checkpoint", help="schedule with the trained policy of this checkpoint instead of --method")
    p.add_argument("--sample", action="store_true", help="sample the policy's actions instead of greedy decoding")
    p.add_argument("--seed", type=int, default=0, help="seed of the execution noise")
    p.add_argument("--gantt", help="write the schedule's Gantt chart to this image file")
    _model_options(p)
    p.set_defaults(func=_run)

    p = sub.add_parser("evaluate", help="compare methods on instance files or a named instance set")
    p.add_argument("--methods", nargs="+", choices=sorted(SCHEDULERS), default=sorted(SCHEDULERS))
    p.add_argument("--instance", nargs="+", help="instance files (default: a named generated set)")
    p.add_argument("--set", choices=["test", "validation"], default="test")
    p.add_argument("--robots", type=int, default=5)
    p.add_argument("--groups", type=int, default=5)
    p.add_argument("--instances", type=int, default=50)
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--out", help="write the tidy per-episode table to this CSV file")
    _model_options(p)
    p.set_defaults(func=_evaluate)

    p = sub.add_parser(
        "train",
        help="train the policy with REINFORCE (checkpoints every iteration)",
        description="Options left out take the --preset's value, or else mrta.train.TrainConfig's default.",
    )
    p.add_argument("--preset", help="the settings of a shipped checkpoint, named by its scale (e.g. 20x20)")
    p.add_argument("--robots", type=int)
    p.add_argument("--groups", type=int)
    p.add_argument("--iterations", type=int)
    p.add_argument("--rollouts", type=int, help="episodes per iteration (the baseline's sample)")
    p.add_argument("--validate-every", type=int)
    p.add_argument(
        "--imitation-iterations",
        type=int,
        help="warm start: clone --imitation-expert for this many iterations first (default 0: pure REINFORCE)",
    )
    p.add_argument("--imitation-expert", choices=sorted(SCHEDULERS))
    p.add_argument("--embed", type=int, help="embedding size")
    p.add_argument("--hidden", type=int, help="hidden width of every MLP")
    p.add_argument(
        "--no-message-norm",
        action="store_true",
        help="the paper's task level literally, without normalizing successors' embeddings (see README)",
    )
    p.add_argument("--seed", type=int)
    p.add_argument("--out", required=True, help="checkpoint file; its log (.csv) and config (.config.json) go beside")
    p.add_argument("--resume", action="store_true", help="continue the run in --out exactly where it stopped")
    _model_options(p)
    p.set_defaults(func=_train)

    p = sub.add_parser("calibrate", help="fit the unstated simulator parameters to Table I's baseline columns")
    p.add_argument("--grid-instances", type=int, default=10, help="instances per scale in the grid stage")
    p.add_argument("--refine-instances", type=int, default=50, help="instances per scale in the Nelder-Mead stage")
    p.add_argument("--max-evaluations", type=int, default=120, help="Nelder-Mead budget")
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--out", default="results/calibration.json")
    p.set_defaults(func=_calibrate)

    p = sub.add_parser("bench", help="simulator speed against the project's targets")
    p.add_argument("--repeats", type=int, default=30)
    p.set_defaults(func=_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (InstanceError, ValueError, OSError) as exc:
        print(f"mrta: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
