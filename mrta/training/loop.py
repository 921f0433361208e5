"""REINFORCE training of the scheduling policy (paper Section IV-E), readable top to bottom.

Each iteration draws a fresh instance from a seeded stream, runs ``rollouts``
episodes of it in lockstep (one batched forward per step, no gradients), and
updates the policy with REINFORCE:

* **Return**: the undiscounted reward-to-go of eq. 1 (minus the group-time integral
  still ahead). Every episode of an instance makes exactly one decision per task,
  so the rollouts align step by step.
* **Baseline**: the mean reward-to-go of the ``rollouts`` episodes at the same
  step. All rollouts of an iteration share one noise seed (common random numbers),
  so the advantage measures the policy's choices, not the noise. Advantages are
  divided by their standard deviation over the iteration.
* **Entropy bonus**: each head's entropy over log(number of its choices), weighted
  by a coefficient that decays linearly from ``entropy_start`` to ``entropy_end``.
* **Update**: Adam at the paper's learning rate 1e-3, gradient norm clipped; the
  loss re-scores every stored state of the iteration in one batched pass.
* **Warm start** (an addition to the paper, off by default): the first
  ``imitation_iterations`` iterations clone a heuristic's decisions by maximum
  likelihood, written as the paper's ``(task, p)`` actions; REINFORCE and its
  entropy schedule start after them.

Every random draw derives from ``seed`` and the iteration number (instance, noise,
sampling), so ``--resume`` continues exactly as an uninterrupted run would. The
greedy policy is validated every ``validate_every`` iterations on a fixed
validation set (disjoint from the test sets); the best weights are kept.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from mrta.evaluate import evaluate
from mrta.files import atomic_write_text
from mrta.generate import instance_set
from mrta.instance import Instance
from mrta.nn.encode import collate
from mrta.nn.policy import SchedulingPolicy, UnstartedEmbeddings
from mrta.nn.scheduler import PolicyScheduler
from mrta.training.checkpoint import (
    RunLocked,
    TrainingState,
    check_outputs,
    config_path,
    copy_state,
    log_path,
    write_log,
)
from mrta.training.config import TrainConfig
from mrta.training.experience import (
    Rollouts,
    experience_of,
    experience_on_workers,
    summary,
    training_instance,
)


def update_loss(
    policy: SchedulingPolicy,
    config: TrainConfig,
    iteration: int,
    batch,
    rollouts: Rollouts,
    imitating: bool,
    instance: Instance,
) -> tuple[torch.Tensor, torch.Tensor, float]:
    """The loss of one gradient step on an iteration's experience, its mean normalized entropy and weight.

    Every state is of ``instance``, so the network reads them through its :class:`UnstartedEmbeddings`, computed
    here with gradients: the same function as the full pass over every state's graph (tested equal), with the
    unstarted tasks' embeddings computed once instead of once per state.

    Imitation: the negative log-likelihood of the expert's actions. Otherwise the policy-gradient loss with
    the per-step mean baseline and the entropy bonus: REINFORCE's ``-A log pi`` with one update epoch, PPO's
    clipped surrogate ``-min(r A, clip(r, 1 - eps, 1 + eps) A)`` with more (``r = pi / pi_old``; on the first
    epoch ``r = 1`` and both have the same gradient)."""
    view = UnstartedEmbeddings(policy, instance).view(batch)
    decision = policy.decide(view, task_choice=rollouts.task_choice, limit_choice=rollouts.limit_choice)
    entropy = decision.normalized_entropy().mean()
    if imitating:  # soft labels (DAgger with a temperature) are rows weighted by their advantage; hard ones weigh 1
        if config.imitation_temperature > 0:
            weight = rollouts.advantage
            return -(weight * decision.log_prob).sum() / weight.sum(), entropy, 0.0
        return -decision.log_prob.mean(), entropy, 0.0
    weight = entropy_weight(config, iteration - config.imitation_iterations)
    advantage = rollouts.advantage
    if config.update_epochs == 1:
        surrogate = advantage * decision.log_prob
    else:
        ratio = torch.exp(decision.log_prob - rollouts.old_log_prob)
        clipped = ratio.clamp(1.0 - config.clip_ratio, 1.0 + config.clip_ratio)
        surrogate = torch.minimum(ratio * advantage, clipped * advantage)
    return -surrogate.mean() - weight * entropy, entropy, weight


def _phase(config: TrainConfig) -> str:
    return {"self": "self_labeling", "search": "expert_iteration"}.get(config.imitation_states, "imitation")


def entropy_weight(config: TrainConfig, iteration: int) -> float:
    frac = min(1.0, iteration / max(1, config.entropy_decay_iterations))
    return config.entropy_start + frac * (config.entropy_end - config.entropy_start)


def validate(policy: SchedulingPolicy, config: TrainConfig, instances: list[Instance]) -> float:
    """Mean average completion time of the greedy policy on the validation set (noise seed 0)."""
    rows = evaluate({"policy": lambda: PolicyScheduler(policy)}, instances, config.model, workers=1)
    return float(np.mean([r.average_completion for r in rows]))


class TrainingDiverged(ValueError):
    """An update made the weights non-finite; the checkpoint keeps the iterations before it."""


def _loss(policy, config, iteration, experience, batches, imitating) -> tuple[torch.Tensor, torch.Tensor, float]:
    """:func:`update_loss` over every instance's experience: the mean over all their states (for one instance,
    exactly its loss)."""
    parts = [
        update_loss(policy, config, iteration, batch, rollouts, imitating, instance)
        for (instance, rollouts), batch in zip(experience, batches, strict=True)
    ]
    if len(parts) == 1:
        return parts[0]
    sizes = [len(rollouts.states) for _, rollouts in experience]
    total = sum(sizes)
    loss = sum(n * part[0] for n, part in zip(sizes, parts, strict=True)) / total
    entropy = sum(n * part[1] for n, part in zip(sizes, parts, strict=True)) / total
    return loss, entropy, parts[0][2]


def train(
    config: TrainConfig,
    out: str | Path,
    resume: bool = False,
    progress: bool = True,
    stop_after: int | None = None,
    overwrite: bool = False,
) -> TrainingState:
    """Train (or, with ``resume``, continue training) and checkpoint to ``out`` after every iteration.

    An existing ``out`` is continued with ``resume``, replaced with ``overwrite``, and otherwise refused,
    before anything is written (:func:`check_outputs`); while the run lasts it holds a lock beside ``out``
    (``.NAME.pt.lock``), so a second run into the same file is refused (:class:`RunLocked`) instead of
    racing it. The log and config are written with the first checkpoint, so a run stopped before its first
    iteration leaves nothing (its lock file is removed then, while still held). ``stop_after`` ends this call
    after that many iterations (the run stays resumable). Deterministic kernels are used throughout: several CPU
    accumulation kernels of the backward pass otherwise sum in a thread-dependent order, and resumed runs would
    drift by rounding."""
    from filelock import FileLock, Timeout

    out = Path(out)
    check_outputs(out, resume, overwrite)
    lock_path = out.parent / f".{out.name}.lock"
    lock = FileLock(lock_path, timeout=0)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        lock.acquire()
    except Timeout:
        raise RunLocked(
            f"{out}: another training run is writing it now; wait for it, or train to another file"
        ) from None
    previous = torch.are_deterministic_algorithms_enabled()
    torch.use_deterministic_algorithms(True)
    try:
        return _train(config, out, resume, progress, stop_after)
    finally:
        torch.use_deterministic_algorithms(previous)
        if not out.exists():  # refused before its first checkpoint: it leaves nothing, its lock file included
            lock_path.unlink(missing_ok=True)
        lock.release()


def _train(config: TrainConfig, out: Path, resume: bool, progress: bool, stop_after: int | None) -> TrainingState:
    if resume and out.exists():
        state = TrainingState.load(out)
        state.config.iterations = max(config.iterations, state.iteration)  # a resumed run may be extended
    else:
        state = TrainingState.fresh(config)
    config = state.config
    validation_set = instance_set("validation", config.robots, config.groups, config.validation_instances)
    start = state.iteration
    end = config.iterations if stop_after is None else min(config.iterations, state.iteration + stop_after)

    bar = tqdm(
        range(state.iteration, end),
        initial=state.iteration,
        total=config.iterations,
        disable=not progress,
        desc=f"train {config.robots}x{config.groups}",
    )
    for iteration in bar:
        started = time.perf_counter()
        imitating = iteration < config.imitation_iterations
        if config.instances_per_iteration == 1:  # the shipped algorithm, in this process
            instance = training_instance(config, iteration)
            experience = [(instance, experience_of(state.policy, config, iteration, 0, instance))]
        else:
            experience = experience_on_workers(state.policy, config, iteration)
        epochs = config.update_epochs  # imitation too: several steps per batch of demonstrations
        batches = [collate(rollouts.states) for _, rollouts in experience]
        for _ in range(epochs):
            loss, entropy, weight = _loss(state.policy, config, iteration, experience, batches, imitating)
            state.optimizer.zero_grad()
            loss.backward()
            grad_norm = torch.nn.utils.clip_grad_norm_(state.policy.parameters(), config.max_grad_norm)
            if torch.isfinite(grad_norm):  # an overflowed gradient cannot be clipped: skip the step (logged as inf)
                state.optimizer.step()
        done = summary(experience)
        if not all(torch.isfinite(p).all() for p in state.policy.parameters()):
            raise TrainingDiverged(
                f"iteration {iteration + 1}: the update made the policy's weights non-finite (is the learning rate "
                f"too large?); {out} keeps the {iteration} iterations before it"
            )
        state.iteration = iteration + 1

        validation = ""
        if state.iteration % config.validate_every == 0 or state.iteration == config.iterations:
            score = validate(state.policy, config, validation_set)
            validation = score
            if score < state.best_validation:
                state.best_validation = score
                state.best_policy = copy_state(state.policy)
        seconds = time.perf_counter() - started
        state.log.append(
            {
                "iteration": state.iteration,
                "train/phase": _phase(config) if imitating else "ppo" if config.update_epochs > 1 else "reinforce",
                "train/mean_return": done.mean_return,
                "train/average_completion": done.average_completion,
                "train/entropy": float(entropy.detach()),
                "train/entropy_weight": weight,
                "train/grad_norm": float(grad_norm),
                "train/loss": float(loss.detach()),
                "validation/average_completion": validation,
                "time/seconds": seconds,
                "time/env_steps_per_second": done.decisions / seconds,
            }
        )
        state.save(out)
        write_log(state.log, log_path(out))
        if iteration == start:  # with the first checkpoint of this call, so that an early stop leaves nothing
            atomic_write_text(config_path(out), json.dumps(config.to_dict(), indent=1) + "\n")
        bar.set_postfix(train=f"{done.average_completion:.0f}", best=f"{state.best_validation:.0f}")
    return state
