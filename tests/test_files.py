"""Atomic writes and output checks."""

from __future__ import annotations

import pytest

from mrta.files import OutputError, atomic_write_text, check_output


def test_writes_never_replace_a_file_that_appeared_meanwhile(tmp_path):
    target = tmp_path / "out.csv"
    checked = check_output(target)  # nothing there yet
    target.write_text("another process\n")
    with pytest.raises(OutputError, match="exists already"):
        atomic_write_text(checked.target, "ours\n", replace=False)
    assert target.read_text() == "another process\n" and [p.name for p in tmp_path.iterdir()] == ["out.csv"]
