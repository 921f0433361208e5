"""A search over the learned policy (our addition to the paper): rollouts whose base policy is the network itself.

At each decision :class:`PolicySearch` scores

* the policy's ``width`` most likely tasks, each with its most likely parallelism, each continued by the greedy
  policy to the end of the episode, and
* ``samples`` episodes sampled from the policy from the current state (the *best of k samples* of POMO and SLIM),

all on the nominal copy of the state (:meth:`~mrta.sim.MRTAEnv.from_observation`), every continuation advanced in
lockstep with one batched forward pass per step. The first action of the continuation with the lowest sum of the
unfinished groups' completion times is taken (ties: the greedy policy's own choice, then the other candidates in
order of likelihood, then the samples).

Without noise the nominal copy is exact, and the search is *fortified* (Bertsekas' fortified rollout): it keeps the
best continuation found so far and follows it whenever no new one beats it, so its schedule is never worse than the
greedy policy's (the greedy continuation is always a candidate). With noise the kept plan is dropped at every
decision, since the episode leaves the nominal path.
"""

from __future__ import annotations

import numpy as np
import torch

from mrta.instance import Instance
from mrta.nn.encode import collate, state_fields
from mrta.nn.policy import SchedulingPolicy
from mrta.nn.scheduler import PolicyScheduler, as_dtype
from mrta.seeding import derive_seed
from mrta.sim import MRTAEnv, Observation, SetParallelism


class PolicySearch(PolicyScheduler):
    """Rollouts of the greedy policy after its ``width`` likeliest actions, and ``samples`` sampled episodes."""

    def __init__(
        self,
        policy: SchedulingPolicy,
        width: int = 4,
        samples: int = 0,
        name: str = "policy_search",
        dtype: torch.dtype = torch.float64,
    ):
        for what, value, least in (("width", width, 1), ("samples", samples, 0)):
            if isinstance(value, bool) or not isinstance(value, int) or value < least:
                raise ValueError(f"{what} must be an integer of at least {least}, got {value!r}")
        super().__init__(policy, greedy=True, name=name, dtype=dtype)
        self.width, self.samples = width, samples
        self.simulated = 0
        """Decisions taken in the continuations so far (what the search's throughput counts)."""
        self._plan: tuple[np.ndarray, list[SetParallelism]] | None = None
        """Without noise: the best continuation so far, each group's completion time and its actions still ahead."""

    def reset(self, instance: Instance, seed: int | tuple[int, ...] | None = None) -> None:
        super().reset(instance, seed)
        self._generator = torch.Generator().manual_seed(derive_seed((derive_seed(seed), 1)))
        self._plan = None

    @torch.inference_mode()
    def act(self, obs: Observation) -> SetParallelism:
        exact = obs.model.is_nominal
        first = self.candidates(obs)
        if len(first) == 1 and self.samples == 0 and not exact:
            return first[0]
        completions, plans = self.continuations(obs, first)
        unfinished = ~obs.group_done
        costs = completions[:, unfinished].sum(axis=1)
        best = int(np.argmin(costs))  # the first of equal costs: the greedy choice
        if not exact:
            return plans[best][0]
        if self._plan is None or costs[best] < self._plan[0][unfinished].sum():
            self._plan = (completions[best], plans[best])
        kept, plan = self._plan
        self._plan = (kept, plan[1:])
        return plan[0]

    def candidates(self, obs: Observation) -> list[SetParallelism]:
        """The policy's ``width`` most likely tasks in ``obs``, each with its most likely parallelism ``p``."""
        batch = self.decoder(obs).batch(obs)
        h, y, z = self.policy.embed(batch)
        scores = self.policy.task_scores(batch, h, y, z)
        executable = int(torch.isfinite(scores).sum())  # the others score -inf
        nodes = scores.topk(min(self.width, executable)).indices
        limits = self.policy.limit_scores(batch, h, y, z, nodes).argmax(-1) + 1
        return [SetParallelism(int(batch.task_id[n]), int(p)) for n, p in zip(nodes, limits, strict=True)]

    def continuations(self, obs: Observation, first: list[SetParallelism]) -> tuple[np.ndarray, list[list]]:
        """Each continuation's group completion times on the nominal copy (``nan`` for the groups done before
        ``obs``), one row each, and its actions from ``obs`` on: the greedy policy after each action of ``first``,
        then the sampled episodes."""
        decoder = self.decoder(obs)
        model = obs.model.nominal()
        start = MRTAEnv.from_observation(obs, model)
        envs = [start.copy() for _ in range(len(first) + self.samples)]
        plans: list[list[SetParallelism]] = [[action] for action in first] + [[] for _ in range(self.samples)]
        states = [None] * len(envs)
        for i, action in enumerate(first):
            states[i] = envs[i].step(action)[0]
        self.simulated += len(first)
        for i in range(len(first), len(envs)):
            states[i] = obs
        active = [i for i, env in enumerate(envs) if not env.done]
        while active:
            fields = [state_fields(states[i], decoder.tables) for i in active]
            batch = as_dtype(collate(fields), self.dtype)
            greedy = torch.tensor([i < len(first) for i in active])
            decision = self.policy.decide(decoder.view(batch), greedy=greedy, generator=self._generator)
            for slot, i in enumerate(active):
                action = SetParallelism(int(batch.task_id[decision.task_node[slot]]), int(decision.limit[slot]))
                plans[i].append(action)
                states[i] = envs[i].step(action)[0]
            self.simulated += len(active)
            active = [i for i in active if not envs[i].done]
        return np.stack([env.group_completion for env in envs]), plans
