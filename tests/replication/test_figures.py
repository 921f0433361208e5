"""The replication's figures draw what their rows say (tiny hand-made rows)."""

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from mrta.evaluate import EpisodeRecord  # noqa: E402
from mrta.replication import figures  # noqa: E402


def record(method, groups, instance, value):
    return EpisodeRecord(method, 20, groups, instance, 0, value, value, 10, 0.1)


def test_versus_figure_draws_each_methods_paired_difference_in_percent():
    rows = [record("srpt", g, i, 100.0 + i) for g in (25, 30) for i in range(3)]
    rows += [record("cpath", g, i, 110.0 + i) for g in (25, 30) for i in range(3)]  # +10 on a mean of 101
    ax = figures.versus_figure(rows, ["cpath", "extended"], "srpt", {"srpt": "SRPT"})
    (line,) = [line for line in ax.get_lines() if line.get_label() == "cpath"]
    assert line.get_xdata().tolist() == [25, 30]
    assert np.allclose(line.get_ydata(), 100 * 10 / 101)
    assert "SRPT (reference)" in [line.get_label() for line in ax.get_lines()]


def test_the_gap_figure_uses_a_log_axis_from_the_bound():
    table = [{"scale": "5x5", "random_gap": 43.0, "random_gap_ci95": 1.0, "srpt_gap": 0.45, "srpt_gap_ci95": 0.02}]
    ax = figures.gap_figure(table, ["random", "srpt"], {})
    assert ax.get_yscale() == "log"
    tops = sorted(p.get_y() + p.get_height() for p in ax.patches)
    assert tops == pytest.approx([1.45, 44.0])


def test_many_training_curves_wrap_into_rows_a_page_wide(tmp_path):
    import pandas as pd

    from mrta.plots import save_figure

    log = pd.DataFrame({"iteration": [1, 2, 3, 4], "train/average_completion": [9.0, 8.0, 7.0, 6.0],
                        "validation/average_completion": [None, 8.5, None, 6.5],
                        "train/phase": ["imitation"] * 4})  # fmt: skip
    axes = figures.training_curves({f"run {i}": log for i in range(9)}, {"run 0": {"srpt": 7.0}})
    assert len(axes) == 9 and len(axes[0].figure.axes) == 9  # three rows of four, the last with one panel
    (path,) = save_figure(axes[0], tmp_path / "curves.png")
    from PIL import Image

    width, height = Image.open(path).size
    assert width <= 2000 and height > width / 2
