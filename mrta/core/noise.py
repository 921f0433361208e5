"""The execution noise law, compiled: :meth:`~mrta.execution.ExecutionModel.robot_times` and
:meth:`~mrta.execution.ExecutionModel.time_given_elapsed` in the same operations, in the same order.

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


@njit(cache=True)
def robot_time(mean: float, uniform: float, noise_std: float, min_time_fraction: float) -> float:
    """One robot's time: ``N(mean, noise_std)`` truncated below at ``min_time_fraction * mean``, by inverse CDF."""
    if noise_std == 0.0:
        return mean
    floor = min_time_fraction * mean
    low = ndtr((floor - mean) / noise_std)
    time = mean + noise_std * ndtri(min(low + uniform * (1.0 - low), BELOW_ONE))
    return max(time, floor)


@njit(cache=True)
def time_given_elapsed(mean: float, elapsed: float, uniform: float, noise_std: float, min_time_fraction: float):
    """:func:`robot_time`'s law, given that the work has lasted ``elapsed`` already."""
    if noise_std == 0.0:
        return mean
    low_time = max(min_time_fraction * mean, elapsed)
    low = ndtr((low_time - mean) / noise_std)
    time = mean + noise_std * ndtri(min(low + uniform * (1.0 - low), BELOW_ONE))
    return max(time, low_time)
