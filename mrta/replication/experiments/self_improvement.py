"""How near the optimum the learned scheduler gets (ours): the DAgger policy, the runs that teach it by its own best
episodes (self-labeling, the ``slim`` group of the registry) and the search over it (:mod:`mrta.nn.search`), beside
``srpt``, the rollout search and the exact benchmark.

* Without noise: each method's gap to the best schedule known on the exact benchmark's instances (the benchmark's
  own: proven optimal where its search finished, else its best, and every method's here), the yardstick of
  notebook 10.
* Under the calibrated noise: each method paired with ``srpt`` on the Table I test sets (noise seed 0).

A variant names the run whose best weights it reads, ``{scale}`` standing for the scale where the registry has that
run and for the smallest such scale elsewhere (the network takes any size), and the search's settings.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from mrta.evaluate import EpisodeRecord, evaluate
from mrta.execution import ExecutionModel, model_from_dict
from mrta.generate import instance_set, parse_scale
from mrta.replication import runs
from mrta.replication.checkpoints import checkpoint_path
from mrta.replication.methods import EXACT, SEARCH, label
from mrta.stats import markdown, mean_ci, relative_difference
from mrta.training.checkpoint import PolicySchedulerFactory
from mrta.training.config import expert_factory


@dataclass(frozen=True)
class Variant:
    """A learned scheduler of the comparison: a run's best weights, greedy or searched over."""

    run: str
    """The registry's run, ``{scale}`` for the scale."""
    label: str
    width: int = 0
    """The search's candidates per decision (:class:`~mrta.nn.search.PolicySearch`); 0: the greedy policy."""
    samples: int = 0
    """The search's sampled episodes per decision."""

    def run_at(self, scale: str) -> str:
        """The run this variant reads at ``scale``: its own there, else the largest smaller scale's that the
        registry has (the nearest in size below), else the smallest scale's."""
        own = self.run.format(scale=scale)
        if own in runs.RUNS:
            return own
        scales = {r.scale for r in runs.RUNS.values()}
        trained = sorted((s for s in scales if self.run.format(scale=s) in runs.RUNS), key=parse_scale)
        if not trained:
            raise KeyError(f"{self.run!r}: no such run at any scale")
        below = [s for s in trained if parse_scale(s) <= parse_scale(scale)]
        return self.run.format(scale=below[-1] if below else trained[0])


POLICIES: dict[str, tuple[str, str]] = {
    "dagger": ("dagger/{scale}-ppo", "the DAgger policy"),
    "slim_own": ("slim/{scale}-own", "the DAgger policy after self-labeling"),
    "slim_search": ("slim/{scale}-search", "that policy after expert iteration"),
    **{
        f"slim_search_{n}": (f"slim/{{scale}}-search-{n}", f"that policy after {n} rounds of expert iteration")
        for n in (2, 3)
    },
    "slim_exact": ("slim/{scale}-exact", "the self-labeled policy taught by the branch and bound (exact labels)"),
    "slim_own_ppo": ("slim/{scale}-own-ppo", "the DAgger policy after self-labeling, then PPO under noise"),
    "dagger_mc": ("dagger/{scale}-mc", "the DAgger policy taught again under noise by the Monte Carlo search"),
    **{
        f"slim_own_seed{seed}": (
            f"slim/{{scale}}-own-seed{seed}",
            f"the DAgger policy after self-labeling, seed {seed}",
        )
        for seed in runs.TRAINING_SEEDS
    },
}
"""The learned policies of the comparison: each one's run and name."""
SEED_POLICIES: tuple[str, ...] = ("slim_own", *(f"slim_own_seed{seed}" for seed in runs.TRAINING_SEEDS))
"""One recipe's training seeds: 0 (the shipped run), then the registry's others."""
SEARCHES: dict[str, tuple[int, int, str]] = {
    "": (0, 0, "greedy"),
    "_width_4": (4, 0, "searched: its 4 likeliest actions, each continued greedily"),
    "_best_of_16": (1, 16, "searched: the best of 16 sampled episodes and the greedy one, at each decision"),
}
"""How each policy decides (the key's suffix): the :class:`~mrta.nn.search.PolicySearch` width and samples."""


def variant(key: str) -> Variant:
    """The variant ``POLICY`` + ``SEARCH`` (:data:`POLICIES`, :data:`SEARCHES`), ``slim_own_best_of_16`` say."""
    for suffix, (width, samples, how) in SEARCHES.items():
        policy = key[: len(key) - len(suffix)] if suffix else key
        if (not suffix or key.endswith(suffix)) and policy in POLICIES:
            run, name = POLICIES[policy]
            return Variant(run, f"{name} (ours), {how}", width, samples)
    raise KeyError(f"{key!r}: not a policy of {list(POLICIES)} with a search of {list(SEARCHES)}")


VARIANTS: dict[str, Variant] = {p + s: variant(p + s) for p in POLICIES for s in SEARCHES}
"""Every variant of the comparison, by its method key."""
REFERENCES: tuple[str, ...] = ("srpt", SEARCH)
"""The classical methods beside the variants."""


TRAINING_RUNS: tuple[str, ...] = tuple(
    name for name in runs.RUNS if name.startswith("slim/") or (name.startswith("dagger/") and name.endswith("-mc"))
)
"""The runs whose training the comparison reports: self-improvement (``slim``) and DAgger under noise (``-mc``),
probes included (their logs are shipped)."""


def benchmarks(read, scales: Sequence[str], instances: int) -> dict[str, dict]:
    """Per scale, the exact benchmark's file where ``make exact`` wrote one, else its column-generation file (whose
    best incumbent is then the best known), cut to the first ``instances`` instances (``read``: a notebook's manifest
    reader); a scale with neither is left out, and said so."""
    from mrta.exact import protocol
    from mrta.replication.experiments.optimality import limited

    out = {}
    for scale in scales:
        for name, kind in ((f"exact/{scale}.json", protocol.FORMAT), (f"exact/colgen_{scale}.json",
                                                                      protocol.COLGEN_FORMAT)):  # fmt: skip
            path = read(name)
            if path.exists():
                out[scale] = limited(protocol.load(path, kind), instances)
                break
        else:
            print(f"exact/{scale}.json: not there, nor its column-generation file (make exact writes them); {scale} "
                  "is left out")  # fmt: skip
    return out


def schedulers(scale: str, variants: Mapping[str, Variant], root: str | os.PathLike = runs.CHECKPOINTS,
               references: Sequence[str] = REFERENCES) -> dict:  # fmt: skip
    """The ``references`` and each variant whose checkpoint is under ``root``, as the harness takes them (the exact
    teacher, :data:`~mrta.replication.methods.EXACT`, is no registered scheduler: its class)."""
    out: dict = {name: expert_factory(name) if name == EXACT else name for name in references}
    for key, variant in variants.items():
        path = checkpoint_path(variant.run_at(scale), root)
        if path.exists():
            out[key] = PolicySchedulerFactory(path, name=key, width=variant.width, samples=variant.samples)
    return out


def noise_free_episodes(
    benchmarks: Mapping[str, dict],
    variants: Mapping[str, Variant] = VARIANTS,
    root: str | os.PathLike = runs.CHECKPOINTS,
    workers: int | None = None,
    references: Sequence[str] = REFERENCES,
) -> list[EpisodeRecord]:
    """The ``references`` and the variants on each benchmark file's instances (``mrta.exact.protocol.load``'s data,
    by scale) under the file's model, episode 0."""
    rows: list[EpisodeRecord] = []
    for scale, data in benchmarks.items():
        robots, groups = parse_scale(scale)
        indices = sorted({int(r["instance"]) for r in data["instances"]})
        instances = instance_set("test", robots, groups, max(indices) + 1)
        model = model_from_dict(data["settings"]["model"])
        found = evaluate(schedulers(scale, variants, root, references), instances, model, workers=workers)
        rows += [r for r in found if r.instance in indices]
    return rows


def on_benchmarks(rows: Sequence[EpisodeRecord], benchmarks: Mapping[str, dict]) -> list[EpisodeRecord]:
    """The ``rows`` on the benchmark files' instances (by scale), as :func:`noise_free_table` takes them."""
    kept = {scale: {int(r["instance"]) for r in data["instances"]} for scale, data in benchmarks.items()}
    return [r for r in rows if r.instance in kept.get(f"{r.robots}x{r.groups}", ())]


def on_test_sets(rows: Sequence[EpisodeRecord], scales: Sequence[str], instances: int) -> list[EpisodeRecord]:
    """The ``rows`` at ``scales`` on the first ``instances`` of each test set, as :func:`noisy_episodes` plays them."""
    return [r for r in rows if f"{r.robots}x{r.groups}" in scales and r.instance < instances and r.seed == 0]


def best_known(data: dict) -> dict[int, float]:
    """Each instance's best schedule in a benchmark file: the search's (``objective``) or the best incumbent's
    (``upper``, a column-generation file's)."""
    return {int(r["instance"]): float(r["objective"] if "objective" in r else r["upper"]) for r in data["instances"]}


def _best_of_all(data: dict, here: Sequence[EpisodeRecord]) -> dict[int, float]:
    """Each instance's best schedule known: the benchmark file's, or any of ``here``'s if better."""
    best = best_known(data)
    for r in here:
        best[r.instance] = min(best[r.instance], r.average_completion)
    return best


def bound_gaps(rows: Sequence[EpisodeRecord], benchmarks: Mapping[str, dict]) -> dict[str, tuple[float, float]]:
    """Per scale, how far the file's proven lower bound lies below the best known (of the file and ``rows``):
    the mean of ``1 - bound / best`` over the instances and its 95% CI, the yardstick's own gap."""
    out = {}
    for scale, data in benchmarks.items():
        here = [r for r in rows if f"{r.robots}x{r.groups}" == scale]
        best = _best_of_all(data, here)
        out[scale] = mean_ci([1.0 - float(r["bound"]) / best[int(r["instance"])] for r in data["instances"]])
    return out


def noise_free_table(rows: Sequence[EpisodeRecord], benchmarks: Mapping[str, dict]) -> list[dict]:
    """Per scale and method: the mean gap ``method / best known - 1`` (95% CI over the instances), the best known
    being the file's and every method's in ``rows``; the share of instances whose best is proven optimal; the
    mean decision time."""
    out = []
    for scale, data in benchmarks.items():
        robots, groups = parse_scale(scale)
        here = [r for r in rows if (r.robots, r.groups) == (robots, groups)]
        best = _best_of_all(data, here)
        proven = sum(r.get("status") == "optimal" for r in data["instances"])
        for method in dict.fromkeys(r.method for r in here):
            got = {r.instance: r for r in here if r.method == method}
            gap, half = mean_ci([got[i].average_completion / best[i] - 1 for i in sorted(best)])
            out.append({"scale": scale, "method": method, "instances": len(best), "proven_optimal": proven,
                        "gap": gap, "gap_ci95": half,
                        "decision_ms": float(np.mean([got[i].mean_decision_ms for i in best]))})  # fmt: skip
    return out


def noisy_episodes(
    scales: Sequence[str],
    instances: int,
    model: ExecutionModel,
    variants: Mapping[str, Variant] = VARIANTS,
    root: str | os.PathLike = runs.CHECKPOINTS,
    workers: int | None = None,
    references: Sequence[str] = REFERENCES,
    known: Sequence[EpisodeRecord] = (),
) -> list[EpisodeRecord]:
    """The ``references`` and the variants on each scale's first ``instances`` test instances under ``model``,
    noise seed 0. A reference whose episodes at a scale are among ``known`` (notebook 05's, on the same test sets
    and noise seeds under the same model) is read from them instead of run again."""
    rows: list[EpisodeRecord] = []
    for scale in scales:
        robots, groups = parse_scale(scale)
        reused = {name: [r for r in known if (r.method, r.robots, r.groups, r.seed) == (name, robots, groups, 0)
                         and r.instance < instances] for name in references}  # fmt: skip
        reused = {name: found for name, found in reused.items() if len(found) == instances}
        methods = schedulers(scale, variants, root, [name for name in references if name not in reused])
        evaluated = evaluate(methods, instance_set("test", robots, groups, instances), model, workers=workers)
        rows += [r for name in references for r in reused.get(name, [e for e in evaluated if e.method == name])]
        rows += [e for e in evaluated if e.method not in references]
    return rows


def versus_srpt_table(rows: Sequence[EpisodeRecord]) -> list[dict]:
    """Per scale and method: ``method / srpt - 1`` paired over the episodes (95% CI) and the mean decision time."""
    out = []
    for robots, groups in dict.fromkeys((r.robots, r.groups) for r in rows):
        here = [r for r in rows if (r.robots, r.groups) == (robots, groups)]
        srpt = float(np.mean([r.average_completion for r in here if r.method == "srpt"]))
        for method in dict.fromkeys(r.method for r in here):
            mine = [r for r in here if r.method == method]
            diff, half = (0.0, 0.0) if method == "srpt" else relative_difference(here, method, "srpt", srpt)
            out.append({"scale": f"{robots}x{groups}", "method": method, "episodes": len(mine), "vs_srpt": diff,
                        "vs_srpt_ci95": half,
                        "decision_ms": float(np.mean([r.mean_decision_ms for r in mine]))})  # fmt: skip
    return out


def _label(method: str, variants: Mapping[str, Variant]) -> str:
    return variants[method].label if method in variants else label(method)


def noise_free_markdown(table: Sequence[dict], command: str, variants: Mapping[str, Variant] = VARIANTS,
                        bounds: Mapping[str, tuple[float, float]] | None = None) -> str:  # fmt: skip
    """The table, and where given each scale's :func:`bound_gaps` (how far from optimal the best known can be)."""
    header = ["scale", "method", "instances", "above the best known", "decision (ms)"]
    cells = [[r["scale"], _label(r["method"], variants), r["instances"],
              f"{100 * r['gap']:+.2f}% ± {100 * r['gap_ci95']:.2f}", f"{r['decision_ms']:.2f}"]
             for r in table]  # fmt: skip
    proven = ", ".join(dict.fromkeys(f"{r['scale']}: {r['proven_optimal']} of {r['instances']}" for r in table))
    note = (
        "Without noise, on the exact benchmark's instances (`results/exact/`): each method's mean distance to the "
        "best schedule known (the benchmark's or any method's here), ± its 95% CI over the instances. The best known "
        f"is proven optimal on {proven} instances."
    )
    if bounds:
        below = ", ".join(f"{scale} {100 * gap:.1f}% ± {100 * half:.1f}" for scale, (gap, half) in bounds.items())
        note += (" The benchmark's proven lower bound (its search's, or column generation's) lies below the best "
                 f"known by {below} on average: the most by which an optimal schedule could beat it.")  # fmt: skip
    if any(r["method"] == EXACT for r in table):
        from mrta.exact.replan import REPLAN_NODES

        note += (f" The exact teacher searches up to {REPLAN_NODES:,} nodes from each state, from the rollout search's "
                 "episode and its own last plan.")  # fmt: skip
    return markdown(header, cells) + f"\n\n{note}\n\nMade by: `{command}`\n"


def versus_srpt_markdown(table: Sequence[dict], command: str, variants: Mapping[str, Variant] = VARIANTS) -> str:
    header = ["scale", "method", "episodes", "vs srpt", "decision (ms)"]
    cells = [[r["scale"], _label(r["method"], variants), r["episodes"],
              "" if r["method"] == "srpt" else f"{100 * r['vs_srpt']:+.2f}% ± {100 * r['vs_srpt_ci95']:.2f}",
              f"{r['decision_ms']:.2f}"] for r in table]  # fmt: skip
    note = (
        "Under the calibrated noise, the Table I test sets' first instances, noise seed 0 (common random numbers): "
        "each method's mean average completion over srpt's, minus 1, paired over the episodes, ± its 95% CI. srpt's "
        "and the rollout search's episodes (4 candidates x 16 Monte Carlo samples under noise) are notebook 05's, "
        "on the same episodes."
    )
    return markdown(header, cells) + f"\n\n{note}\n\nMade by: `{command}`\n"


def training_table(root: str | os.PathLike = runs.CHECKPOINTS, names: Sequence[str] = TRAINING_RUNS) -> list[dict]:
    """Per run (its training log): the run it starts from, its iterations, its wall seconds (one core), the
    decisions its sampler played (every candidate episode's) and their rate, its first and best validation."""
    from mrta.training.checkpoint import read_log

    out = []
    for name in names:
        log = read_log(checkpoint_path(name, root))
        seconds = log["time/seconds"].to_numpy(dtype=float)
        played = float((log["time/env_steps_per_second"].to_numpy(dtype=float) * seconds).sum())
        validated = log["validation/average_completion"].dropna().to_numpy(dtype=float)
        run = runs.run(name)
        out.append({"run": name, "after": run.after, "phase": str(log["train/phase"].iloc[-1]),
                    "validated": "no noise" if run.config.model.is_nominal else "calibrated noise",
                    "iterations": int(log["iteration"].max()), "hours": float(seconds.sum() / 3600),
                    "decisions": int(played), "decisions_per_second": played / float(seconds.sum()),
                    "first_validation": float(validated[0]) if len(validated) else float("nan"),
                    "best_validation": float(validated.min()) if len(validated) else float("nan")})  # fmt: skip
    return out


def start_validation(
    root: str | os.PathLike = runs.CHECKPOINTS, names: Sequence[str] = TRAINING_RUNS
) -> dict[str, float]:
    """Per run of ``names``, its start's best weights scored as the run validates (its config's validation set and
    model: a start shared by a noise-free run and a noisy one is scored twice): the score the run starts from."""
    from mrta.training.checkpoint import load_policy
    from mrta.training.loop import validate

    out: dict[str, float] = {}
    scored: dict[tuple, float] = {}
    for name in names:
        config = runs.run(name).config
        key = (runs.run(name).after, config.robots, config.groups, config.validation_instances, config.model)
        if key not in scored:
            validation = instance_set("validation", config.robots, config.groups, config.validation_instances)
            scored[key] = validate(load_policy(checkpoint_path(key[0], root))[0], config, validation)
        out[name] = scored[key]
    return out


def seed_spread(table: Sequence[dict], column: str, policies: Sequence[str] = SEED_POLICIES) -> list[dict]:
    """Per scale of a comparison ``table`` (:func:`noise_free_table` with ``column="gap"``, :func:`versus_srpt_table`
    with ``"vs_srpt"``): the training seeds' ``column`` values of one recipe, their mean, its 95% CI over the seeds,
    and the lowest and highest."""
    out = []
    for scale in dict.fromkeys(r["scale"] for r in table):
        values = [r[column] for policy in policies for r in table if r["scale"] == scale and r["method"] == policy]
        if len(values) == len(policies):
            mean, half = mean_ci(values)
            out.append({"scale": scale, "seeds": len(values), "mean": mean, "ci95": half, "lowest": min(values),
                        "highest": max(values)})  # fmt: skip
    return out


def seed_spread_markdown(spreads: Mapping[str, Sequence[dict]], command: str) -> str:
    """The :func:`seed_spread` of each measure (its name: its rows) as one table."""
    header = ["measure", "scale", "seeds", "mean", "lowest", "highest"]
    cells = [[what, r["scale"], r["seeds"], f"{100 * r['mean']:+.2f}% ± {100 * r['ci95']:.2f}",
              f"{100 * r['lowest']:+.2f}%", f"{100 * r['highest']:+.2f}%"]
             for what, spread in spreads.items() for r in spread]  # fmt: skip
    note = (
        f"The self-labeling recipe (`slim/5x5-own`) trained with three seeds ({', '.join(SEED_POLICIES)}), each "
        "greedy: without noise its distance above the best known schedule, under the calibrated noise its paired "
        "difference to srpt; the mean over the seeds ± its 95% CI (Student's t over three values), the lowest and "
        "the highest."
    )
    return markdown(header, cells) + f"\n\n{note}\n\nMade by: `{command}`\n"


def training_markdown(table: Sequence[dict], start_validation: Mapping[str, float], command: str) -> str:
    """:func:`training_table` as a table; ``start_validation``: each starting run's own validation score on the same
    set, so that each row says what it gained."""
    header = ["run", "after", "phase", "iterations", "core-hours", "decisions played", "decisions / s",
              "validated under", "best validation", "vs its start"]  # fmt: skip
    cells = []
    for r in table:
        start = start_validation.get(r["run"])
        gain = "" if start is None else f"{100 * (r['best_validation'] / start - 1):+.2f}%"
        cells.append([r["run"], r["after"], r["phase"].replace("_", " "), r["iterations"], f"{r['hours']:.2f}",
                      f"{r['decisions']:,}", f"{r['decisions_per_second']:,.0f}", r["validated"],
                      f"{r['best_validation']:.0f}",
                      gain])  # fmt: skip
    note = (
        "Each run's training log: its wall-clock hours on one core, the decisions its sampler played "
        "(every candidate episode's, the search's continuations included) and their rate over the iterations' wall "
        "time, validation on the run's 50 validation instances under its training model (its best, whose weights "
        "the checkpoint keeps), and that best over its start's score on the same set and model."
    )
    return markdown(header, cells) + f"\n\n{note}\n\nMade by: `{command}`\n"
