"""What the scheduler-visible nominal model says about an instance, computed once.

Everything here uses only the nominal law ``delta(d, k)`` (no hidden congestion factor, no noise) and the DAGs,
so a scheduler may read it without seeing anything it may not. The group keys are the compiled rules' own
(:mod:`mrta.core.rules`), read on an observation.
"""

from __future__ import annotations

import numpy as np

from mrta.core import rules
from mrta.core.tables import NominalTables, longest_paths
from mrta.sim import Observation

__all__ = ["NominalTables", "group_critical_path", "group_remaining_work", "longest_paths", "remaining_work"]


def remaining_work(obs: Observation, tables: NominalTables) -> np.ndarray:
    """Robot-time still ahead per task at one robot's pace: a running task's share of its workload still
    ahead (the paper's ``w1``) times ``delta(d, 1) / d``."""
    return obs.remaining_workload * tables.solo_per_workload


def group_remaining_work(obs: Observation, tables: NominalTables) -> np.ndarray:
    """:func:`remaining_work` summed per group (the key of shortest-remaining-work-first)."""
    seen, static = obs.core_view
    return rules.group_remaining_work(seen, static, tables)


def group_critical_path(obs: Observation, tables: NominalTables) -> np.ndarray:
    """Per group, its remaining critical path: the longest tail among its unstarted tasks, and the nominal
    time still ahead of its running ones plus their successors' tails."""
    seen, static = obs.core_view
    return rules.group_critical_path(seen, static, tables)
