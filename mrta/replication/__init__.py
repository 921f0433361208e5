"""The replication of one paper, as a user of the library: its reported numbers (:mod:`.paper`), the simulator's
calibration to them (:mod:`.calibrate`), the experiments behind Tables I-II and Figure 4 (:mod:`.experiments`),
the strong baselines and bounds beside them (:mod:`.beyond`), the verdict per claim (:mod:`.verdict`) and the
check of the executed notebooks (:mod:`.notebook_check`). Nothing in the library imports from here."""
