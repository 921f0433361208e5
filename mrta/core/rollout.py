"""Whole episodes and rollouts in compiled code: "take this action, then let rule R decide to the end".

:func:`run_rule` plays a rule from a state to the end of the episode (the harness's compiled episodes);
:func:`score_candidates` plays each candidate action from a copy of one state, then the rule: the inner loop of
the rollout search, the lookahead and the clairvoyant oracle. Each returns the group completion times; the
callers add them up as the reference does, so the scores and the decisions stay the same.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mrta.core.events import copy_state, step
from mrta.core.rules import decide
from mrta.core.state import COUNT, LOG_FULL, OK


@njit(cache=True)
def run_rule(s, static, tables, rule: int, rule_params: np.ndarray, rng) -> tuple[int, int, int]:
    """Let ``rule`` decide every step of ``s`` until the episode ends. Returns ``(status, task, robots)``: ``OK``,
    or the status of the step that could not be taken and the action it would have taken (a ``LOG_FULL`` step is
    taken again once the log has room)."""
    while s.count[COUNT.unfinished] > 0:
        task, k = decide(rule, s, static, tables, rule_params, rng)
        status = step(s, static, task, k)
        if status != OK:
            return status, task, k
    return OK, -1, 0


@njit(cache=True)
def score_candidates(
    s, static, tables, tasks: np.ndarray, robots: np.ndarray, rule: int, rule_params: np.ndarray, rng
) -> tuple[int, np.ndarray]:
    """For each candidate ``Assign(tasks[i], robots[i])``: a copy of ``s`` takes it, then ``rule`` decides to the
    end. Returns a status (``OK``, or the first step's failure) and the ``(candidates, groups)`` completion times
    (``nan`` for groups finished before ``s``, whose times the copy does not know)."""
    out = np.empty((tasks.size, s.group_completion.size))
    for i in range(tasks.size):
        trial = copy_state(s, False)
        status = step(trial, static, tasks[i], robots[i])
        if status == OK:
            status, _, _ = run_rule(trial, static, tables, rule, rule_params, rng)
        if status != OK and status != LOG_FULL:
            return status, out
        out[i] = trial.group_completion
    return OK, out
