"""The replication of one paper, as a user of the library: its reported numbers (:mod:`.paper`), the simulator's
calibration to them (:mod:`.calibrate`), the shipped training runs (:mod:`.runs`), the experiments behind Tables
I-II and Figure 4 (:mod:`.paper_tables`), the strong baselines and bounds beside them (:mod:`.baselines`), the
ablation and the training seeds (:mod:`.ablation`, :mod:`.training_seeds`), the Gymnasium env's reference client
(:mod:`.client`), the verdict per claim and the report (:mod:`.claims`, :mod:`.report`), the check of the
executed notebooks (:mod:`.notebook_check`) and its commands (``python -m mrta.replication``, :mod:`.commands`).
Nothing in the library imports from here (``tests/test_package.py`` checks it)."""
