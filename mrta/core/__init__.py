"""The compiled simulation core (numba): the state as flat arrays, the event logic, the classical rules and
rollouts, each written once. :class:`mrta.sim.MRTAEnv` is its Python interface; nothing here knows about
observations' Python objects or schedulers' classes.

Compiled functions are cached on disk (numba's cache: beside the sources, or in the user's cache folder when the
install is read-only; ``NUMBA_CACHE_DIR`` chooses another), so only the first process compiles.
"""
