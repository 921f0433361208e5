"""The experiments, one module per table or study, each a set of functions its notebook calls: the calibration
(:mod:`.calibrate`, notebook 00), the paper's Tables I-II and Figure 4 (:mod:`.paper_tables`, 02-04), the strong
classical schedulers and bounds beside them (:mod:`.strong`, 05), the ablation, the training seeds and the robot head
(:mod:`.ablation`, :mod:`.training_seeds`, :mod:`.robot_head`, 06), the paper's training budget
(:mod:`.paper_budget`, 01), the Gymnasium env's reference client (:mod:`.client`, 07), the learned policies off their
training distribution (:mod:`.generalization`, 08), and the DAgger policy against the search it imitates
(:mod:`.dagger` with :mod:`.imitation`, :mod:`.headroom` and :mod:`.search_samples`, 09).

They read the vocabulary (:mod:`mrta.replication.methods`), the registry (:mod:`mrta.replication.runs`) and the
paper's numbers (:mod:`mrta.replication.paper`), and not each other's constants."""
