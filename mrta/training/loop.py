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
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from mrta import generate
from mrta.evaluate import evaluate
from mrta.execution import ExecutionModel
from mrta.files import atomic_write_text
from mrta.generate import instance_set
from mrta.instance import Instance
from mrta.nn.encode import collate, state_fields
from mrta.nn.policy import PolicyScheduler, SchedulingPolicy, UnstartedEmbeddings
from mrta.nominal import NominalTables
from mrta.seeding import derive_seed
from mrta.sim import MRTAEnv, SetParallelism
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


@dataclass
class Rollouts:
    """One iteration's experience: states, the choices made in them, and advantages."""

    states: list[dict]
    """Each decision's :func:`~mrta.nn.encode.state_fields` (what ``collate`` batches)."""
    task_choice: torch.Tensor
    limit_choice: torch.Tensor
    advantage: torch.Tensor
    episode_return: np.ndarray
    average_completion: np.ndarray
    old_log_prob: torch.Tensor | None = None
    """Log-probability of each choice under the policy that made it (``None`` for an expert's)."""


def training_instance(config: TrainConfig, iteration: int) -> Instance:
    return generate.training_instance(config.robots, config.groups, iteration, config.seed)


def nominal_tables(policy: SchedulingPolicy, instance: Instance, model: ExecutionModel) -> NominalTables | None:
    """The tables the policy's encoding needs (``None`` for a policy without decision features)."""
    return NominalTables.of(instance, model) if policy.config.decision_features else None


def collect_rollouts(
    policy: SchedulingPolicy,
    instance: Instance,
    model: ExecutionModel,
    count: int,
    noise_seed: int,
    generator: torch.Generator,
) -> Rollouts:
    """Run ``count`` sampled episodes of ``instance`` in lockstep, one batched forward per step."""
    tables = nominal_tables(policy, instance, model)
    envs = [MRTAEnv(instance, model, record_schedule=False) for _ in range(count)]
    obs = [env.reset(seed=noise_seed)[0] for env in envs]
    states: list[list[dict]] = [[] for _ in envs]
    tasks: list[list[int]] = [[] for _ in envs]
    limits: list[list[int]] = [[] for _ in envs]
    rewards: list[list[float]] = [[] for _ in envs]
    log_probs: list[list[float]] = [[] for _ in envs]
    active = list(range(count))
    with torch.no_grad():
        unstarted = UnstartedEmbeddings(policy, instance)  # the weights stay fixed during the rollouts
    while active:
        encoded = [state_fields(obs[i], tables) for i in active]
        batch = collate(encoded)
        with torch.no_grad():
            decision = policy.decide(unstarted.view(batch), generator=generator)
        dense = (decision.task_node - batch.ptr[:-1]).tolist()
        chosen_log_prob = decision.log_prob.tolist()
        for slot, i in enumerate(active):
            node, limit = int(decision.task_node[slot]), int(decision.limit[slot])
            obs[i], reward, _, _, _ = envs[i].step(SetParallelism(int(batch.task_id[node]), limit))
            states[i].append(encoded[slot])
            tasks[i].append(dense[slot])
            limits[i].append(limit)
            rewards[i].append(reward)
            log_probs[i].append(chosen_log_prob[slot])
        active = [i for i in active if not envs[i].done]

    to_go = [np.cumsum(r[::-1])[::-1] for r in rewards]
    steps = len(to_go[0])
    if any(len(g) != steps for g in to_go):
        raise RuntimeError("rollouts of one instance must make the same number of decisions")
    returns = np.stack(to_go)  # (count, steps)
    advantage = returns - returns.mean(axis=0, keepdims=True)
    advantage = advantage / (advantage.std() + 1e-8)
    return Rollouts(
        states=[s for per_env in states for s in per_env],
        task_choice=torch.tensor([t for per_env in tasks for t in per_env]),
        limit_choice=torch.tensor([p for per_env in limits for p in per_env]),
        advantage=torch.from_numpy(advantage.reshape(-1).astype(np.float32)),
        episode_return=returns[:, 0],
        average_completion=np.array([env.result().average_completion for env in envs]),
        old_log_prob=torch.tensor([lp for per_env in log_probs for lp in per_env]),
    )


def expert_demonstrations(
    expert_name: str,
    instance: Instance,
    model: ExecutionModel,
    count: int,
    noise_seed: int,
    tables: NominalTables | None = None,
) -> Rollouts:
    """``count`` episodes of a heuristic, its ``Assign(task, k)`` written as the paper's ``(task, p = busy + k)``."""
    from mrta.schedulers import make_scheduler

    states, tasks, limits, completion = [], [], [], []
    for episode in range(count):
        expert = make_scheduler(expert_name)
        expert.reset(instance, (noise_seed, episode))
        env = MRTAEnv(instance, model, record_schedule=False)
        obs, _ = env.reset(seed=(noise_seed, episode))
        done = False
        while not done:
            action = expert.act(obs)
            state = state_fields(obs, tables)
            states.append(state)
            tasks.append(int(np.searchsorted(state["task_id"].numpy(), action.task)))
            limits.append(int(obs.group_busy[instance.task_group[action.task]]) + action.robots)
            obs, _, done, _, _ = env.step(action)
        completion.append(env.result().average_completion)
    return Rollouts(
        states=states,
        task_choice=torch.tensor(tasks),
        limit_choice=torch.tensor(limits),
        advantage=torch.ones(len(states)),
        episode_return=-np.array(completion) * instance.num_groups,
        average_completion=np.array(completion),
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
    if imitating:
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


def entropy_weight(config: TrainConfig, iteration: int) -> float:
    frac = min(1.0, iteration / max(1, config.entropy_decay_iterations))
    return config.entropy_start + frac * (config.entropy_end - config.entropy_start)


def validate(policy: SchedulingPolicy, config: TrainConfig, instances: list[Instance]) -> float:
    """Mean average completion time of the greedy policy on the validation set (noise seed 0)."""
    rows = evaluate({"policy": lambda: PolicyScheduler(policy)}, instances, config.model, workers=1)
    return float(np.mean([r.average_completion for r in rows]))


class TrainingDiverged(ValueError):
    """An update made the weights non-finite; the checkpoint keeps the iterations before it."""


def iteration_instance(config: TrainConfig, iteration: int, index: int) -> Instance:
    """Training instance ``index`` of ``iteration`` (index 0 is :func:`training_instance`, the shipped stream)."""
    if index == 0:
        return training_instance(config, iteration)
    return generate.generate_instance(
        config.robots, config.groups, (generate.TRAINING_SEED, config.seed, iteration, index)
    )


def _experience_of(policy: SchedulingPolicy, config: TrainConfig, iteration: int, index: int, instance: Instance):
    """The iteration's experience on one instance: the expert's demonstrations while imitating, else the policy's
    sampled rollouts (index 0 draws from the shipped seeds; the others from their own)."""
    tail = () if index == 0 else (index,)
    noise_seed = derive_seed((config.seed, iteration, 2, *tail))
    if iteration < config.imitation_iterations:
        tables = nominal_tables(policy, instance, config.model)
        return expert_demonstrations(
            config.imitation_expert, instance, config.model, config.rollouts, noise_seed, tables
        )
    generator = torch.Generator().manual_seed(derive_seed((config.seed, iteration, 1, *tail)))
    return collect_rollouts(policy, instance, config.model, config.rollouts, noise_seed, generator)


def _experience_job(job: tuple) -> Rollouts:
    """One instance's experience, where the backend runs it: the weights, sent once per iteration, rebuild the
    policy (the same function as the driver's), so the result does not depend on where it ran."""
    weights, config, iteration, index = job
    torch.set_num_threads(1)
    policy = SchedulingPolicy(config.policy)
    policy.load_state_dict(weights)
    return _experience_of(policy, config, iteration, index, iteration_instance(config, iteration, index))


def _experience_on_workers(policy: SchedulingPolicy, config: TrainConfig, iteration: int) -> list:
    from mrta.parallel import default_workers, parallel_map

    weights = copy_state(policy)
    jobs = [(weights, config, iteration, j) for j in range(config.instances_per_iteration)]
    workers = min(len(jobs), default_workers())
    collected = parallel_map(_experience_job, jobs, workers)
    return [(iteration_instance(config, iteration, j), r) for j, r in enumerate(collected)]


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


def _joined(experience: list) -> Rollouts:
    """The iteration's rollouts as one (for the log): every instance's states, returns and completions."""
    if len(experience) == 1:
        return experience[0][1]
    parts = [rollouts for _, rollouts in experience]
    return Rollouts(
        states=[s for r in parts for s in r.states],
        task_choice=torch.cat([r.task_choice for r in parts]),
        limit_choice=torch.cat([r.limit_choice for r in parts]),
        advantage=torch.cat([r.advantage for r in parts]),
        episode_return=np.concatenate([r.episode_return for r in parts]),
        average_completion=np.concatenate([r.average_completion for r in parts]),
    )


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
    iteration leaves nothing. ``stop_after`` ends this call after that many iterations (the run stays
    resumable). Deterministic kernels are used throughout: several CPU accumulation kernels of the backward
    pass otherwise sum in a thread-dependent order, and resumed runs would drift by rounding."""
    from filelock import FileLock, Timeout

    out = Path(out)
    check_outputs(out, resume, overwrite)
    lock = FileLock(out.parent / f".{out.name}.lock", timeout=0)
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
            experience = [(instance, _experience_of(state.policy, config, iteration, 0, instance))]
        else:
            experience = _experience_on_workers(state.policy, config, iteration)
        epochs = config.update_epochs  # imitation too: several steps per batch of demonstrations
        batches = [collate(rollouts.states) for _, rollouts in experience]
        for _ in range(epochs):
            loss, entropy, weight = _loss(state.policy, config, iteration, experience, batches, imitating)
            state.optimizer.zero_grad()
            loss.backward()
            grad_norm = torch.nn.utils.clip_grad_norm_(state.policy.parameters(), config.max_grad_norm)
            if torch.isfinite(grad_norm):  # an overflowed gradient cannot be clipped: skip the step (logged as inf)
                state.optimizer.step()
        rollouts = _joined(experience)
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
                "train/phase": "imitation" if imitating else "ppo" if config.update_epochs > 1 else "reinforce",
                "train/mean_return": float(rollouts.episode_return.mean()),
                "train/average_completion": float(rollouts.average_completion.mean()),
                "train/entropy": float(entropy.detach()),
                "train/entropy_weight": weight,
                "train/grad_norm": float(grad_norm),
                "train/loss": float(loss.detach()),
                "validation/average_completion": validation,
                "time/seconds": seconds,
                "time/env_steps_per_second": len(rollouts.states) / seconds,
            }
        )
        state.save(out)
        write_log(state.log, log_path(out))
        if iteration == start:  # with the first checkpoint of this call, so that an early stop leaves nothing
            atomic_write_text(config_path(out), json.dumps(config.to_dict(), indent=1) + "\n")
        bar.set_postfix(train=f"{rollouts.average_completion.mean():.0f}", best=f"{state.best_validation:.0f}")
    return state
