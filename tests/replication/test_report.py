"""The report renders the judged claims once, for results/README.md and the README block."""

import pytest

from mrta.replication import report
from mrta.replication.checkpoints import in_repository
from mrta.replication.claims import Claim


def test_readme_block_is_replaced_between_markers(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(f"intro\n{report.README_BEGIN}\nold\n{report.README_END}\nrest\n")
    report.update_readme(readme, "new table")
    assert readme.read_text() == f"intro\n{report.README_BEGIN}\nnew table\n{report.README_END}\nrest\n"
    readme.write_text("no markers")
    with pytest.raises(ValueError, match="no <!-- results:begin -->"):
        report.update_readme(readme, "x")


def test_a_claim_reads_the_same_wherever_it_is_shown():
    paper_claim = Claim("C1", "The policy beats the baselines.", True, "15% at 5x5")
    ours = Claim("O1", "Ours beats srpt.", False, "+9.6% at 5x5", ours=True)
    assert paper_claim.line() == "- **C1, reproduced.** The policy beats the baselines. 15% at 5x5."
    assert ours.line() == "- **O1 (ours), does not hold.** Ours beats srpt. +9.6% at 5x5."


def test_a_made_by_line_names_make_only_when_make_made_it():
    made = report.provenance("02_table1", "make reproduce", instances=50, checkpoints_dir="results/checkpoints")
    assert made == "make reproduce (notebooks/02_table1.ipynb, instances=50, checkpoints_dir=results/checkpoints)"
    by_hand = report.provenance("04_figure4", "", instances=3, checkpoint="mine/20x20.pt")
    assert by_hand == "papermill notebooks/04_figure4.ipynb, run by hand with instances=3, checkpoint=mine/20x20.pt"
    assert "make" not in by_hand


def test_the_results_page_says_which_files_a_run_did_not_make(tmp_path, monkeypatch):
    monkeypatch.setattr(report, "_claim_lines", lambda results: [])
    monkeypatch.setattr(report, "calibration_summary", lambda results: "fit")
    monkeypatch.setattr(report, "training_summary", lambda checkpoints: "runs")
    (tmp_path / "table1.md").write_text("TABLE ONE")
    page = report.markdown(tmp_path, "make reproduce", tmp_path)
    assert "TABLE ONE" in page and report.CONVENTION in page
    assert "*Not made by this run: no figure4.md.*" in page and "*Not made by this run: no figure4.png.*" in page


def test_the_training_summary_names_every_stage_of_the_shipped_dagger_policies(tmp_path):
    from mrta.replication import methods, runs

    summary = report.training_summary(in_repository(runs.CHECKPOINTS))
    stage, relabelled = runs.run("dagger/5x5"), runs.run("dagger/10x10-from-20x20")
    assert f"{methods.label(stage.method)} 5x5: " in summary  # the 5x5 stage the curriculum starts from
    assert f"{methods.label(relabelled.method)} 10x10: " in summary  # the 10x10 policy's own DAgger stage
    assert f"{methods.label(relabelled.method)} 5x5: " not in summary  # dagger/5x5-from-20x20: no policy continues it
    for scale in runs.SCALES:
        assert f"DAgger policy (ours) {scale}: " in summary
    assert report.training_summary(tmp_path).count("no checkpoint") == summary.count("\n") + 1


def test_notebook_times_read_papermills_durations_and_leave_out_the_verdict(tmp_path):
    import json

    from mrta.replication.report import notebook_times

    assert notebook_times(tmp_path) == "*No executed notebook here.*"
    for name, seconds in (("00_calibration", 120.4), ("05_baselines", 600.0), ("11_verdict", 9.0)):
        (tmp_path / f"{name}.ipynb").write_text(json.dumps({"metadata": {"papermill": {"duration": seconds}}}))
    (tmp_path / "01_training.ipynb").write_text(json.dumps({"metadata": {}}))  # run by hand: no duration
    text = notebook_times(tmp_path)
    assert text.startswith("00_calibration 120 s, 05_baselines 600 s; 12 min in all, 11_verdict not counted"), text


def test_seed_summary_reads_the_spread_rows_only():
    rows = [
        {"scale": "20x20", "policy": "extended", "seed": "0", "mean": "37000"},
        {"scale": "20x20", "policy": "extended", "seed": "all", "mean": "37100.4", "ci95": "300.2", "std": "120.9",
         "vs_best": "-0.0151", "best_classical": "srpt", "seeds_better": "2", "seeds": "3"},
    ]  # fmt: skip
    text = report.seed_summary(rows)
    assert text == (
        "at 20x20, the mean over training seeds with a 95% t-interval over seeds: "
        "extended policy 37100 ± 300 (std 121; -1.5% vs srpt, 2 of 3 seeds better)."
    )
    assert report.seed_summary(rows[:1]) == "fewer than two training seeds of any policy."
