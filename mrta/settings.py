"""Config fields that document themselves: :func:`setting`, a dataclass field with its help and accepted range as
metadata, from which the command line builds its options and the configs validate themselves."""

from __future__ import annotations

from dataclasses import field
from typing import Any


def setting(default: Any, help: str, low: float | None = None, high: float | None = None, **extra: Any):
    """A config field with its ``help`` and accepted range ``[low, high]`` as metadata (``positive``: ``low``
    excluded; ``choices``: the accepted values, named at validation)."""
    return field(default=default, metadata={"help": help, "low": low, "high": high, **extra})
