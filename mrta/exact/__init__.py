"""Exact schedules of the noise-free problem in the simulator's own semantics, and hindsight bounds under noise
(our addition to the paper): a branch and bound over the simulator's actions (:mod:`mrta.exact.search`), from a
reset or any state, and as a scheduler that replans by it at every decision (:mod:`mrta.exact.replan`), the
solving protocol and the hindsight searches, plain and penalized (:mod:`mrta.exact.solve`,
:mod:`mrta.exact.penalty`), the benchmark files
(:mod:`mrta.exact.protocol`), and a CP-SAT formulation beside them (:mod:`mrta.exact.cpsat.model`, solved by
:mod:`mrta.exact.cpsat.solve`, its solutions replayed by :mod:`mrta.exact.cpsat.replay`)."""

from mrta.exact.penalty import PenaltyWeights
from mrta.exact.replan import ExactReplanning
from mrta.exact.search import SearchResult, branch_and_bound, search_from
from mrta.exact.solve import ExactResult, Hindsight, SolverSettings, hindsight, penalized_hindsight, play, solve

__all__ = ["ExactReplanning", "ExactResult", "Hindsight", "PenaltyWeights", "SearchResult", "SolverSettings",
           "branch_and_bound", "hindsight", "penalized_hindsight", "play", "search_from", "solve"]  # fmt: skip
