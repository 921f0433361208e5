"""Seeds: what a valid one is, and the one way a seed is derived from several numbers.

Every random draw of the package comes from an explicit seed. A seed is a non-negative
integer up to :data:`MAX_SEED` (what ``torch.manual_seed`` and numpy both take); a tuple of
them (an instance index, an iteration) is mixed into one by :func:`derive_seed`.
"""

from __future__ import annotations

from collections.abc import Sequence

MAX_SEED = 2**63 - 1
"""The largest seed anywhere in the package."""


def check_seed(seed: object, what: str = "seed") -> int:
    """``seed`` as an int in ``[0, MAX_SEED]``; anything else is a ``ValueError`` naming ``what``."""
    import numpy as np  # here, not at the top: the CLI imports this module before it handles Ctrl-C

    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or not 0 <= seed <= MAX_SEED:
        raise ValueError(f"{what} must be an integer from 0 to 2**63 - 1, got {seed!r}")
    return int(seed)


def check_seeds(seeds: Sequence[int]) -> tuple[int, ...]:
    """Noise seeds: at least one, each valid, none twice (a repeated seed repeats its episodes and shrinks the CI)."""
    if isinstance(seeds, (str, bytes)) or not isinstance(seeds, Sequence):
        raise TypeError(f"seeds must be a sequence of seeds, got {seeds!r}")
    checked = tuple(check_seed(s, "seeds: each seed") for s in seeds)
    if not checked:
        raise ValueError("seeds: give at least one seed")
    repeated = sorted({s for s in checked if checked.count(s) > 1})
    if repeated:
        raise ValueError(f"seeds: {', '.join(map(str, repeated))} given more than once (each seed is one episode)")
    return checked


def derive_seed(entropy: int | Sequence[int] | None) -> int:
    """One seed in ``[0, MAX_SEED]`` mixed from ``entropy`` by numpy's ``SeedSequence``."""
    import numpy as np

    return int(np.random.SeedSequence(entropy).generate_state(1, dtype=np.uint64)[0] >> 1)
