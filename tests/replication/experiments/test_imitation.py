"""The teacher's regret of a policy's decisions: zero for the teacher itself, the paper's action read as the robots
it assigns, a choice outside the candidates rolled out, and the summary's shares."""

import numpy as np
import pytest

from mrta.execution import ExecutionModel
from mrta.generate import instance_set
from mrta.replication.experiments import imitation
from mrta.schedulers import Scheduler, make_scheduler
from mrta.schedulers.rollout import NominalRollout
from mrta.sim import Assign, MRTAEnv, SetParallelism

NOMINAL = ExecutionModel().nominal()
INSTANCES = instance_set("test", 3, 3, size=3)


class AsParallelism(Scheduler):
    """``srpt``'s choices written as the paper's ``(task, p = busy + k)``."""

    def __init__(self):
        self.rule = make_scheduler("srpt")

    def reset(self, instance, seed=None):
        self.rule.reset(instance, seed)

    def act(self, obs):
        a = self.rule.act(obs)
        return SetParallelism(a.task, int(obs.group_busy[obs.instance.task_group[a.task]]) + a.robots)


class LastTaskAlone(Scheduler):
    """The last executable task with one robot: seldom among a small budget's candidates."""

    def act(self, obs):
        return Assign(int(obs.executable[-1]), 1)


def test_the_teacher_has_no_regret_and_srpt_has_some():
    rows = imitation.decision_regrets({"teacher": "rollout_nominal", "srpt": "srpt"}, INSTANCES, workers=1)
    teacher = [r.regret for r in rows if r.method == "teacher"]
    rule = np.array([r.regret for r in rows if r.method == "srpt"])
    assert teacher and all(r == 0.0 for r in teacher)
    assert (rule >= 0).all() and (rule > 0).any()
    assert {r.instance for r in rows} == {0, 1, 2} and all(r.candidates > 1 for r in rows)


def test_the_papers_action_is_scored_as_the_robots_it_assigns():
    rows = imitation.decision_regrets({"srpt": "srpt", "paper": AsParallelism()}, INSTANCES, workers=1)
    as_assign = [(r.instance, r.step, r.regret) for r in rows if r.method == "srpt"]
    assert as_assign == [(r.instance, r.step, r.regret) for r in rows if r.method == "paper"]


def test_a_choice_outside_the_candidates_is_rolled_out():
    instance, teacher = INSTANCES[0], NominalRollout(budget=2)
    rows = imitation.episode_regrets("last", LastTaskAlone(), instance, 0, NOMINAL, teacher)
    assert rows
    env = MRTAEnv(instance, NOMINAL, record_schedule=False)
    obs, _ = env.reset(seed=(0, 0))
    teacher.reset(instance, (0, 0))
    outside = 0
    for step in range(max(r.step for r in rows) + 1):
        action = LastTaskAlone().act(obs)
        options, costs = teacher.scores(obs)
        scored = [r for r in rows if r.step == step]
        if len(options) > 1:
            outside += action not in options
            cost = teacher.trial(teacher.exact_copy(obs), action, ~obs.group_done)
            assert scored[0].regret == pytest.approx(max(0.0, cost / costs.min() - 1), abs=1e-12)
        else:
            assert not scored
        obs, *_ = env.step(action)
    assert outside > 0


def test_it_refuses_a_noisy_model():
    with pytest.raises(ValueError, match="only without noise"):
        imitation.decision_regrets({"srpt": "srpt"}, INSTANCES, ExecutionModel(), workers=1)


def test_the_summary_counts_each_episode_once():
    rows = imitation.decision_regrets({"srpt": "srpt", "teacher": "rollout_nominal"}, INSTANCES, workers=1)
    summary = {s["method"]: s for s in imitation.regret_summary(rows)}
    teacher, rule = summary["teacher"], summary["srpt"]
    assert teacher["as_good"] == teacher["close"] == 1.0 and teacher["costly"] == teacher["mean_regret_pct"] == 0
    assert rule["episodes"] == 3 and rule["decisions"] == sum(r.method == "srpt" for r in rows)
    per_episode = [np.mean([r.regret for r in rows if r.method == "srpt" and r.instance == i]) for i in range(3)]
    assert rule["mean_regret_pct"] == pytest.approx(100 * np.mean(per_episode))
    assert 0 <= rule["as_good"] <= rule["close"] <= 1 and 0 <= rule["costly"] <= 1 - rule["close"]
