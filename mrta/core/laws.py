"""The execution model's laws, compiled and each written once: the noise law (:func:`truncated_time`), which the
core draws with and :meth:`~mrta.execution.ExecutionModel.robot_times` and
:meth:`~mrta.execution.ExecutionModel.time_given_elapsed` call, and the travel rule (:func:`travel`), which
the core, the rules and :meth:`~mrta.execution.ExecutionModel.transfer` share, and the nearest free robot
(:func:`nearest_free`), which the core and the CP-SAT schedules' replay share.

``ndtr`` and ``ndtri`` are SciPy's own C functions (``scipy.special.cython_special``), linked by name so that the
compiled code caches on disk: the compiled times equal the reference's to the last bit (``tests/core``).
"""

from __future__ import annotations

import llvmlite.binding as llvm
import numpy as np
from numba import njit, types
from numba.extending import get_cython_function_address

_SPECIAL = "scipy.special.cython_special"
# Cython's C entry points take a second argument, skip_dispatch, which plain functions ignore.
llvm.add_symbol("mrta_ndtr", get_cython_function_address(_SPECIAL, "__pyx_fuse_1ndtr"))
llvm.add_symbol("mrta_ndtri", get_cython_function_address(_SPECIAL, "ndtri"))
_ndtr = types.ExternalFunction("mrta_ndtr", types.float64(types.float64, types.intc))
_ndtri = types.ExternalFunction("mrta_ndtri", types.float64(types.float64, types.intc))

BELOW_ONE = float(np.nextafter(1.0, 0.0))


@njit(cache=True)
def ndtr(x: float) -> float:
    """The standard normal CDF (SciPy's)."""
    return _ndtr(x, 0)


@njit(cache=True)
def ndtri(p: float) -> float:
    """The standard normal quantile (SciPy's)."""
    return _ndtri(p, 0)


@njit(cache=True, inline="always")
def truncated_time(mean: float, noise_std: float, low_time: float, uniform: float) -> float:
    """The noise law, written once: ``N(mean, noise_std)`` truncated below at ``low_time``, by inverse CDF of
    ``uniform``. A uniform just below 1 can round the quantile's argument to 1, where it is infinite: it stays
    below."""
    low = ndtr((low_time - mean) / noise_std)
    time = mean + noise_std * ndtri(min(low + uniform * (1.0 - low), BELOW_ONE))
    return max(time, low_time)


@njit(cache=True)
def robot_time(mean: float, uniform: float, noise_std: float, min_time_fraction: float) -> float:
    """One robot's time with mean ``mean``: the law truncated at ``min_time_fraction * mean`` (``mean`` itself
    without noise)."""
    if noise_std == 0.0:
        return mean
    return truncated_time(mean, noise_std, min_time_fraction * mean, uniform)


@njit(cache=True)
def time_given_elapsed(mean: float, elapsed: float, uniform: float, noise_std: float, min_time_fraction: float):
    """:func:`robot_time`'s law, given that the work has lasted ``elapsed`` already (truncated there too)."""
    if noise_std == 0.0:
        return mean
    return truncated_time(mean, noise_std, max(min_time_fraction * mean, elapsed), uniform)


@njit(cache=True)
def travel(origin, group, transfer_time, depot_transfer_time):
    """The travel rule, written once: from location ``origin`` to a task of ``group``, nothing within a group,
    ``depot_transfer_time`` from the depot (the one location that is no group, :data:`mrta.execution.DEPOT`,
    negative; this module reads only its sign, so that :mod:`mrta.execution` may import it), ``transfer_time``
    between groups. Scalars; :func:`travel_times` broadcasts it over arrays."""
    if origin == group:
        return 0.0
    return depot_transfer_time if origin < 0 else transfer_time


@njit(cache=True)
def _travel_flat(origins, groups, transfer_time, depot_transfer_time):
    out = np.empty(origins.size)
    for i in range(origins.size):
        out[i] = travel(origins[i], groups[i], transfer_time, depot_transfer_time)
    return out


def travel_times(origins, groups, transfer_time: float, depot_transfer_time: float) -> np.ndarray:
    """:func:`travel` broadcast over arrays of origins and groups, from Python. (Not a ``vectorize`` ufunc: one
    with a signature compiles when its module is imported, which every import of the core then paid.)"""
    o, g = np.broadcast_arrays(np.asarray(origins, dtype=np.int64), np.asarray(groups, dtype=np.int64))
    flat = _travel_flat(o.ravel(), g.ravel(), float(transfer_time), float(depot_transfer_time))
    return flat.reshape(o.shape)


@njit(cache=True, inline="always")
def nearest_free(location: np.ndarray, free: np.ndarray, group: int, transfer_time: float,
                 depot_transfer_time: float) -> int:  # fmt: skip
    """Which free robot a coalition for ``group`` takes next, written once: the nearest by :func:`travel`, the
    lowest id among equals (``-1`` if none is free)."""
    best, best_travel = -1, 0.0
    for robot in range(free.size):
        if free[robot]:
            away = travel(location[robot], group, transfer_time, depot_transfer_time)
            if best < 0 or away < best_travel:
                best, best_travel = robot, away
    return best
