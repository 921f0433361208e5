from pathlib import Path

from mrta.evaluate import EpisodeRecord
from mrta.replication import runs
from mrta.replication.experiments import searched
from mrta.replication.experiments import self_improvement as si

ROOT = Path(__file__).resolve().parents[3]
EXACT = ROOT / "results"


def record(method: str, instance: int, value: float, seed: int = 0, scale: tuple[int, int] = (3, 3)) -> EpisodeRecord:
    return EpisodeRecord(method, *scale, instance, seed, value, value, 9, 1.0)


def test_the_files_are_completed_once_and_their_rows_are_the_harnesses_own(tmp_path):
    clean, noisy = tmp_path / "clean.csv", tmp_path / "noisy.csv"
    plan, said = {"3x3": ("dagger",)}, []
    first = searched.run(clean, noisy, plan, plan, 1, 1, runs.CHECKPOINTS, EXACT.joinpath, 1, said.append)
    assert len(said) == 2 and [len(rows) for rows in first] == [1, 1]
    again = searched.run(clean, noisy, plan, plan, 1, 1, runs.CHECKPOINTS, EXACT.joinpath, 1, said.append)
    assert len(said) == 2 and again == first  # nothing played twice
    benchmarks = si.benchmarks(EXACT.joinpath, ["3x3"], 1)
    direct = si.noise_free_episodes(benchmarks, {"dagger": si.VARIANTS["dagger"]}, workers=1,
                                    references=())  # fmt: skip
    assert [(r.method, r.instance, r.average_completion) for r in first[0]] == [
        (r.method, r.instance, r.average_completion) for r in direct]  # fmt: skip


def test_only_the_tables_instances_are_kept():
    benchmarks = {"3x3": {"instances": [{"instance": 0}, {"instance": 2}]}}
    rows = [record("a", i, 1.0) for i in range(3)] + [record("a", 0, 1.0, scale=(5, 5))]
    assert [r.instance for r in si.on_benchmarks(rows, benchmarks)] == [0, 2]
    rows += [record("a", 1, 1.0, seed=1)]
    assert [(r.instance, r.seed) for r in si.on_test_sets(rows, ["3x3"], 2)] == [(0, 0), (1, 0)]
