"""The search's samples study: resumable runs, its table against srpt, the figure."""

from mrta.replication.experiments import search_samples
from mrta.replication.experiments.headroom import CLAIRVOYANT
from mrta.stats import read_episodes

TINY = {(3, 3): 2}
GRID = ((2, 2), (4, 2))


def test_a_run_appends_what_is_missing_and_skips_the_rest(tmp_path):
    path = tmp_path / "episodes.csv"
    said = []
    rows = search_samples.run(path, TINY, GRID[:1], workers=1, log=said.append)
    assert {r.method for r in rows} == {"srpt", CLAIRVOYANT, "rollout_2x2"} and len(said) == 3
    first = path.read_text()
    rows = search_samples.run(path, TINY, GRID, workers=1, log=said.append)  # one configuration more
    assert len(said) == 4 and path.read_text().startswith(first)
    assert read_episodes(path) == rows and len(rows) == 4 * 2


def test_the_table_compares_each_configuration_with_srpt(tmp_path):
    rows = search_samples.run(tmp_path / "episodes.csv", TINY, GRID, workers=1, log=lambda _: None)
    table = search_samples.table(rows)
    assert {r["method"] for r in table} == {CLAIRVOYANT, "rollout_2x2", "rollout_4x2"}
    assert all(r["episodes"] == 2 and r["vs_srpt_ci95"] >= 0 for r in table)
    assert {(r["candidates"], r["samples"]) for r in table if r["method"] != CLAIRVOYANT} == set(GRID)
    text = search_samples.markdown(table, "a command")
    assert "clairvoyant rollout" in text and "not run" in text  # the rest of the full grid is not run here
    assert search_samples.figure(table).axes
