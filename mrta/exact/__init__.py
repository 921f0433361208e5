"""Exact schedules of the noise-free problem in the simulator's own semantics, and hindsight bounds under noise
(our addition to the paper): a CP-SAT model (:mod:`mrta.exact.model`), its solutions replayed as the simulator's
actions (:mod:`mrta.exact.replay`), and the solving protocol (:mod:`mrta.exact.solve`)."""

from mrta.exact.replay import Assignment, Replay, assignments_of, replay
from mrta.exact.solve import ExactResult, solve

__all__ = ["Assignment", "ExactResult", "Replay", "assignments_of", "replay", "solve"]
