"""Neural components of the learned scheduler: the hierarchical-attention GNN layers."""

from mrta.nn.layers import AttentionPooling, TaskAttentionConv, mlp

__all__ = ["AttentionPooling", "TaskAttentionConv", "mlp"]
