"""Where a learned policy loses against the optimum (ours): each decision of its noise-free episode, valued by the
branch and bound from the states before and after it.

Without noise an episode is deterministic, so the value of a state is the least sum of group completions of any
episode continuing from it (the finished groups' own included), ``V``. The policy's episode ends at ``V`` of its
last state, and ``V(s_T) - V(s_0) = sum_t V(s_t+1) - V(s_t)``: each decision's *loss* is what it adds to the best
still reachable, zero for an optimal action, and the losses add up to the episode's distance to the optimum. ``V``
here is the exact teacher's (:class:`~mrta.exact.replan.ExactReplanning`): proven where its search ends within its
budget, else the best schedule it found, an upper bound; a loss between two unproven values can then come out
negative, and the table says how many searches ended.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from mrta.evaluate import Method, episode_seed, scheduler_factory, scheduler_seed
from mrta.exact.replan import REPLAN_NODES, ExactReplanning
from mrta.execution import ExecutionModel
from mrta.instance import Instance
from mrta.parallel import default_workers, parallel_map
from mrta.sim import Assign, MRTAEnv, SetParallelism
from mrta.stats import mean_ci


@dataclass(frozen=True)
class DecisionLoss:
    """One decision of a policy's episode, valued by the exact teacher before and after it."""

    method: str
    robots: int
    groups: int
    instance: int
    step: int
    steps: int
    """The episode's decisions."""
    loss: float
    """``V(after) / V(before) - 1``: what the decision added to the best reachable sum of completions."""
    proven: bool
    """Whether both values are proven (both searches ended within their budget)."""


def _value(env: MRTAEnv, teacher: ExactReplanning, obs) -> tuple[float, bool]:
    """``V`` of the state ``env`` is in (``obs``), on the sum-of-completions scale, and whether it is proven."""
    finished = float(np.nansum(env.group_completion))
    if env.done:
        return finished, True
    teacher.act(obs)
    if teacher.last is None:  # one action only: its value is the next state's
        return np.nan, True
    return finished + teacher.last.objective * env.instance.num_groups, bool(teacher.last.proven)


def episode_losses(method: str, factory: Method, instance: Instance, index: int, model: ExecutionModel,
                   nodes: int = REPLAN_NODES) -> list[DecisionLoss]:  # fmt: skip
    """Every decision of ``factory``'s scheduler in the harness's episode of test index ``index`` (noise seed 0),
    each valued by the exact teacher with ``nodes`` per search."""
    scheduler, teacher = scheduler_factory(factory)(), ExactReplanning(nodes)
    scheduler.reset(instance, scheduler_seed(0, index))
    teacher.reset(instance, 0)
    env = MRTAEnv(instance, model, record_schedule=False)
    obs, _ = env.reset(seed=episode_seed(0, index))
    values = [_value(env, teacher, obs)]
    while not env.done:
        action = scheduler.act(obs)
        if isinstance(action, SetParallelism):
            action = Assign(action.task, obs.robots_for_limit(action.task, action.limit))
        obs, _, _, _, _ = env.step(action)
        values.append(_value(env, teacher, obs))
    # a single-action state takes its successor's value (nan until a searched state or the end follows)
    for t in range(len(values) - 2, -1, -1):
        if np.isnan(values[t][0]):
            values[t] = values[t + 1]
    steps = len(values) - 1
    return [DecisionLoss(method, instance.num_robots, instance.num_groups, index, t, steps,
                         values[t + 1][0] / values[t][0] - 1.0, values[t][1] and values[t + 1][1])
            for t in range(steps)]  # fmt: skip


def _job(job: tuple) -> list[DecisionLoss]:
    return episode_losses(*job)


def decision_losses(methods: Mapping[str, Method], instances: Sequence[Instance], model: ExecutionModel | None = None,
                    nodes: int = REPLAN_NODES, workers: int | None = None) -> list[DecisionLoss]:  # fmt: skip
    """Each method's decision losses on ``instances`` (index ``i`` for instance ``i``) in ``model`` (default: the
    calibrated model without noise; a noisy one is refused, as its episodes are not deterministic)."""
    model = model if model is not None else ExecutionModel().nominal()
    if not model.is_nominal:
        raise ValueError("decision losses are exact only without noise: give a model with noise_std=0 and "
                         "congestion_spread=0")  # fmt: skip
    jobs = [(name, method, instance, index, model, nodes) for name, method in methods.items()
            for index, instance in enumerate(instances)]  # fmt: skip
    return [row for rows in parallel_map(_job, jobs, workers or default_workers()) for row in rows]


def on_benchmark(scale: str, data: Mapping, methods: Mapping[str, Method], instances: int,
                 workers: int | None = None) -> list[DecisionLoss]:  # fmt: skip
    """:func:`decision_losses` on the first ``instances`` test instances at ``scale`` that the benchmark file's
    ``data`` (:func:`mrta.exact.protocol.load`) holds, under its model."""
    from mrta.execution import model_from_dict
    from mrta.generate import instance_set, parse_scale

    indices = sorted(int(r["instance"]) for r in data["instances"])[:instances]
    chosen = instance_set("test", *parse_scale(scale), max(indices) + 1) if indices else []
    rows = decision_losses(methods, chosen, model_from_dict(data["settings"]["model"]), workers=workers)
    return [r for r in rows if r.instance in indices]


PARTS = ("first third", "second third", "last third")
"""The parts of an episode whose decisions' losses are summed apart."""


def loss_summary(rows: Sequence[DecisionLoss]) -> list[dict]:
    """Per scale and method, over the episodes (mean ± 95% CI of each episode's value): the share of decisions
    that lose nothing (within ``1e-9``), the episode's summed loss in % (its distance to the teacher's value at its
    start), and that sum over each third of its decisions; with the share of the values proven."""
    out = []
    for robots, groups, method in dict.fromkeys((r.robots, r.groups, r.method) for r in rows):
        sel = [r for r in rows if (r.robots, r.groups, r.method) == (robots, groups, method)]
        episodes = [[r for r in sel if r.instance == i] for i in sorted({r.instance for r in sel})]
        row: dict = {"scale": f"{robots}x{groups}", "method": method, "episodes": len(episodes),
                     "decisions": len(sel), "proven": float(np.mean([r.proven for r in sel]))}  # fmt: skip
        row["optimal"], row["optimal_ci95"] = mean_ci([np.mean([r.loss <= 1e-9 for r in e]) for e in episodes])
        row["loss_pct"], row["loss_pct_ci95"] = mean_ci([100 * _summed(e) for e in episodes])
        for part, name in enumerate(PARTS):
            third = [[r for r in e if part * r.steps <= 3 * r.step < (part + 1) * r.steps] for e in episodes]
            row[name], row[f"{name}_ci95"] = mean_ci([100 * _summed(e) for e in third])
        out.append(row)
    return out


def loss_markdown(summary: Sequence[dict], command: str, labels: Mapping[str, str]) -> str:
    """The summary as a table (``labels``: each method's, else the replication's), with what it measures."""
    from mrta.replication.methods import label
    from mrta.stats import markdown

    header = ["scale", "method", "episodes", "decisions", "optimal decisions", "loss in all",
              *(f"loss, {part}" for part in PARTS), "values proven"]  # fmt: skip
    cells = [[r["scale"], labels.get(r["method"]) or label(r["method"]), r["episodes"], r["decisions"],
              f"{100 * r['optimal']:.0f}% ± {100 * r['optimal_ci95']:.0f}",
              *(f"{r[k]:+.2f}% ± {r[f'{k}_ci95']:.2f}" for k in ("loss_pct", *PARTS)),
              f"{100 * r['proven']:.0f}%"] for r in summary]  # fmt: skip
    note = (
        f"Without noise, on the exact benchmark's first instances: each decision of the method's episode valued "
        f"by the branch and bound from the states before and after it ({REPLAN_NODES:,} nodes a search). A "
        "decision's loss is how much it raises the least sum of completions still reachable; an optimal decision "
        "loses nothing, and the losses compound to the episode's distance to the value at its start (mean ± 95% "
        "CI over the episodes), also summed over each third of its decisions. Where a search does not end its "
        "value is the best schedule found, an upper bound, so a loss between two such values may be negative."
    )
    return markdown(header, cells) + f"\n\n{note}\n\nMade by: `{command}`\n"


def _summed(decisions: Sequence[DecisionLoss]) -> float:
    """The decisions' losses compounded: ``prod(1 + loss) - 1``, the ratio of the last value to the first."""
    return float(np.prod([1.0 + r.loss for r in decisions]) - 1.0) if decisions else 0.0


__all__ = ["PARTS", "DecisionLoss", "decision_losses", "episode_losses", "loss_markdown", "loss_summary",
           "on_benchmark"]  # fmt: skip
