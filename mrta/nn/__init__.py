"""Neural components of the learned scheduler: the hierarchical-attention GNN layers.

The layers load on first use (PEP 562), so that :mod:`mrta.nn.config` loads without torch.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from mrta.nn.layers import AttentionPooling, TaskAttentionConv, mlp

__all__ = ["AttentionPooling", "TaskAttentionConv", "mlp"]


def __getattr__(name: str) -> object:
    if name in __all__:
        from mrta.nn import layers

        return getattr(layers, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
