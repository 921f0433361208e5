# Made by `python -m mrta.replication dependencies` from mrta/replication/artifacts.py: do not edit.
# Each executed notebook after those whose files it reads or that train the checkpoints it reads.
$(OUT)/02_table1.ipynb: $(OUT)/01_training.ipynb
$(OUT)/03_table2.ipynb: $(OUT)/01_training.ipynb
$(OUT)/04_figure4.ipynb: $(OUT)/01_training.ipynb
$(OUT)/05_baselines.ipynb: $(OUT)/00_calibration.ipynb $(OUT)/01_training.ipynb $(OUT)/02_table1.ipynb $(OUT)/04_figure4.ipynb
$(OUT)/06_ablation.ipynb: $(OUT)/01_training.ipynb
$(OUT)/07_client.ipynb: $(OUT)/02_table1.ipynb $(OUT)/05_baselines.ipynb
$(OUT)/08_generalization.ipynb: $(OUT)/00_calibration.ipynb $(OUT)/01_training.ipynb
$(OUT)/09_dagger.ipynb: $(OUT)/01_training.ipynb $(OUT)/05_baselines.ipynb
$(OUT)/11_verdict.ipynb: $(OUT)/00_calibration.ipynb $(OUT)/01_training.ipynb $(OUT)/02_table1.ipynb $(OUT)/03_table2.ipynb $(OUT)/04_figure4.ipynb $(OUT)/05_baselines.ipynb $(OUT)/06_ablation.ipynb $(OUT)/07_client.ipynb $(OUT)/08_generalization.ipynb $(OUT)/09_dagger.ipynb $(OUT)/10_optimality.ipynb $(OUT)/12_self_improvement.ipynb
$(OUT)/12_self_improvement.ipynb: $(OUT)/05_baselines.ipynb
