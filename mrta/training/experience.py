"""An iteration's experience: the policy's sampled rollouts or an expert's demonstrations, on one instance or on
several at once (``instances_per_iteration``), collected on the backend's workers with the weights sent once.

Every random draw comes from the run's seed, the iteration and the instance's index (index 0 is the shipped
stream), so the experience does not depend on where it was collected.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np
import torch

from mrta import generate
from mrta.execution import ExecutionModel
from mrta.instance import Instance
from mrta.nn.encode import collate, state_fields
from mrta.nn.policy import SchedulingPolicy, UnstartedEmbeddings
from mrta.nominal import NominalTables
from mrta.schedulers import Scheduler
from mrta.seeding import derive_seed
from mrta.sim import Assign, MRTAEnv, Observation, SetParallelism
from mrta.training.checkpoint import copy_state
from mrta.training.config import TrainConfig, expert_factory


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
    played: int | None = None
    """Decisions played to collect it, where more than its states (self-labeling keeps one episode of many)."""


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
    expert: str | None = None,
    labelled: Sequence[Collection[int]] | None = None,
    temperature: float = 0.0,
    greedy_first: bool = False,
) -> Rollouts:
    """Run ``count`` sampled episodes of ``instance`` in lockstep, one batched forward per step.

    With ``expert`` (a registered scheduler's name), DAgger's data: the states the policy visits are labelled
    with the expert's action there (``Rollouts``' choices are the expert's, its advantages ones), while the
    episodes go on with the policy's own sampled actions, so the policy learns the expert's choices in the states
    its own mistakes lead to (Ross et al., 2011). Episode ``i``'s expert is reset with ``(noise_seed, i)``; with
    ``labelled``, only the decisions ``labelled[i]`` (step numbers) of episode ``i`` are labelled and kept (a costly
    expert then labels a sample of the states). With a ``temperature`` above 0 and an expert that scores its
    candidates (:meth:`~mrta.schedulers.rollout.Rollout.scores`), each state is labelled with every candidate,
    weighted by ``softmax(-regret / temperature)`` (regret: the candidate's cost over the best one's, minus 1;
    weights below :data:`MIN_LABEL_WEIGHT` dropped), one row per candidate: near-ties share the label instead of
    the search's arbitrary pick among them. With ``greedy_first``, episode 0 takes the policy's most likely actions
    (the greedy policy's episode), the others are sampled."""
    tables = nominal_tables(policy, instance, model)
    envs = [MRTAEnv(instance, model, record_schedule=False) for _ in range(count)]
    obs = [env.reset(seed=noise_seed)[0] for env in envs]
    experts = [] if expert is None else [_reset_expert(expert, instance, (noise_seed, i)) for i in range(count)]
    kept: list[list[tuple[int, int, int, float]]] = [[] for _ in envs]  # per label: step, task, p, weight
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
        greedy = torch.tensor([greedy_first and i == 0 for i in active])
        with torch.no_grad():
            decision = policy.decide(unstarted.view(batch), greedy=greedy, generator=generator)
        dense = (decision.task_node - batch.ptr[:-1]).tolist()
        chosen_log_prob = decision.log_prob.tolist()
        for slot, i in enumerate(active):
            node, limit = int(decision.task_node[slot]), int(decision.limit[slot])
            step = len(states[i])
            if experts and (labelled is None or step in labelled[i]):
                for action, weight in expert_labels(experts[i], obs[i], temperature):
                    kept[i].append((step, *paper_action(obs[i], encoded[slot], action), weight))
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
    completion = np.array([env.result().average_completion for env in envs])
    if experts:  # the labelled states only, one row per label, its weight as the advantage
        labels = [(states[i][step], task, p, weight) for i in range(count) for step, task, p, weight in kept[i]]
        return Rollouts(
            states=[label[0] for label in labels],
            task_choice=torch.tensor([label[1] for label in labels]),
            limit_choice=torch.tensor([label[2] for label in labels]),
            advantage=torch.tensor([label[3] for label in labels], dtype=torch.float32),
            episode_return=returns[:, 0],
            average_completion=completion,
        )
    advantage = returns - returns.mean(axis=0, keepdims=True)
    advantage = advantage / (advantage.std() + 1e-8)
    return Rollouts(
        states=[s for per_env in states for s in per_env],
        task_choice=torch.tensor([t for per_env in tasks for t in per_env]),
        limit_choice=torch.tensor([p for per_env in limits for p in per_env]),
        advantage=torch.from_numpy(advantage.reshape(-1).astype(np.float32)),
        episode_return=returns[:, 0],
        average_completion=completion,
        old_log_prob=torch.tensor([lp for per_env in log_probs for lp in per_env]),
    )


MIN_LABEL_WEIGHT = 1e-3
"""Soft labels lighter than this are dropped (the others renormalized)."""


def expert_labels(expert: Scheduler, obs: Observation, temperature: float) -> list[tuple[Assign, float]]:
    """The expert's labels in ``obs`` with their weights (summing to 1): its action alone, or with a ``temperature``
    and an expert that scores its candidates, every candidate within reach of the best (see
    :func:`collect_rollouts`)."""
    scores = getattr(expert, "scores", None)
    if temperature <= 0 or scores is None:
        return [(expert.act(obs), 1.0)]
    options, costs = scores(obs)
    if len(options) == 1:
        return [(options[0], 1.0)]
    regret = costs / max(costs.min(), 1e-12) - 1.0
    weight = np.exp(-regret / temperature)
    weight /= weight.sum()
    keep = weight >= MIN_LABEL_WEIGHT
    return [(a, float(w)) for a, w, k in zip(options, weight / weight[keep].sum(), keep, strict=True) if k]


def _reset_expert(name: str, instance: Instance, seed) -> Scheduler:
    expert = expert_factory(name)()
    expert.reset(instance, seed)
    return expert


def paper_action(obs: Observation, state: dict, action: Assign) -> tuple[int, int]:
    """A scheduler's ``Assign(task, k)`` in ``obs`` as the policy's choice: the task's index among the state's
    executable tasks (``state``, its :func:`~mrta.nn.encode.state_fields`) and the paper's parallelism
    ``p = busy + k`` (the group's busy robots and the ``k`` it adds)."""
    task = int(np.searchsorted(state["task_id"].numpy(), action.task))
    return task, int(obs.group_busy[obs.instance.task_group[action.task]]) + action.robots


def expert_demonstrations(
    expert_name: str,
    instance: Instance,
    model: ExecutionModel,
    count: int,
    noise_seed: int,
    tables: NominalTables | None = None,
) -> Rollouts:
    """``count`` episodes of a heuristic, its ``Assign(task, k)`` written as the paper's ``(task, p = busy + k)``."""
    states, tasks, limits, completion = [], [], [], []
    for episode in range(count):
        expert = _reset_expert(expert_name, instance, (noise_seed, episode))
        env = MRTAEnv(instance, model, record_schedule=False)
        obs, _ = env.reset(seed=(noise_seed, episode))
        done = False
        while not done:
            action = expert.act(obs)
            state = state_fields(obs, tables)
            states.append(state)
            task, limit = paper_action(obs, state, action)
            tasks.append(task)
            limits.append(limit)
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


def self_labels(
    policy: SchedulingPolicy,
    instance: Instance,
    model: ExecutionModel,
    count: int,
    noise_seed: int,
    generator: torch.Generator,
    teacher: str | None = None,
) -> Rollouts:
    """Self-labeling (SLIM, Corsini et al. 2024): the best of the policy's episodes, as demonstrations.

    ``count`` episodes of the policy on the nominal copy of ``model`` (no noise, so that "best" is the schedule's
    own merit and not the luck of one noisy episode): the greedy one and ``count - 1`` sampled, in lockstep, one
    batched forward per step. The teacher's episode (a registered scheduler's name) is a candidate too. The one
    with the lowest average completion (ties: the greedy, then the earliest sampled, then the teacher) is
    returned, its decisions as labels (advantages ones), so that the loss is its cross-entropy; its
    ``average_completion`` is every candidate's, the teacher's last."""
    nominal = model.nominal()
    sampled = collect_rollouts(policy, instance, nominal, count, noise_seed, generator, greedy_first=True)
    steps = len(sampled.states) // count  # every episode decides once per task
    best = int(np.argmin(sampled.average_completion))
    rows = slice(best * steps, (best + 1) * steps)
    label = Rollouts(
        states=sampled.states[rows],
        task_choice=sampled.task_choice[rows],
        limit_choice=sampled.limit_choice[rows],
        advantage=torch.ones(steps),
        episode_return=sampled.episode_return,
        average_completion=sampled.average_completion,
        played=count * steps,
    )
    if teacher is None:
        return label
    shown = expert_demonstrations(teacher, instance, nominal, 1, noise_seed, nominal_tables(policy, instance, model))
    completion = np.append(sampled.average_completion, shown.average_completion)
    if shown.average_completion[0] < sampled.average_completion[best]:
        label = shown
    label.episode_return = np.append(sampled.episode_return, shown.episode_return)
    label.average_completion, label.played = completion, (count + 1) * steps
    return label


def search_labels(
    policy: SchedulingPolicy,
    instance: Instance,
    model: ExecutionModel,
    count: int,
    noise_seed: int,
    width: int,
    samples: int,
) -> Rollouts:
    """Expert iteration: ``count`` episodes played by the search over the policy itself
    (:class:`~mrta.nn.search.PolicySearch` with ``width`` and ``samples``) on the nominal copy of ``model``, each
    state labelled with the search's action, so that the policy learns what a search over it finds."""
    from mrta.nn.search import PolicySearch

    nominal = model.nominal()
    tables = nominal_tables(policy, instance, model)
    states, tasks, limits, completion = [], [], [], []
    played = 0
    for episode in range(count):
        search = PolicySearch(policy, width=width, samples=samples, dtype=torch.float32)
        search.reset(instance, (noise_seed, episode))
        env = MRTAEnv(instance, nominal, record_schedule=False)
        obs, _ = env.reset(seed=noise_seed)
        while not env.done:
            action = search.act(obs)
            state = state_fields(obs, tables)
            states.append(state)
            tasks.append(int(np.searchsorted(state["task_id"].numpy(), action.task)))
            limits.append(action.limit)
            obs, _, _, _, _ = env.step(action)
        completion.append(env.result().average_completion)
        played += env.decisions + search.simulated
    return Rollouts(
        states=states,
        task_choice=torch.tensor(tasks),
        limit_choice=torch.tensor(limits),
        advantage=torch.ones(len(states)),
        episode_return=-np.array(completion) * instance.num_groups,
        average_completion=np.array(completion),
        played=played,
    )


def iteration_instance(config: TrainConfig, iteration: int, index: int) -> Instance:
    """Training instance ``index`` of ``iteration`` (index 0 is :func:`training_instance`, the shipped stream)."""
    if index == 0:
        return training_instance(config, iteration)
    return generate.generate_instance(
        config.robots, config.groups, (generate.TRAINING_SEED, config.seed, iteration, index)
    )


def experience_of(policy: SchedulingPolicy, config: TrainConfig, iteration: int, index: int, instance: Instance):
    """The iteration's experience on one instance: while imitating, the expert's demonstrations (or, with
    ``imitation_states="learner"``, the policy's sampled rollouts labelled by the expert: DAgger), else the policy's
    sampled rollouts (index 0 draws from the shipped seeds; the others from their own)."""
    tail = () if index == 0 else (index,)
    noise_seed = derive_seed((config.seed, iteration, 2, *tail))
    imitating = iteration < config.imitation_iterations
    if imitating and config.imitation_states == "self":
        generator = torch.Generator().manual_seed(derive_seed((config.seed, iteration, 1, *tail)))
        teacher = config.imitation_expert if config.self_label_teacher else None
        return self_labels(policy, instance, config.model, config.rollouts, noise_seed, generator, teacher)
    if imitating and config.imitation_states == "search":
        return search_labels(policy, instance, config.model, config.rollouts, noise_seed, config.search_width,
                             config.search_samples)  # fmt: skip
    if imitating and config.imitation_states == "expert":
        tables = nominal_tables(policy, instance, config.model)
        return expert_demonstrations(
            config.imitation_expert, instance, config.model, config.rollouts, noise_seed, tables
        )
    generator = torch.Generator().manual_seed(derive_seed((config.seed, iteration, 1, *tail)))
    if not imitating:
        return collect_rollouts(policy, instance, config.model, config.rollouts, noise_seed, generator)
    labelled = None  # DAgger: the expert labels the policy's states, all or a sample of each episode's
    if 0 < config.imitation_labels < instance.num_tasks:
        rng = np.random.default_rng(derive_seed((config.seed, iteration, 3, *tail)))
        labelled = [set(rng.choice(instance.num_tasks, config.imitation_labels, replace=False).tolist())
                    for _ in range(config.rollouts)]  # fmt: skip
    return collect_rollouts(
        policy,
        instance,
        config.model,
        config.rollouts,
        noise_seed,
        generator,
        config.imitation_expert,
        labelled,
        config.imitation_temperature,
    )


def _experience_job(job: tuple) -> Rollouts:
    """One instance's experience, where the backend runs it: the weights, sent once per iteration, rebuild the
    policy (the same function as the driver's), so the result does not depend on where it ran."""
    weights, config, iteration, index, instance = job
    torch.set_num_threads(1)
    policy = SchedulingPolicy(config.policy)
    policy.load_state_dict(weights)
    return experience_of(policy, config, iteration, index, instance)


def experience_on_workers(policy: SchedulingPolicy, config: TrainConfig, iteration: int) -> list:
    """Every instance of the iteration with its experience, the instances drawn here and sent with the weights."""
    from mrta.parallel import default_workers, parallel_map

    weights = copy_state(policy)
    instances = [iteration_instance(config, iteration, j) for j in range(config.instances_per_iteration)]
    jobs = [(weights, config, iteration, j, instance) for j, instance in enumerate(instances)]
    collected = parallel_map(_experience_job, jobs, min(len(jobs), default_workers()))
    return list(zip(instances, collected, strict=True))


@dataclass(frozen=True)
class Summary:
    """What the log says of an iteration's experience."""

    mean_return: float
    average_completion: float
    decisions: int
    """Decisions played (for self-labeling, every candidate episode's, not only the kept one's)."""


def summary(experience: list) -> Summary:
    """The iteration's episodes, over every instance: mean return, mean average completion, decisions made."""
    returns = np.concatenate([r.episode_return for _, r in experience])
    completions = np.concatenate([r.average_completion for _, r in experience])
    decisions = sum(len(r.states) if r.played is None else r.played for _, r in experience)
    return Summary(float(returns.mean()), float(completions.mean()), decisions)
