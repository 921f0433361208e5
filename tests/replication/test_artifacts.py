"""The manifest of result files: each file once, every notebook writing and reading only what it declares."""

import json
import re
from pathlib import Path

import pytest

from mrta.replication import artifacts, runs

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))


def code_of(notebook: Path) -> str:
    cells = json.loads(notebook.read_text())["cells"]
    return "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")


def test_each_file_has_one_entry_and_every_writer_is_a_notebook():
    names = [a.name for a in artifacts.ARTIFACTS]
    assert len(names) == len(set(names))
    writers = {a.notebook for a in artifacts.ARTIFACTS} - {"make"}
    assert writers <= {p.stem for p in NOTEBOOKS}
    assert {a.name for a in artifacts.ARTIFACTS if a.notebook == "make"} == set(artifacts.BY_TARGETS)
    for reads in artifacts.READS.values():
        for name in reads:
            artifacts.artifact(name)  # every read is of a file the manifest knows


def test_the_makefile_order_is_the_manifest_s():
    assert (ROOT / "notebooks" / "dependencies.mk").read_text() == artifacts.makefile_rules()
    assert "include notebooks/dependencies.mk" in (ROOT / "Makefile").read_text()


def test_make_help_names_every_documented_target():
    import shutil
    import subprocess

    if shutil.which("make") is None:
        pytest.skip("no make")
    listed = subprocess.run(["make", "-s", "-C", str(ROOT), "help"], capture_output=True, text=True, check=True).stdout
    documented = re.findall(r"^([a-z-]+):.*## ", (ROOT / "Makefile").read_text(), re.MULTILINE)
    assert [line.split()[1] for line in listed.splitlines()] == documented


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=lambda p: p.stem)
def test_a_notebook_names_its_files_through_the_manifest(notebook):
    code = code_of(notebook)
    assert f'artifacts.NotebookFiles(out_dir, "{notebook.stem}")' in code
    written = re.findall(r'files(?:\.write)?\(f?"([^"]+)"', code) + [
        f"{s}.png" for s in re.findall(r'files\.figure\(f?"([^"]+)"', code)
    ]
    read = re.findall(r'files\.read\(f?"([^"]+)"', code)
    fields = {"{scale}": "10x10", "{seed_scale}": "20x20", "{key}": "noise_free", "{stem}": "training_curves"}
    for name in written:
        for field, value in fields.items():
            name = name.replace(field, value)
        assert artifacts.artifact(name).notebook == notebook.stem, name
    for name in read:
        for field, value in fields.items():
            name = name.replace(field, value)
        assert artifacts.read_path("results", notebook.stem, name)
    # no result file named outside the manifest's helpers
    assert not re.search(r'out(_dir)? / "', code)


def test_a_notebook_may_write_and_read_only_its_own_files(tmp_path):
    files = artifacts.NotebookFiles(tmp_path, "02_table1")
    assert files("table1.csv") == tmp_path / "table1.csv"
    with pytest.raises(artifacts.ManifestError, match="written by 05_baselines, not 02_table1"):
        files("strength.csv")
    with pytest.raises(artifacts.ManifestError, match="not a result file of the manifest"):
        files("table_one.csv")
    with pytest.raises(artifacts.ManifestError, match="not among 02_table1's reads"):
        files.read("calibration.json")
    assert files.write("table1.md", "| a |\n").read_text() == "| a |\n"


def test_fields_match_one_file_per_value(tmp_path):
    for name in ("seeds_20x20.csv", "seeds_10x10.csv", "seeds_20x20.md", "seeds_10x10.md", "seedsx.csv"):
        (tmp_path / name).write_text("")
    assert [p.name for p in artifacts.found(tmp_path, "seeds_{scale}.csv")] == ["seeds_10x10.csv", "seeds_20x20.csv"]
    titles = [t for t, table, _ in artifacts.sections(tmp_path) if table.startswith("seeds_")]
    assert titles == ["Beyond the paper (ours): three training seeds at 10x10",
                      "Beyond the paper (ours): three training seeds at 20x20"]  # fmt: skip


def test_any_notebook_target_comes_after_the_notebooks_it_reads_or_that_train_its_checkpoints():
    assert artifacts.writers("05_baselines") == ["00_calibration", "01_training", "02_table1", "04_figure4"]
    assert artifacts.writers("09_dagger") == ["01_training", "05_baselines"]  # search_samples_episodes.csv is make's
    assert artifacts.writers("02_table1") == ["01_training"]  # RETRAIN=1: the paper policy trained first
    assert artifacts.writers("00_calibration") == [] and artifacts.writers("01_training") == []
    trained = {g for groups in artifacts.TRAINS.values() for g in groups}
    assert trained <= set(runs.GROUPS) and {g for gs in artifacts.CHECKPOINTS_READ.values() for g in gs} <= set(
        runs.GROUPS
    )


def test_the_repository_root_is_found_from_the_notebooks_folder_and_elsewhere(tmp_path, monkeypatch):
    from mrta.replication.artifacts import repository_root, use_repository_root

    root = Path(__file__).resolve().parents[2]
    assert repository_root(root / "notebooks") == root == repository_root(root)
    assert repository_root(tmp_path) == root  # outside any checkout: the one the package was imported from
    monkeypatch.chdir(root / "notebooks")
    assert use_repository_root() == root and Path.cwd() == root
