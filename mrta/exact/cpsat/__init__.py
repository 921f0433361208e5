"""The noise-free problem as a CP-SAT model in the simulator's semantics (:mod:`mrta.exact.cpsat.model`), its
solve (:mod:`mrta.exact.cpsat.solve`) and its solutions replayed as simulator actions
(:mod:`mrta.exact.cpsat.replay`): a second exact method beside the branch and bound."""
