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


def test_the_gap_figure_is_in_percent_with_a_weak_methods_bar_clipped_and_labelled():
    table = [{"scale": "5x5", "random_gap": 43.0, "random_gap_ci95": 1.0, "srpt_gap": 0.045, "srpt_gap_ci95": 0.002,
              "rollout_gap": 0.02, "rollout_gap_ci95": 0.001}]  # fmt: skip
    ax = figures.gap_figure(table, ["random", "srpt", "rollout"], {})
    assert ax.get_yscale() == "linear" and ax.get_xlabel() and "%" in ax.get_ylabel()
    tops = sorted(p.get_height() for p in ax.patches)
    top = ax.get_ylim()[1]
    assert tops[:2] == pytest.approx([2.0, 4.5]) and tops[2] < top < 43.0 * 100  # Random clipped at the top
    assert [t.get_text() for t in ax.texts] == ["4300%"]  # ... with its value written on it


def test_training_curves_share_one_legend_below_the_panels_and_take_titles():
    import pandas as pd

    log = pd.DataFrame({"iteration": [1, 2], "train/average_completion": [9.0, 8.0],
                        "validation/average_completion": [8.5, 6.5], "train/phase": ["rl", "rl"]})  # fmt: skip
    axes = figures.training_curves({"a/5x5": log, "b/5x5": log}, {"a/5x5": {"srpt": 7.0}}, titles={"a/5x5": "A"})
    assert [ax.get_legend() for ax in axes] == [None, None]  # no legend over a curve
    (legend,) = axes[0].figure.legends
    assert [t.get_text() for t in legend.get_texts()] == ["training episodes (moving mean)", "greedy, validation set",
                                                          "srpt, validation set"]  # fmt: skip
    assert [ax.get_title() for ax in axes] == ["A", "b/5x5"]


def test_figure4_says_what_the_paper_gives():
    summary = [{"groups": 25, "srpt_mean": 10.0, "srpt_ci95": 1.0}, {"groups": 30, "srpt_mean": 12.0, "srpt_ci95": 1.0}]
    ax = figures.figure4(summary, ["srpt"], {}, paper_note=figures.PAPER_FIGURE4)
    assert "time units" in ax.get_ylabel() and "no values" in ax.texts[0].get_text()


def test_the_gantt_chart_names_travel_and_tells_neighbouring_groups_apart():
    from mrta.observation import SchedulePart
    from mrta.plots import gantt, group_colour

    parts = [SchedulePart(0, 0, 0, 0.0, 1.0, 3.0), SchedulePart(1, 1, 1, 0.0, 0.0, 2.0)]
    ax = gantt(parts, 2)
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["group 0", "group 1", "travel (hatched)"]
    assert "time units" in ax.get_xlabel()
    from matplotlib.colors import rgb_to_hsv

    colours = [group_colour(g) for g in range(20)]
    assert len(set(colours)) == 20  # twenty groups, twenty colours
    # The first ten take ten hues: none is a paler twin of another (the same hue at another lightness).
    hues = [tuple(rgb_to_hsv(c[:3])[:2]) for c in colours[:10]]
    twins = [(a, b) for i, a in enumerate(hues) for b in hues[i + 1 :] if min(a[1], b[1]) > 0.1
             and min(abs(a[0] - b[0]), 1 - abs(a[0] - b[0])) < 0.02]  # fmt: skip
    assert not twins


def test_many_training_curves_wrap_into_rows_a_page_wide(tmp_path):
    import pandas as pd

    from mrta.plots import save_figure

    log = pd.DataFrame({"iteration": [1, 2, 3, 4], "train/average_completion": [9.0, 8.0, 7.0, 6.0],
                        "validation/average_completion": [None, 8.5, None, 6.5],
                        "train/phase": ["imitation"] * 4})  # fmt: skip
    references = {"run 0": {"srpt": 7.0, "rollout_nominal": 6.0, "mininterfere": 8.0}}  # a long legend
    long = "that continued again, 4 instances per iteration, a tenth of the first learning rate (ours), 5x5"
    titles = {f"run {i}": long for i in range(9)}  # as notebook 09's panels have them
    axes = figures.training_curves({f"run {i}": log for i in range(9)}, references, titles=titles)
    assert len(axes) == 9 and len(axes[0].figure.axes) == 9  # three rows of four, the last with one panel
    (path,) = save_figure(axes[0], tmp_path / "curves.png")
    from PIL import Image

    width, height = Image.open(path).size
    assert width <= 2000 and height > width / 2
