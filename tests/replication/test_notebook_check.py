import json
from pathlib import Path

from mrta.replication import notebook_check
from mrta.replication.notebook_check import check


def notebook(code: str, outputs: list[dict]) -> dict:
    cell = {"cell_type": "code", "source": [code], "metadata": {}, "outputs": outputs, "execution_count": 1}
    return {"cells": [cell], "metadata": {}, "nbformat": 4, "nbformat_minor": 5}


def write(path, nb):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(nb))


def test_a_drawing_notebook_without_an_inline_image_is_reported(tmp_path):
    source, executed = tmp_path / "notebooks", tmp_path / "out"
    write(source / "a.ipynb", notebook("plots.figure4(x)", []))
    write(executed / "a.ipynb", notebook("plots.figure4(x)", [{"output_type": "stream", "text": ["ok"]}]))
    assert check(executed, source) == [f"{executed / 'a.ipynb'}: draws figures but shows none inline"]
    image = {"output_type": "display_data", "data": {"image/png": "AAAA", "text/plain": ["<Figure>"]}}
    write(executed / "a.ipynb", notebook("plots.figure4(x)", [image]))
    assert check(executed, source) == []
    write(executed / "a.ipynb", notebook("plots.figure4(x)", [image, image]))  # once by plt.show, again by Image()
    assert check(executed, source) == [f"{executed / 'a.ipynb'}: shows the same figure twice"]


def test_errors_stray_warnings_and_missing_copies_are_reported(tmp_path):
    source, executed = tmp_path / "notebooks", tmp_path / "out"
    write(source / "a.ipynb", notebook("print(1)", []))
    write(source / "b.ipynb", notebook("print(2)", []))
    warning = {"output_type": "stream", "name": "stderr", "text": ["TqdmWarning: IProgress not found."]}
    error = {"output_type": "error", "ename": "ValueError", "evalue": "bad", "traceback": []}
    write(executed / "a.ipynb", notebook("print(1)", [warning, error]))
    found = check(executed, source)
    assert any("'IProgress not found'" in f for f in found) and any("ValueError: bad" in f for f in found)
    assert any("b.ipynb: missing" in f for f in found)


def test_every_notebook_declares_the_parameters_make_reproduce_passes_to_all():
    """papermill infers the parameters from the tagged cell; a comment it cannot parse hides them (as once in 00)."""
    from pathlib import Path

    import papermill

    for path in sorted(Path("notebooks").glob("*.ipynb")):
        declared = papermill.inspect_notebook(str(path))
        assert {"quick", "out_dir", "made_by"} <= set(declared), path


def test_a_figure_wider_than_a_page_is_reported(tmp_path):
    from PIL import Image

    Image.new("RGB", (notebook_check.WIDEST + 1, 10)).save(tmp_path / "wide.png")
    Image.new("RGB", (notebook_check.WIDEST, 3000)).save(tmp_path / "tall.png")
    assert notebook_check.too_wide(tmp_path) == [f"{tmp_path / 'wide.png'}: 2001 x 10 pixels, wider than 2000"]


def test_the_committed_figures_read_at_a_page_s_width():
    assert notebook_check.too_wide(Path(__file__).resolve().parents[2] / "results") == []


def test_every_cell_of_every_notebook_has_an_id():
    # nbformat 4.5 requires them; a cell without one warns on every read and will be refused.
    import json
    from pathlib import Path

    missing = [f"{path.name} cell {i}" for path in sorted(Path("notebooks").glob("*.ipynb"))
               for i, cell in enumerate(json.loads(path.read_text())["cells"]) if "id" not in cell]  # fmt: skip
    assert not missing
