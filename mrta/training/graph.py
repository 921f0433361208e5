"""Training runs as one graph of Ray tasks: every run submitted at once, each after the run it continues.

Each task trains one run with :func:`mrta.training.loop.train`, resuming its own checkpoint, so a task whose
worker died is retried by Ray (:data:`mrta.cluster.RETRIES` times) and continues from the run's last saved
iteration, ending bit-identical to an uninterrupted run. The checkpoints are written where the configs say, on
the filesystem the nodes share.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from mrta import cluster


def _train_task(config, path: str, *after: Any) -> tuple[str, int]:
    """One training run as a Ray task: it resumes its own checkpoint, so a retry continues where a dead worker
    stopped (``after``: the results of the runs it continues, which makes Ray start it after them)."""
    import torch

    from mrta.training.loop import train

    cluster.mark_task()
    torch.set_num_threads(1)
    state = train(config, path, resume=True, progress=False)
    return path, state.iteration


def train_graph(runs: Sequence[tuple[str, Any, Any, str | None]]) -> dict[str, tuple[str, int]]:
    """Train ``runs`` (name, config, checkpoint path, name of the run it continues or ``None``) as one graph of
    Ray tasks, all submitted at once, each started after the run it continues; every run resumes its own
    checkpoint. Returns ``name: (path, iterations)``."""
    ray = cluster.connect()
    remote = ray.remote(num_cpus=1, max_retries=cluster.RETRIES)(_train_task)
    refs: dict[str, Any] = {}
    for name, config, path, after in runs:
        deps = [refs[after]] if after in refs else []
        refs[name] = remote.remote(config, str(path), *deps)
    try:
        return {name: cluster.result(ray, ref) for name, ref in refs.items()}
    except BaseException:
        for ref in refs.values():
            ray.cancel(ref, force=True)
        raise
