"""What a state of an episode fixes of a bound on the ticks from it: releases, running tasks, engaged robots."""

from __future__ import annotations

import math

import numpy as np

from mrta.bounds.node import task_end
from mrta.bounds.pricing import ticks_at
from mrta.core.events import transfer
from mrta.core.state import CLOCK, RUNNING


def state_terms(s, static, interval: float, groups: int):
    """What state ``s`` fixes of the column generation from it (:func:`mrta.bounds.colgen.bound_from_state`): the
    tasks not yet started, each one's release tick, each group's floor on its completion (its running tasks'
    end), whether it is finished, the least trip any robot has to it, whether a robot is in it, the tick at or
    after which each engaged robot is free, and the current tick ``t0`` (decisions fall on ticks)."""
    now = float(s.clock[CLOCK.time])
    t0 = int(math.floor(now / interval + 1e-9))
    left = s.task_state < RUNNING
    ends = np.array([task_end(s, u, now) if s.task_state[u] == RUNNING else now for u in range(left.size)])
    release = np.full(left.size, t0, np.int64)
    floor = np.zeros(groups)
    for u in np.flatnonzero(s.task_state == RUNNING):
        floor[static.task_group[u]] = max(floor[static.task_group[u]], ends[u])
        for v in static.successors[static.successors_ptr[u] : static.successors_ptr[u + 1]]:
            release[v] = max(release[v], ticks_at(ends[u], interval))
    finished = np.isfinite(s.group_completion)
    trip = np.array([min(transfer(static, int(origin), g) for origin in s.location) for g in range(groups)])
    inside = np.array([bool(np.any(s.location == g)) for g in range(groups)])
    engaged = []
    for r in range(s.location.size):
        if not s.free[r]:  # a pending part's end, or (done, held by its coalition) its task's
            end = s.event_end[r] if s.event_end[r] < math.inf else task_end(s, s.robot_task[r], now)
            engaged.append(ticks_at(end, interval))
    return left, release, floor, finished, trip, inside, np.array(engaged, np.int64), t0
