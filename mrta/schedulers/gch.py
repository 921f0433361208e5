"""GCH: the greedy constructive heuristic of Bischoff et al., made explicit.

For every executable task ``t`` of group ``g`` it estimates what the objective
(the sum of group completion times) would gain if *all* free robots were given to
``t``, and picks the task with the smallest increase. The estimate is the one of a
constructive schedule:

* the task's expected end if started now by all ``F`` free robots is
  ``f_t = now + max_r transfer(r, g) + delta(d_t, F)``, with the nominal ``delta``;
* the group's completion in the partial schedule, ``C_g``, is the latest end among
  ``g``'s assigned tasks (their nominal expected end while running, their actual end
  once done; 0 if none is assigned);
* the increase is ``max(0, f_t - C_g)``.

Ties go to the smaller ``f_t``, then to the lower task id.
"""

from __future__ import annotations

import numpy as np

from mrta.schedulers.base import Scheduler
from mrta.sim import Assign, Observation


class GreedyConstructive(Scheduler):
    """GCH (Bischoff et al.): all free robots to the task that raises the sum of group completions least."""

    name = "gch"

    def act(self, obs: Observation) -> Assign:
        inst, model = obs.instance, obs.model
        tasks = obs.executable
        free = obs.num_free
        groups = inst.task_group[tasks]
        # The longest trip of the free robots to each candidate's group.
        far = model.transfer_times(obs.free_robot_location[None, :], groups[:, None]).max(axis=1)
        expected_end = obs.time + far + model.nominal_time(inst.workloads[tasks], free)
        assigned_end = np.nan_to_num(obs.task_expected_end, nan=0.0)
        partial_completion = np.maximum.reduceat(assigned_end, inst.group_offsets[:-1])[groups]
        increase = np.maximum(0.0, expected_end - partial_completion)
        best = np.lexsort((tasks, expected_end, increase))[0]
        return Assign(int(tasks[best]), free)
