"""The paper's reported numbers, as data, with their source.

Source: "A Learning Approach to Multi-robot Task Allocation with Priority
Constraints and Uncertainty", Tables I and II (Section V-B). Figure 4 is an image
whose values the text does not give; only its claim is recorded.
"""

from __future__ import annotations

from mrta.schedulers import PAPER_SCHEDULERS

SCALES: tuple[tuple[int, int], ...] = ((5, 5), (10, 10), (15, 15), (20, 20))
"""Table I/II scales as (robots, task groups)."""

BASELINES: tuple[str, ...] = PAPER_SCHEDULERS
"""The paper's three baselines of Table I, by their registry names."""

TABLE1_AVERAGE_COMPLETION: dict[str, tuple[float, ...]] = {
    "random": (59083.2, 82585.3, 108738.0, 133422.5),
    "gch": (51706.7, 72879.3, 91227.8, 106195.0),
    "mininterfere": (55607.6, 51951.2, 51648.9, 50971.3),
    "ours": (49079.7, 49807.2, 49337.5, 48895.8),
}
"""Average task-group completion time per scale, 50 instances each (Table I)."""

TABLE2_DECISION_MS: dict[str, tuple[float, ...]] = {
    "random": (1.3, 1.4, 1.4, 1.4),
    "gch": (1.4, 1.4, 1.6, 1.9),
    "mininterfere": (1.3, 1.4, 1.7, 1.8),
    "ours": (5.0, 5.4, 5.8, 5.9),
}
"""Average solution time per task in ms (Table II)."""

TABLE2_HARDWARE = "Intel i9-9900k CPU + NVIDIA RTX 3090"

FIGURE4_GROUPS: tuple[int, ...] = tuple(range(25, 81, 5))
"""Figure 4: 20 robots, 25..80 task groups; the policy trained at 20x20 against the best baseline."""

TRAINING_ITERATIONS = 12000
"""REINFORCE iterations per scale in the paper."""
