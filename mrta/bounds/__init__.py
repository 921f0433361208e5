"""Every lower bound of the project in one room (ours), behind one dispatch, :func:`bound`, as PyJobShop's
``solve`` has one for its solvers. Each bound is proven for every schedule the simulator can produce, noise-free
(or, for the column generation, on an episode's realized times):

* :mod:`mrta.bounds.relaxation`: the closed form and CP-SAT on a relaxation (``closed-form``, ``cp-sat``);
* :mod:`mrta.bounds.colgen`: the column-generation bound, Dantzig-Wolfe over group schedules (``colgen``);
* :mod:`mrta.bounds.node`: the exact search's bound at any state of the simulator, compiled (the branch and bound
  calls it at every node; it is the ``node`` method at an episode's first state).

The exact solvers that prove optima with these bounds, the branch and bound and the CP-SAT formulation, are in
:mod:`mrta.exact`. Only the relaxation loads here; the rest loads when its method runs.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from mrta.bounds.relaxation import (
    CPSAT_MAX_GROUPS,
    CPSAT_MAX_TASKS,
    CPSAT_MAX_WORKERS,
    Bound,
    Relaxation,
    Status,
    check_cpsat_size,
    closed_form_bound,
    cpsat_bound,
)
from mrta.execution import ExecutionModel
from mrta.instance import Instance


def _colgen(instance: Instance, model: ExecutionModel, rounds: int = 300, seed=0) -> Bound:
    from mrta.bounds.colgen import column_generation_bound

    started = time.perf_counter()
    found = column_generation_bound(instance, model, seed=seed, rounds=rounds)
    if found is None:
        raise ValueError("the column-generation bound needs periodic decisions and a horizon of at most "
                         "mrta.bounds.colgen.MAX_TICKS ticks")  # fmt: skip
    return Bound("colgen", found.bound, "optimal" if found.converged else "bound only",
                 seconds=time.perf_counter() - started)  # fmt: skip


def _node(instance: Instance, model: ExecutionModel, seed=0) -> Bound:
    from mrta.bounds.node import lower_bound, tables
    from mrta.sim import MRTAEnv

    started = time.perf_counter()
    env = MRTAEnv(instance, model, record_schedule=False)
    env.reset(seed=seed)
    state, static = env.core_state()
    value = lower_bound(state, static, tables(instance, static)) / instance.num_groups
    return Bound("node", value, "closed-form", seconds=time.perf_counter() - started)


METHODS: dict[str, Callable[..., Bound]] = {
    "closed-form": lambda instance, model: closed_form_bound(instance, model),
    "cp-sat": cpsat_bound,
    "colgen": _colgen,
    "node": _node,
}
"""Every bound by its name: what :func:`bound` dispatches to (each function's own options pass through)."""


def bound(instance: Instance, model: ExecutionModel | None = None, method: str = "closed-form", **options) -> Bound:
    """A proven lower bound on the average group completion time of ``instance`` without noise (``model`` made
    nominal) by ``method`` (:data:`METHODS`); ``options`` go to it (``time_limit`` and ``workers`` for ``cp-sat``,
    ``rounds`` for ``colgen``)."""
    if method not in METHODS:
        raise ValueError(f"unknown bound {method!r} (known: {', '.join(METHODS)})")
    model = (model if model is not None else ExecutionModel()).nominal()
    return METHODS[method](instance, model, **options)


__all__ = ["CPSAT_MAX_GROUPS", "CPSAT_MAX_TASKS", "CPSAT_MAX_WORKERS", "METHODS", "Bound", "Relaxation", "Status",
           "bound", "check_cpsat_size", "closed_form_bound", "cpsat_bound"]  # fmt: skip
