"""``python -m mrta.replication``: its commands under the mrta command's rules."""

from filelock import FileLock

from mrta.replication import runs
from mrta.replication.checkpoints import in_repository
from mrta.replication.commands import main


def test_train_refuses_unknown_runs_in_one_line(capsys):
    assert main(["train", "7x7"]) == 2
    err = capsys.readouterr().err
    assert (
        err.count("\n") == 1
        and "python -m mrta.replication train: error: train '7x7': unknown; the runs are 5x5" in err
    )


def test_train_leaves_a_complete_run_alone_even_while_another_run_holds_its_lock(capsys):
    assert main(["train", "5x5"]) == 0  # complete: it says so and writes nothing
    assert "5x5.pt: complete at 500 iterations, nothing to do" in capsys.readouterr().out
    shipped = in_repository(runs.run("5x5").path)
    lock = shipped.parent / f".{shipped.name}.lock"
    try:
        with FileLock(lock, timeout=0):  # two plans sharing a finished start
            assert main(["train", "5x5"]) == 0
    finally:
        lock.unlink(missing_ok=True)  # this test's own lock file, not left among the shipped checkpoints
    assert "complete at 500 iterations, nothing to do" in capsys.readouterr().out


def test_check_notebooks_names_what_is_missing(tmp_path, capsys):
    assert main(["check-notebooks", str(tmp_path / "nowhere")]) == 2
    assert "not a folder of executed notebooks" in capsys.readouterr().err
    assert main(["check-notebooks", str(tmp_path)]) == 1
    assert "00_calibration.ipynb: missing" in capsys.readouterr().out
