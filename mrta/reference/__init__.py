"""The pure-Python implementation the compiled core replaced, kept as the reference the tests check the core
against and the baseline of ``make bench``'s speed-ups (:mod:`mrta.reference.sim`, :mod:`mrta.reference.rules`)."""
