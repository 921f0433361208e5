"""Why the paper policy gives every task one robot (ours): the coalition sizes every method uses, and a probe of the
policy's robot head (eq. 8's MLP_7) along its own greedy episodes.

:func:`coalition_sizes` counts, from the schedules, how many robots each method puts on a task. :func:`probe`
asks of a checkpoint whether its robot head could use the state at all: how much its inputs vary from state to
state, whether gradients reach its parameters, and what it gives the chosen task (its probabilities over the
feasible ``p`` and the resulting coalition size).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

import numpy as np
import torch

from mrta.evaluate import episode_seed, run_episode, scheduler_seed
from mrta.execution import ExecutionModel
from mrta.generate import instance_set
from mrta.nn.encode import encode_single
from mrta.nn.scheduler import as_dtype
from mrta.nominal import NominalTables
from mrta.schedulers import make_scheduler
from mrta.sim import MRTAEnv, SetParallelism
from mrta.training.checkpoint import load_policy

SIZES = (1, 2, 3, 4)
"""Coalition sizes reported apart; larger ones count as the last."""


def _size_shares(sizes: Sequence[int]) -> dict[str, float]:
    counts = np.bincount(np.minimum(sizes, SIZES[-1]), minlength=SIZES[-1] + 1)[1:]
    shares = {
        f"k={k}" if k < SIZES[-1] else f"k>={k}": float(c / counts.sum()) for k, c in zip(SIZES, counts, strict=True)
    }
    return {**shares, "mean_k": float(np.mean(sizes))}


def coalition_sizes(
    scales: Sequence[tuple[int, int]],
    methods: Mapping[str, object],
    instances: int,
    model: ExecutionModel | None = None,
) -> list[dict]:
    """Per scale and method: the share of tasks given 1, 2, 3 and 4 or more robots, and the mean, over the first
    ``instances`` test instances (noise seed 0, as Table I). ``methods``: registry names or scheduler factories."""
    out = []
    for robots, groups in scales:
        test = instance_set("test", robots, groups, size=instances)
        for label, method in methods.items():
            sizes: list[int] = []
            for index, instance in enumerate(test):
                scheduler = make_scheduler(method) if isinstance(method, str) else method()
                result, _ = run_episode(instance, scheduler, model, episode_seed(0, index), scheduler_seed(0, index))
                sizes += np.bincount([part.task for part in result.schedule], minlength=instance.num_tasks).tolist()
            out.append({"scale": f"{robots}x{groups}", "method": label, **_size_shares(sizes)})
    return out


def probe(checkpoint: str | os.PathLike, scale: tuple[int, int], instances: int = 3) -> dict:
    """The robot head of ``checkpoint`` along its greedy episodes on the first ``instances`` test instances.

    Returns the mean probability of each ``p - busy`` (``extra robots = 1, 2, 3, ...``) for the chosen task, the
    share of decisions where the most likely ``p`` assigns one robot, the relative spread (std / mean absolute
    value, averaged over columns) of the head's inputs across states, and the norm of the gradient of the chosen
    ``p``'s log-probability with respect to the head's parameters (zero would mean no learning signal)."""
    policy, config = load_policy(checkpoint)
    policy = policy.double().eval()
    inputs, extra_probs, grads, one = [], [], [], []
    captured: list[torch.Tensor] = []
    hook = policy.robot_head.register_forward_hook(lambda module, args, output: captured.append(args[0].detach()))
    try:
        for index, instance in enumerate(instance_set("test", *scale, size=instances)):
            env = MRTAEnv(instance, ExecutionModel(), record_schedule=False)
            obs, _ = env.reset(seed=episode_seed(0, index))
            tables = NominalTables.of(instance, obs.model) if config.policy.decision_features else None
            done = False
            while not done:
                batch = as_dtype(encode_single(obs, tables), torch.float64)
                captured.clear()
                policy.zero_grad()
                h, y, z = policy.embed(batch)
                node = int(policy.task_scores(batch, h, y, z).argmax())
                logits = policy.limit_scores(batch, h, y, z, torch.tensor([node]))[0]
                log_p = logits.log_softmax(-1)
                choice = int(log_p.argmax())
                log_p[choice].backward()
                grads.append(float(torch.cat([p.grad.flatten() for p in policy.robot_head.parameters()]).norm()))
                busy = int(batch.group_busy[batch.task_group[node]])
                probs = log_p.detach().exp().numpy()[busy:]  # p = busy + 1, busy + 2, ...
                extra_probs.append(np.pad(probs, (0, max(0, instance.num_robots - len(probs))))[: instance.num_robots])
                one.append(min(obs.num_free, choice + 1 - busy) == 1)
                inputs.append(captured[0][0, 0].numpy())  # the head's input for p = 1 (the context is shared)
                obs, _, done, _, _ = env.step(SetParallelism(int(batch.task_id[node]), choice + 1))
    finally:
        hook.remove()
    rows = np.array(inputs)
    varying = rows.std(axis=0) / np.maximum(np.abs(rows).mean(axis=0), 1e-12)
    mean_probs = np.mean(extra_probs, axis=0)
    return {
        "decisions": len(one),
        "p_minus_busy_probabilities": [round(float(p), 4) for p in mean_probs[:4]],
        "one_robot_share": float(np.mean(one)),
        "input_relative_spread": float(np.median(varying)),
        "constant_inputs": int((varying < 1e-9).sum()),
        "inputs": int(rows.shape[1]),
        "gradient_norm_median": float(np.median(grads)),
    }


def sizes_markdown(rows: Sequence[dict], probes: Mapping[str, dict], labels: Mapping[str, str], command: str) -> str:
    """The coalition-size table, then one line per probed checkpoint."""
    from mrta.stats import markdown

    columns = [k for k in rows[0] if k.startswith("k")]
    cells = [
        [
            r["scale"],
            labels.get(r["method"], r["method"]),
            *(f"{100 * r[c]:.0f}%" for c in columns),
            f"{r['mean_k']:.2f}",
        ]
        for r in rows
    ]
    lines = [
        f"- {name}: over {p['decisions']} greedy decisions, the chosen task's mean probability of 1, 2, 3, 4 robots "
        f"more than its group's busy ones {p['p_minus_busy_probabilities']}; the most likely `p` gives one robot in "
        f"{100 * p['one_robot_share']:.0f}% of them; the head's {p['inputs']} inputs vary from state to state "
        f"(median relative spread {p['input_relative_spread']:.3f}; {p['constant_inputs']} constant, `p` itself among "
        f"them in the probed row `p = 1`); the gradient of the chosen `p`'s log-probability reaches the head "
        f"(median norm {p['gradient_norm_median']:.2g})."
        for name, p in probes.items()
    ]
    note = (
        "Share of the tasks given 1, 2, 3 and 4 or more robots, on the first test instances of each scale (the "
        "calibrated model, Table I's noise), from the schedules. Below, the probe of each policy's robot head "
        "(`mrta.replication.experiments.robot_head.probe`)."
    )
    header = ["scale", "method", *columns, "mean robots per task"]
    return markdown(header, cells) + f"\n\n{note}\n\n" + "\n".join(lines) + f"\n\nMade by: `{command}`\n"
