"""The checkpoint's companions: the training log and what a run (with its curriculum) cost."""

from mrta.training.checkpoint import read_log
from mrta.training.logs import TrainingCost, run_cost


def test_training_cost_follows_the_curriculum_back_to_its_start(tmp_path):
    start, follow = tmp_path / "start.pt", tmp_path / "follow.pt"
    start.with_suffix(".csv").write_text("iteration,time/seconds\n1,3600\n")
    start.with_suffix(".config.json").write_text('{"iterations": 1, "init_from": ""}')
    follow.with_suffix(".csv").write_text("iteration,time/seconds\n1,1800\n2,1800\n")
    follow.with_suffix(".config.json").write_text(f'{{"iterations": 5, "init_from": "{start}"}}')
    assert run_cost(follow) == TrainingCost(3, 6, 2.0)
    assert run_cost(follow).iterations_text() == "3 of 6 (still training)"
    assert run_cost(start) == TrainingCost(1, 1, 1.0)
    assert run_cost(start).iterations_text() == "1"
    start.with_suffix(".config.json").write_text(f'{{"iterations": 1, "init_from": "{follow}"}}')  # a cycle ends
    assert run_cost(follow) == TrainingCost(3, 6, 2.0)


def test_the_log_reads_as_a_table(tmp_path):
    (tmp_path / "run.csv").write_text("iteration,time/seconds,validation/average_completion\n1,2.0,\n2,3.0,40.5\n")
    log = read_log(tmp_path / "run.pt")
    assert list(log["iteration"]) == [1, 2] and log["validation/average_completion"].isna().tolist() == [True, False]
