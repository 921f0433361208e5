"""The replication of one paper, as a user of the library.

Its floor: the paper's reported numbers (:mod:`.paper`), the one vocabulary of methods and scales (:mod:`.methods`),
the registry of training runs (:mod:`.runs`) and their checkpoints (:mod:`.checkpoints`), the manifest of result
files (:mod:`.artifacts`). Above it, one module per experiment (:mod:`.experiments`); on top, the verdict per claim
(:mod:`.claims`), the results page (:mod:`.report`), the figures (:mod:`.figures`), the check of the executed
notebooks (:mod:`.notebook_check`) and the commands (``python -m mrta.replication``, :mod:`.commands`).
Nothing in the library imports from here (``tests/test_package.py`` checks it)."""
