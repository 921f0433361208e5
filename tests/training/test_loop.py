from __future__ import annotations

import csv
import json
import math
import threading
from dataclasses import replace

import numpy as np
import pytest
import torch
from conftest import Scripted

from mrta.cli import main
from mrta.evaluate import run_episode
from mrta.execution import ExecutionModel
from mrta.generate import generate_instance
from mrta.nn.encode import collate
from mrta.nn.policy import PolicyConfig, SchedulingPolicy
from mrta.nn.scheduler import PolicyScheduler
from mrta.replication import runs
from mrta.schedulers import make_scheduler
from mrta.sim import MRTAEnv, SetParallelism
from mrta.training.checkpoint import RunLocked, TrainingState, config_path, load_policy, log_path, read_checkpoint
from mrta.training.config import ConfigError, TrainConfig
from mrta.training.experience import (
    MIN_LABEL_WEIGHT,
    collect_rollouts,
    experience_of,
    expert_demonstrations,
    expert_labels,
    search_labels,
    self_labels,
    training_instance,
)
from mrta.training.loop import entropy_weight, train, update_loss

TINY = dict(robots=3, groups=3, rollouts=3, validate_every=2, validation_instances=2, entropy_decay_iterations=4)


def weights(state: TrainingState) -> dict:
    return {k: v.clone() for k, v in state.policy.state_dict().items()}


def test_tiny_run_writes_checkpoint_log_and_config(tmp_path):
    out = tmp_path / "3x3.pt"
    state = train(TrainConfig(iterations=4, **TINY), out, progress=False)
    assert state.iteration == 4 and out.exists() and config_path(out).exists()
    with log_path(out).open() as fh:
        rows = list(csv.DictReader(fh))
    assert [int(r["iteration"]) for r in rows] == [1, 2, 3, 4]
    assert rows[1]["validation/average_completion"] and not rows[0]["validation/average_completion"]
    assert float(rows[0]["time/env_steps_per_second"]) > 0
    assert state.best_validation == min(float(r["validation/average_completion"]) for r in rows[1::2])
    policy, config = load_policy(out)
    assert config.robots == 3
    for k, v in policy.state_dict().items():
        assert torch.equal(v, state.best_policy[k])


def test_training_changes_the_weights(tmp_path):
    before = TrainingState.fresh(TrainConfig(**TINY))
    after = train(TrainConfig(iterations=2, **TINY), tmp_path / "a.pt", progress=False)
    assert any(not torch.equal(before.policy.state_dict()[k], v) for k, v in weights(after).items())


def test_an_overflowed_gradient_skips_the_update(tmp_path, monkeypatch):
    before = TrainingState.fresh(TrainConfig(**TINY))
    monkeypatch.setattr(torch.nn.utils, "clip_grad_norm_", lambda *args, **kwargs: torch.tensor(float("inf")))
    after = train(TrainConfig(iterations=2, **TINY), tmp_path / "a.pt", progress=False)
    for name, weight in before.policy.state_dict().items():
        assert torch.equal(weight, after.policy.state_dict()[name]), name
    assert [row["train/grad_norm"] for row in after.log] == [float("inf")] * 2


def test_resume_continues_exactly(tmp_path):
    straight = train(TrainConfig(iterations=4, **TINY), tmp_path / "straight.pt", progress=False)
    split = tmp_path / "split.pt"
    train(TrainConfig(iterations=4, **TINY), split, progress=False, stop_after=2)
    assert TrainingState.load(split).iteration == 2
    resumed = train(TrainConfig(iterations=4, **TINY), split, resume=True, progress=False)
    for k, v in weights(straight).items():
        assert torch.equal(v, weights(resumed)[k]), k
    drop_time = lambda rows: [{k: v for k, v in r.items() if not k.startswith("time/")} for r in rows]  # noqa: E731
    assert drop_time(straight.log) == drop_time(resumed.log)


def test_bad_checkpoint_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="bad.pt: not a PyTorch checkpoint"):
        load_policy(bad)
    torch.save({"format": "other"}, bad)
    with pytest.raises(ValueError, match="not an mrta checkpoint"):
        load_policy(bad)


def test_cli_trains_resumes_and_schedules_a_user_instance(tmp_path, capsys):
    out = tmp_path / "cli.pt"
    args = [
        "train",
        "--robots",
        "3",
        "--groups",
        "2",
        "--iterations",
        "2",
        "--rollouts",
        "2",
        "--validate-every",
        "1",
        "--embed",
        "8",
        "--hidden",
        "8",
        "--out",
        str(out),
    ]
    assert main(args) == 0
    args[args.index("--iterations") + 1] = "3"
    assert main(args + ["--resume"]) == 0
    assert "3 iterations" in capsys.readouterr().out
    inst = tmp_path / "inst.json"
    main(["generate", "--robots", "4", "--groups", "3", "--out", str(inst)])
    assert main(["run", "--instance", str(inst), "--checkpoint", str(out), "--gantt", str(tmp_path / "g.png")]) == 0
    assert "policy" in capsys.readouterr().out
    assert main(["run", "--instance", str(inst), "--checkpoint", str(tmp_path / "missing.pt")]) == 2


def test_cli_config_gives_a_runs_settings_and_options_override_them(tmp_path, capsys):
    out = tmp_path / "again.pt"
    shipped = runs.run("5x5")
    recipe = shipped.path.with_suffix(".config.json")
    overrides = ["--iterations", "1", "--rollouts", "2", "--embed", "8", "--hidden", "8", "--out", str(out)]
    assert main(["train", "--config", str(recipe), *overrides]) == 0
    config = json.loads(out.with_suffix(".config.json").read_text())
    assert (config["robots"], config["groups"]) == (shipped.config.robots, shipped.config.groups)
    assert config["imitation_iterations"] == shipped.config.imitation_iterations
    assert config["validate_every"] == shipped.config.validate_every
    assert (config["iterations"], config["rollouts"], config["policy"]["embed_channels"]) == (1, 2, 8)
    assert main(["train", "--iterations", "1", "--out", str(out)]) == 2
    for text, problem in (("[1]", "expected a JSON object"), ("{", "Expecting"), ('{"robot": 3}', "unknown key")):
        bad = tmp_path / "bad.json"
        bad.write_text(text)
        assert main(["train", "--config", str(bad), "--out", str(tmp_path / "new.pt")]) == 2
        err = capsys.readouterr().err.splitlines()[-1]
        assert err.startswith(f"mrta train: error: --config {bad}: ") and problem in err, err
    assert not (tmp_path / "new.pt").exists()


def test_expert_actions_become_equivalent_parallelism_actions():

    instance = generate_instance(4, 3, 5)
    demo = expert_demonstrations("mininterfere", instance, ExecutionModel(), 2, noise_seed=1)
    assert len(demo.states) == 2 * instance.num_tasks
    batch = collate(demo.states)
    chosen = batch.task_id[batch.ptr[:-1] + demo.task_choice]
    assert bool(batch.executable[batch.ptr[:-1] + demo.task_choice].all())
    # Replaying (task, p) reproduces the expert's episode exactly.

    n = instance.num_tasks
    actions = [SetParallelism(int(t), int(p)) for t, p in zip(chosen[:n], demo.limit_choice[:n], strict=True)]
    replay, _ = run_episode(instance, Scripted(actions), ExecutionModel(), seed=(1, 0))
    expert, _ = run_episode(instance, make_scheduler("mininterfere"), ExecutionModel(), seed=(1, 0))
    assert replay.schedule == expert.schedule


def test_dagger_labels_the_policys_own_states_with_the_experts_actions():
    """With an expert, the episodes are the policy's (the same states as without one), each labelled with the
    expert's action in it, as the paper's (task, p)."""
    instance = generate_instance(4, 3, 5)
    policy = SchedulingPolicy(PolicyConfig(embed_channels=8, hidden_channels=8))
    plain, labelled = (
        collect_rollouts(policy, instance, ExecutionModel(), 2, 7, torch.Generator().manual_seed(3), expert)
        for expert in (None, "srpt")
    )
    assert len(plain.states) == len(labelled.states) == 2 * instance.num_tasks
    for a, b in zip(plain.states, labelled.states, strict=True):
        assert all(torch.equal(a[k], b[k]) if torch.is_tensor(a[k]) else a[k] == b[k] for k in a)
    assert torch.equal(labelled.advantage, torch.ones(len(labelled.states)))
    assert not torch.equal(plain.task_choice, labelled.task_choice)  # the policy (random weights) is not srpt
    # Each label is srpt's action in that state: replay the policy's episode and ask srpt.
    batch = collate(plain.states[: instance.num_tasks])
    env = MRTAEnv(instance, ExecutionModel())
    obs, _ = env.reset(seed=7)
    srpt = make_scheduler("srpt")
    srpt.reset(instance, (7, 0))
    for step in range(instance.num_tasks):
        label = srpt.act(obs)
        task = int(batch.task_id[batch.ptr[step] + labelled.task_choice[step]])
        busy = int(obs.group_busy[instance.task_group[task]])
        assert (task, int(labelled.limit_choice[step])) == (label.task, busy + label.robots)
        node = batch.ptr[step] + plain.task_choice[step]
        obs, _, _, _, _ = env.step(SetParallelism(int(batch.task_id[node]), int(plain.limit_choice[step])))


def test_dagger_may_label_a_sample_of_the_states():
    instance = generate_instance(4, 3, 5)
    policy = SchedulingPolicy(PolicyConfig(embed_channels=8, hidden_channels=8))
    every, sample = (
        collect_rollouts(policy, instance, ExecutionModel(), 2, 7, torch.Generator().manual_seed(3), "srpt", steps)
        for steps in (None, [{0, 2}, {1}])
    )
    n = instance.num_tasks
    assert len(sample.states) == len(sample.advantage) == 3
    for kept, step in zip(sample.states, (0, 2, n + 1), strict=True):
        assert torch.equal(kept["task_id"], every.states[step]["task_id"])
    assert sample.task_choice.tolist() == every.task_choice[[0, 2, n + 1]].tolist()
    assert sample.average_completion.tolist() == every.average_completion.tolist()  # the same episodes
    config = TrainConfig(iterations=1, imitation_iterations=1, imitation_states="learner", imitation_labels=2, **TINY)
    assert (
        len(experience_of(TrainingState.fresh(config).policy, config, 0, 0, training_instance(config, 0)).states) == 6
    )


def test_soft_labels_weigh_the_searchs_candidates_by_their_regret():
    env = MRTAEnv(generate_instance(4, 3, 2), ExecutionModel().nominal())
    obs, _ = env.reset(seed=0)
    search = make_scheduler("rollout_nominal")
    options, costs = search.scores(obs)
    assert len(options) > 3 and search.act(obs) == options[int(np.argmin(costs))]
    labels = expert_labels(search, obs, temperature=0.01)
    weights = np.array([w for _, w in labels])
    assert weights.sum() == pytest.approx(1.0) and (weights >= MIN_LABEL_WEIGHT).all()
    best = labels[int(np.argmax(weights))][0]
    assert best == search.act(obs)
    assert expert_labels(search, obs, temperature=1e-9) == [(best, 1.0)]  # colder: the search's own choice
    assert expert_labels(search, obs, temperature=0.0) == [(best, 1.0)]
    assert expert_labels(make_scheduler("srpt"), obs, temperature=0.5) == [(make_scheduler("srpt").act(obs), 1.0)]
    tiny = PolicyConfig(embed_channels=8, hidden_channels=8)
    soft = collect_rollouts(SchedulingPolicy(tiny), env.instance, env.model, 1, 0, torch.Generator().manual_seed(0),
                            "rollout_nominal", [{0}], temperature=0.01)  # fmt: skip
    assert soft.advantage.tolist() == pytest.approx(weights.tolist())


def test_dagger_raises_the_likelihood_of_the_expert_on_the_policys_states(tmp_path):
    config = TrainConfig(iterations=6, imitation_iterations=6, imitation_states="learner", **TINY)
    probe = collect_rollouts(
        TrainingState.fresh(config).policy, training_instance(config, 99), config.model, 2, 7,
        torch.Generator().manual_seed(0), "mininterfere",
    )  # fmt: skip

    def likelihood(policy):
        with torch.no_grad():
            chosen = dict(task_choice=probe.task_choice, limit_choice=probe.limit_choice)
            return float(policy.decide(collate(probe.states), **chosen).log_prob.mean())

    before = likelihood(TrainingState.fresh(config).policy)
    state = train(config, tmp_path / "dagger.pt", progress=False)
    assert likelihood(state.policy) > before
    assert {row["train/phase"] for row in state.log} == {"imitation"}
    unknown = "imitation_states: unknown choice 'teacher' \\(choices: expert, learner, self, search\\)"
    with pytest.raises(ConfigError, match=unknown):
        TrainConfig(imitation_states="teacher")


def test_greedy_first_plays_the_greedy_policys_episode_beside_sampled_ones():
    instance = generate_instance(4, 3, 5)
    model = ExecutionModel().nominal()
    policy = SchedulingPolicy(PolicyConfig(embed_channels=8, hidden_channels=8))
    plain, first = (
        collect_rollouts(policy, instance, model, 3, 7, torch.Generator().manual_seed(3), greedy_first=flag)
        for flag in (False, True)
    )
    greedy, _ = run_episode(instance, PolicyScheduler(policy), model, seed=7)
    assert first.average_completion[0] == pytest.approx(greedy.average_completion)
    assert greedy.average_completion not in plain.average_completion  # sampling from random weights is not greedy
    assert len(set(first.average_completion.tolist())) > 1


def test_self_labels_are_the_best_candidates_decisions_on_the_nominal_model(tmp_path):
    """The label is the episode of the lowest average completion among the greedy, the sampled and the teacher's,
    all without noise; its decisions replay to that value."""
    instance = generate_instance(4, 3, 5)
    noisy = ExecutionModel()
    policy = SchedulingPolicy(PolicyConfig(embed_channels=8, hidden_channels=8))
    alone = self_labels(policy, instance, noisy, 4, 7, torch.Generator().manual_seed(3))
    taught = self_labels(policy, instance, noisy, 4, 7, torch.Generator().manual_seed(3), teacher="srpt")
    n = instance.num_tasks
    assert len(alone.states) == len(taught.states) == n and alone.played == 4 * n and taught.played == 5 * n
    assert taught.average_completion[:4].tolist() == alone.average_completion.tolist()
    srpt, _ = run_episode(instance, make_scheduler("srpt"), noisy.nominal(), seed=7)
    assert taught.average_completion[4] == pytest.approx(srpt.average_completion)
    for label in (alone, taught):
        env = MRTAEnv(instance, noisy.nominal())
        env.reset(seed=0)
        for state, task, p in zip(label.states, label.task_choice, label.limit_choice, strict=True):
            env.step(SetParallelism(int(state["task_id"][task]), int(p)))
        assert env.result().average_completion == pytest.approx(label.average_completion.min())
    config = TrainConfig(iterations=2, imitation_iterations=2, imitation_states="self", imitation_expert="srpt",
                         **TINY)  # fmt: skip
    state = train(config, tmp_path / "slim.pt", progress=False)
    assert {row["train/phase"] for row in state.log} == {"self_labeling"}
    assert state.log[0]["time/env_steps_per_second"] > 0


def test_search_labels_are_the_searchs_own_episodes_and_actions(tmp_path):
    instance = generate_instance(3, 3, 4)
    model = ExecutionModel()
    policy = SchedulingPolicy(PolicyConfig(embed_channels=8, hidden_channels=8))
    labels = search_labels(policy, instance, model, 2, 7, width=2, samples=2)
    n = instance.num_tasks
    assert len(labels.states) == 2 * n and labels.played > 2 * n * 2
    for episode in range(2):
        env = MRTAEnv(instance, model.nominal())
        env.reset(seed=0)
        rows = range(episode * n, (episode + 1) * n)
        for row in rows:
            state = labels.states[row]
            env.step(SetParallelism(int(state["task_id"][labels.task_choice[row]]), int(labels.limit_choice[row])))
        assert env.result().average_completion == pytest.approx(labels.average_completion[episode])
    config = TrainConfig(iterations=1, imitation_iterations=1, imitation_states="search", search_samples=1, **TINY)
    state = train(config, tmp_path / "search.pt", progress=False)
    assert {row["train/phase"] for row in state.log} == {"expert_iteration"}


def test_warm_start_raises_the_likelihood_of_the_expert(tmp_path):

    config = TrainConfig(iterations=6, imitation_iterations=6, **TINY)
    demo = expert_demonstrations("mininterfere", training_instance(config, 99), ExecutionModel(), 2, noise_seed=7)

    def likelihood(policy):
        with torch.no_grad():
            return float(
                policy.decide(
                    collate(demo.states), task_choice=demo.task_choice, limit_choice=demo.limit_choice
                ).log_prob.mean()
            )

    before = likelihood(TrainingState.fresh(config).policy)
    state = train(config, tmp_path / "bc.pt", progress=False)
    assert likelihood(state.policy) > before
    assert {row["train/phase"] for row in state.log} == {"imitation"}


def test_extended_policy_trains_with_imitation_then_ppo_and_resumes_exactly(tmp_path):
    extended = PolicyConfig(embed_channels=8, hidden_channels=8, decision_features=True, rule_advice=True)
    config = TrainConfig(
        iterations=4, imitation_iterations=2, imitation_expert="srpt", update_epochs=3, policy=extended, **TINY
    )
    whole = train(config, tmp_path / "whole.pt", progress=False)
    assert [r["train/phase"] for r in whole.log] == ["imitation", "imitation", "ppo", "ppo"]
    train(config, tmp_path / "part.pt", progress=False, stop_after=3)
    resumed = train(config, tmp_path / "part.pt", resume=True, progress=False)
    for k, v in weights(whole).items():
        assert torch.equal(v, resumed.policy.state_dict()[k])
    policy, stored = load_policy(tmp_path / "whole.pt")
    assert stored.policy.rule_advice and stored.update_epochs == 3


def test_version_2_checkpoints_read_as_the_network_without_the_new_inputs():
    policy, config = load_policy("results/checkpoints/ablation/paper-no-free-input/5x5.pt")
    assert not config.policy.free_robot_input and not config.policy.decision_features and config.update_epochs == 1


def test_cli_init_from_starts_from_a_checkpoint_and_resumes_with_it(tmp_path, capsys):
    tiny = ["--robots", "3", "--groups", "2", "--rollouts", "2", "--embed", "8", "--hidden", "8"]
    start = tmp_path / "start.pt"
    assert main(["train", *tiny, "--iterations", "1", "--out", str(start)]) == 0
    follow = tmp_path / "follow.pt"
    options = ["train", *tiny, "--robots", "4", "--init-from", str(start), "--out", str(follow)]
    assert main([*options, "--iterations", "1"]) == 0
    assert json.loads(follow.with_suffix(".config.json").read_text())["init_from"] == str(start)
    assert main([*options, "--iterations", "2", "--resume"]) == 0  # the same --init-from resumes
    assert main(["train", "--iterations", "3", "--resume", "--out", str(follow)]) == 0  # or with no option at all
    other = ["train", *tiny, "--embed", "16", "--iterations", "1", "--init-from", str(start), "--out"]
    assert main([*other, str(tmp_path / "other.pt")]) == 2
    err = capsys.readouterr().err.splitlines()[-1]
    assert err.startswith("mrta train: error: --init-from ") and "embed_channels 8 (this run: 16)" in err, err
    assert sorted(p.name for p in tmp_path.iterdir() if "other" in p.name) == []  # no lock file left either


@pytest.mark.parametrize("decision_features", [False, True])
def test_the_update_through_unstarted_embeddings_has_the_full_pass_loss_and_gradients(decision_features):
    policy_config = PolicyConfig(embed_channels=8, hidden_channels=8, decision_features=decision_features)
    config = TrainConfig(**TINY, policy=policy_config, iterations=2)
    policy = SchedulingPolicy(policy_config)
    instance = training_instance(config, 0)
    model = config.model
    rollouts = collect_rollouts(policy, instance, model, 3, noise_seed=1, generator=torch.Generator().manual_seed(0))
    batch = collate(rollouts.states)
    incremental, *_ = update_loss(policy, config, 1, batch, rollouts, False, instance)
    incremental.backward()
    gradients = [p.grad.clone() for p in policy.parameters()]
    policy.zero_grad()
    decision = policy.decide(batch, task_choice=rollouts.task_choice, limit_choice=rollouts.limit_choice)
    entropy = decision.normalized_entropy().mean()
    weight = entropy_weight(config, 1)
    full = -(rollouts.advantage * decision.log_prob).mean() - weight * entropy
    full.backward()
    torch.testing.assert_close(incremental, full)
    for ours, reference in zip(gradients, (p.grad for p in policy.parameters()), strict=True):
        torch.testing.assert_close(ours, reference)


def test_several_instances_per_iteration_share_one_update(tmp_path):
    one = TrainConfig(iterations=2, **TINY)
    three = TrainConfig(iterations=2, instances_per_iteration=3, **TINY)
    a = train(one, tmp_path / "one.pt", progress=False)
    b = train(three, tmp_path / "three.pt", progress=False)
    assert a.log[0]["train/average_completion"] != b.log[0]["train/average_completion"]  # more episodes in the mean
    states_one = a.log[0]["time/env_steps_per_second"] * a.log[0]["time/seconds"]
    states_three = b.log[0]["time/env_steps_per_second"] * b.log[0]["time/seconds"]
    assert states_three == pytest.approx(3 * states_one, rel=0.5)  # three instances' decisions in the update
    again = train(three, tmp_path / "again.pt", progress=False)
    assert all(torch.equal(again.policy.state_dict()[k], v) for k, v in b.policy.state_dict().items())


def test_two_runs_into_one_checkpoint_cannot_both_write_it(tmp_path):
    config = TrainConfig(robots=2, groups=2, iterations=3, rollouts=2, validation_instances=1)
    out = tmp_path / "shared.pt"
    errors: list[BaseException] = []
    started = threading.Event()

    def second() -> None:
        started.wait()
        try:
            train(replace(config, seed=2), out, progress=False)
        except BaseException as exc:
            errors.append(exc)

    from filelock import FileLock

    with FileLock(tmp_path / ".shared.pt.lock"):  # the first run holds the lock, as a running one does
        thread = threading.Thread(target=second)
        thread.start()
        started.set()
        thread.join()
    assert len(errors) == 1 and isinstance(errors[0], RunLocked) and "another training run" in str(errors[0])
    assert not out.exists()


def test_a_diverging_update_stops_before_its_checkpoint(tmp_path, monkeypatch):
    import mrta.training.loop as training

    config = TrainConfig(robots=2, groups=2, iterations=3, rollouts=2, validation_instances=1)
    out = tmp_path / "run.pt"
    train(config, out, progress=False, stop_after=1)
    real_step = torch.optim.Adam.step

    def poisoned(self, *args, **kwargs):
        result = real_step(self, *args, **kwargs)
        with torch.no_grad():
            next(iter(self.param_groups[0]["params"])).fill_(math.inf)
        return result

    monkeypatch.setattr(torch.optim.Adam, "step", poisoned)
    with pytest.raises(training.TrainingDiverged, match="iteration 2: .*keeps the 1 iterations"):
        train(config, out, resume=True, progress=False)
    assert read_checkpoint(out)[0]["iteration"] == 1
