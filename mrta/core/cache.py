"""One memo per instance: what the core derives from an instance (its graph, its nominal tables, the arrays its
rules read) is kept while the instance lives and dropped with it.

Keyed by identity, with a weak reference to tell a live instance from a dead one whose id was reused: an
instance's value hash would walk all of its groups at every lookup, and two equal instances may as well be
derived twice.
"""

from __future__ import annotations

import weakref

_MEMOS: dict[int, tuple[weakref.ref, dict]] = {}


def memo(instance: object) -> dict:
    """The dict kept for ``instance`` while it lives (empty at first; callers key their entries by what they
    derive)."""
    entry = _MEMOS.get(id(instance))
    if entry is None or entry[0]() is not instance:
        key = id(instance)
        entry = (weakref.ref(instance, lambda _, key=key: _MEMOS.pop(key, None)), {})
        _MEMOS[key] = entry
    return entry[1]
