"""The learned policy as a scheduler: the incremental decoder against the full batch path."""

import numpy as np
import torch
from test_policy import EXTENDED, FEATURES_ONLY, POLICY, WITHOUT_FREE_INPUT, visited_observations

from mrta.execution import ExecutionModel
from mrta.nn.scheduler import PolicyScheduler, padded_rows


def test_the_incremental_decoder_decides_as_the_full_pass_in_every_visited_state():
    models = (None, ExecutionModel(release="coalition"), ExecutionModel().nominal())
    limits = set()
    for policy in (POLICY, EXTENDED, FEATURES_ONLY, WITHOUT_FREE_INPUT):
        scheduler = PolicyScheduler(policy)
        for seed, model in enumerate(models):
            with torch.inference_mode():
                for obs in visited_observations(robots=6, groups=4, seed=seed, model=model):
                    decoder = scheduler.decoder(obs)
                    task, limit = decoder.greedy(obs)
                    assert (task, limit) == decoder.full_pass_greedy(obs)
                    limits.add(limit)
    assert len(limits) > 1  # the robot head's choice varies, so the check has teeth


def test_the_incremental_decoder_takes_the_full_pass_where_a_changed_task_has_an_unfinished_predecessor():
    scheduler = PolicyScheduler(EXTENDED)
    obs = visited_observations(robots=5, groups=4, seed=2)[0]
    sink = int(obs.instance.edge_index[1, 0])
    obs.robots_on_task[sink] = 1  # robots on a task whose predecessor has not finished: not a simulator state
    with torch.inference_mode():
        decoder = scheduler.decoder(obs)
        marks: list[float] = []
        assert decoder.greedy(obs, marks) == decoder.full_pass_greedy(obs) and not marks


def test_padded_rows_cut_values_into_rows_of_the_given_lengths():
    rows = padded_rows(np.array([7, 8, 9]), np.array([2, 0, 1]), fill=-1)
    assert rows.tolist() == [[7, 8], [-1, -1], [9, -1]]
    assert padded_rows(np.array([], dtype=int), np.array([0, 0]), fill=5).tolist() == [[5], [5]]
