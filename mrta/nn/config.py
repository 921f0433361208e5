"""The policy network's sizes and options (:class:`PolicyConfig`) and the shipped networks' configurations, apart
from :mod:`mrta.nn.policy` so that reading or checking them (the command line's options, a run's recipe) loads no
torch."""

from __future__ import annotations

from dataclasses import dataclass, replace

from mrta.settings import setting

MAX_CHANNELS = 1024
"""The widest embedding or hidden layer a :class:`PolicyConfig` accepts (the paper's and the extended networks use
32, the DAgger one 96)."""


@dataclass(frozen=True)
class PolicyConfig:
    """Sizes and options of the policy network."""

    embed_channels: int = setting(32, "size of the task, group and global embeddings", 1, MAX_CHANNELS)
    hidden_channels: int = setting(32, "width of every MLP's three hidden layers", 1, MAX_CHANNELS)
    message_norm: bool = setting(
        True,
        "layer-normalize successors' embeddings before the task level's message MLP (an addition to "
        "the paper that keeps embeddings bounded however deep the DAG; see TaskAttentionConv)",
    )
    free_robot_input: bool = setting(
        True,
        "the state's free robots (Section IV-B: 'the list of available robots') enter both heads and "
        "the chosen group's busy robots the robot head; off: the first checkpoints' network, which saw free "
        "robots only through the masks",
    )
    decision_features: bool = setting(
        False,
        "the extended policy (ours): the heads also read the decision features (mrta.nn.encode), the "
        "chosen task's embedding and, per p, the coalition it gives and its nominal time",
    )
    rule_advice: bool = setting(
        False,
        "with decision features: also srpt's advice (its first task, priority rank and coalition size), "
        "so that the network learns where to depart from the strongest classical rule (residual learning)",
    )

    def __post_init__(self) -> None:
        for name in ("embed_channels", "hidden_channels"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name}: expected a positive integer, got {value!r}")
            if value > MAX_CHANNELS:
                raise ValueError(
                    f"{name}: at most {MAX_CHANNELS} (the network's size grows with its square), got {value}"
                )
        for name in ("message_norm", "free_robot_input", "decision_features", "rule_advice"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name}: expected true or false, got {getattr(self, name)!r}")
        if self.rule_advice and not self.decision_features:
            raise ValueError("rule_advice: needs decision_features")


EXTENDED_POLICY = PolicyConfig(decision_features=True, rule_advice=True)
"""The extended policy's network (ours): the paper's with the decision features and srpt's advice."""
DAGGER_POLICY = replace(EXTENDED_POLICY, embed_channels=96, hidden_channels=96)
"""The DAgger policy's network (ours): the extended one, three times as wide (fine-tuned by DAgger, the 32-wide
extended policy hardly changed its greedy decisions without noise; see notebook 09)."""

__all__ = ["DAGGER_POLICY", "EXTENDED_POLICY", "MAX_CHANNELS", "PolicyConfig"]
