"""The one registry of the shipped training runs: each checkpoint in ``results/checkpoints``, its recipe and its place.

A run's name is its checkpoint's path under :data:`CHECKPOINTS` without ``.pt``
(``extended/20x20`` is ``results/checkpoints/extended/20x20.pt``; ``extended-20x20`` is accepted
too). ``python -m mrta.replication train GROUP ...`` and the Makefile's train targets train the
runs of a group (or named runs) into their checkpoints (:func:`plan`, on the library's executor
:func:`mrta.training.plan.train_plan`), each after the run it continues
(``init_from``), resuming where each stopped. The tables (the ablation, the training
seeds) and the notebooks read their checkpoints from here; nothing else lists runs or paths.
Adding a run is one entry in :func:`_registry`. The module is longer than most because every run, probes
included, is written out here with the reason it exists: split, the one list would become two.

Groups:

* ``paper``: the paper policy at 5x5 .. 20x20 (Table I's "Ours"): the MinInterfere warm
  start (40 iterations, our addition), then the paper's REINFORCE, 500 iterations in all.
* ``extended`` (ours): decision features with srpt's advice, cloning srpt, then PPO at
  10x10; 5x5, 15x15 and 20x20 continue the 10x10 run (at 5x5 the run cloning there only
  tied srpt on the validation set; the continued one beats it there).
* ``seeds`` (ours): the learned policies' seeds 1 and 2 at 20x20, each trained as its seed-0 run
  (the extended one through its own 10x10 run; the DAgger one's last stage only, PPO at 20x20
  from the same 5x5 policy).
* ``ablation`` (ours): one change at a time from the paper policy towards the extended one.
  ``paper-no-free-input`` is the paper network as first shipped (free robots only in the
  masks): its checkpoints are version-2 files of an earlier trainer, kept as they were made;
  its recipe here is that network on the paper preset.
* ``paper-budget`` (ours): the paper policy's 5x5 and 10x10 runs continued to the paper's
  12000 iterations (the same recipe; a resumed run is bit-identical to an uninterrupted one).
* ``dagger`` (ours): the extended network, three times as wide, taught from scratch by the
  noise-free search (``rollout_nominal``, soft labels) on its own states without noise (DAgger;
  4 episodes on each of two instances per iteration), then (``-ppo``) the extended recipe's PPO
  continuation on the calibrated model, at 5x5, at 20x20 from that 5x5 run, at 15x15 from the
  20x20 one, and at 10x10 from the 20x20 one taught again by the search at 10x10 (``-from-20x20``);
  the runs they replaced kept (``-ppo-from-5x5``, ``10x10-ppo-from-20x20``); three runs stopped
  early that fine-tuned the extended policy itself; and probes, not shipped: gentler PPO at 10x10,
  the 20x20 policy taught again at 5x5, the 5x5 DAgger continued, and 80 more PPO iterations at
  20x20 (``-longer``, stopped early).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace
from pathlib import Path

from mrta.nn.policy import DAGGER_POLICY, EXTENDED_POLICY, PolicyConfig
from mrta.training.config import TrainConfig

CHECKPOINTS = Path("results/checkpoints")
"""Where the shipped checkpoints lie, relative to the repository root."""
CLIENT = "client/maskable_ppo_5x5"
"""The one shipped run that is not a :class:`TrainConfig` run: the Gymnasium env's reference client, sb3-contrib's
MaskablePPO (:mod:`mrta.gym_client`, trained by ``make train-client``)."""
SCALES = ("5x5", "10x10", "15x15", "20x20")
ABLATION_SCALES = ("10x10", "20x20")
SEED_SCALE = "20x20"
DAGGER_SCALES = ("5x5",)
DAGGER_PPO_SCALES = ("10x10", "15x15", "20x20")
"""The scales whose DAgger policy is the 5x5 one continued by PPO there (no DAgger stage of their own)."""
DAGGER_DOWNWARD_SCALES = ("10x10", "15x15")
"""The scales whose shipped DAgger policy descends from the 20x20 one instead (a curriculum 5x5, 20x20, then down):
the 20x20 policy, not trained at these scales, did as well as the runs there continued from 5x5 (-0.3% ± 0.5 against
the 10x10 one on 50 validation instances). Those runs stay, as ``dagger/{scale}-ppo-from-5x5``, in the ablation."""
DAGGER_RELABELLED_SCALES = ("10x10",)
"""Of those, the scales where the 20x20 policy is first taught again by the search (``dagger/{scale}-from-20x20``),
then continued by PPO; the PPO from the 20x20 policy itself stays as ``dagger/{scale}-ppo-from-20x20``."""
TRAINING_SEEDS = (1, 2)
"""The seeds beside each shipped seed-0 run."""


@dataclass(frozen=True)
class Run:
    """One shipped training run."""

    name: str
    """Its checkpoint's path under :data:`CHECKPOINTS`, without ``.pt``."""
    group: str
    config: TrainConfig

    @property
    def path(self) -> Path:
        return CHECKPOINTS / f"{self.name}.pt"

    @property
    def after(self) -> str | None:
        """The run whose checkpoint this one starts from (``init_from``), if any."""
        if not self.config.init_from:
            return None
        return Path(self.config.init_from).relative_to(CHECKPOINTS).with_suffix("").as_posix()


def _square(scale: str) -> int:
    return int(scale.split("x")[0])


@dataclass(frozen=True)
class AblationStep:
    """One row of the ablation table: a change on top of the row before, and the run of its checkpoint."""

    key: str
    change: str
    run: str
    """The run's name, with ``{scale}`` for the scale."""
    scales: tuple[str, ...] = ()
    """The scales where the row belongs (empty: every scale with its checkpoint)."""

    def applies(self, scale: str) -> bool:
        return not self.scales or scale in self.scales


def _ablation(paper: dict[str, TrainConfig], extended: TrainConfig) -> list:
    """The ablation's rows, in order, each with its recipe at a scale (``None``: a run listed elsewhere) and the
    scales it is trained at. Adding an ablation run is one row here."""
    features = PolicyConfig(decision_features=True)

    def warm_start_only(s: str) -> TrainConfig:  # the extended recipe's warm start alone, at this scale
        m = _square(s)
        return replace(extended, robots=m, groups=m, iterations=extended.imitation_iterations)

    return [
        (AblationStep("paper-no-free-input", "the paper network as first shipped: free robots only in the masks",
                      "ablation/paper-no-free-input/{scale}"),
         lambda s: replace(paper[s], policy=PolicyConfig(free_robot_input=False)), SCALES),
        (AblationStep("policy", "+ free robots and group busy as inputs (the paper's state; Table I's 'Ours')",
                      "{scale}"), None, ()),
        (AblationStep("features", "+ decision features (work, paths, locality, coalition times), no advice",
                      "ablation/features/{scale}"), lambda s: replace(paper[s], policy=features), ABLATION_SCALES),
        (AblationStep("features-srpt", "+ imitation of srpt instead of MinInterfere", "ablation/features-srpt/{scale}"),
         lambda s: replace(paper[s], policy=features, imitation_expert="srpt"), ABLATION_SCALES),
        (AblationStep("advice-srpt", "+ srpt's advice as input (residual on the rule)", "ablation/advice-srpt/{scale}"),
         lambda s: replace(paper[s], policy=EXTENDED_POLICY, imitation_expert="srpt"), ABLATION_SCALES),
        (AblationStep("advice-srpt-imitation-only", "+ srpt's advice, cloning srpt only (40 iterations, no RL)",
                      "ablation/advice-srpt-imitation-only/{scale}"), warm_start_only, ABLATION_SCALES),
        (AblationStep("extended", "+ PPO, 16 rollouts, entropy 0.05 (the extended policy)", "extended/{scale}"),
         None, ()),
        (AblationStep("dagger-5x5", "instead of cloning srpt: 3x wider, taught by the search (DAgger at 5x5, no "
                      "noise), then PPO at 5x5; not trained at this scale", "dagger/5x5-ppo"), None, ()),
        (AblationStep("dagger-from-5x5", "+ PPO at this scale from that 5x5 policy",
                      "dagger/{scale}-ppo-from-5x5", DAGGER_DOWNWARD_SCALES), None, ()),
        (AblationStep("dagger-20x20", "instead: that 5x5 policy after PPO at 20x20; not trained at this scale",
                      "dagger/20x20-ppo", DAGGER_DOWNWARD_SCALES), None, ()),
        (AblationStep("dagger-from-20x20", "+ PPO at this scale from that 20x20 policy",
                      "dagger/{scale}-ppo-from-20x20", DAGGER_RELABELLED_SCALES), None, ()),
        (AblationStep("dagger-relabelled", "instead: that 20x20 policy taught again by the search at this scale "
                      "(DAgger, no noise)", "dagger/{scale}-from-20x20", DAGGER_RELABELLED_SCALES), None, ()),
        (AblationStep("dagger", "+ PPO at this scale from the policy above (the DAgger policy)",
                      "dagger/{scale}-ppo"), None, ()),
    ]  # fmt: skip


def _registry() -> tuple[list[Run], tuple[AblationStep, ...]]:
    """Every shipped run, and the ablation table's rows."""
    paper = {s: TrainConfig(robots=_square(s), groups=_square(s), iterations=500, imitation_iterations=40,
                            validate_every=20) for s in SCALES}  # fmt: skip
    extended = TrainConfig(
        iterations=250,
        imitation_iterations=40,
        imitation_expert="srpt",
        rollouts=16,
        update_epochs=4,
        entropy_start=0.05,
        entropy_end=0.005,
        entropy_decay_iterations=300,
        validate_every=10,
        policy=EXTENDED_POLICY,
    )

    def continued(scale: str, start: str, **changes) -> TrainConfig:
        """The extended recipe at ``scale``, continuing run ``start`` for 80 PPO iterations."""
        m = _square(scale)
        continuing = dict(iterations=80, imitation_iterations=0, entropy_decay_iterations=80)
        return replace(
            extended, robots=m, groups=m, init_from=str(CHECKPOINTS / f"{start}.pt"), **continuing, **changes
        )

    def dagger(scale: str, **changes) -> TrainConfig:
        """A wider extended network taught from scratch by the search on its own states (DAgger), without noise."""
        m = _square(scale)
        recipe = dict(
            robots=m,
            groups=m,
            imitation_states="learner",
            imitation_expert="rollout_nominal",
            imitation_temperature=0.002,
            imitation_iterations=100,
            iterations=100,
            rollouts=4,
            instances_per_iteration=2,
            validate_every=5,
            model=extended.model.nominal(),
            policy=DAGGER_POLICY,
        )
        return replace(extended, **(recipe | changes))

    runs = [Run(s, "paper", c) for s, c in paper.items()]
    runs.append(Run("extended/10x10", "extended", replace(extended, robots=10, groups=10)))
    runs += [Run(f"extended/{s}", "extended", continued(s, "extended/10x10")) for s in ("5x5", "15x15", "20x20")]

    for seed in TRAINING_SEEDS:
        start = f"seeds/extended/10x10-seed{seed}"
        runs.append(Run(f"seeds/paper/{SEED_SCALE}-seed{seed}", "seeds", replace(paper[SEED_SCALE], seed=seed)))
        runs.append(Run(start, "seeds", replace(extended, robots=10, groups=10, seed=seed)))
        runs.append(Run(f"seeds/extended/{SEED_SCALE}-seed{seed}", "seeds", continued(SEED_SCALE, start, seed=seed)))

    ablation = _ablation(paper, extended)
    for step, recipe, scales in ablation:
        if recipe is not None:
            runs += [Run(step.run.format(scale=s), "ablation", recipe(s)) for s in scales]

    runs += [Run(f"paper-budget/{s}", "paper-budget", replace(paper[s], iterations=12000)) for s in ("5x5", "10x10")]
    for s in DAGGER_SCALES:
        runs.append(Run(f"dagger/{s}", "dagger", dagger(s)))
        runs.append(Run(f"dagger/{s}-ppo", "dagger", continued(s, f"dagger/{s}", policy=DAGGER_POLICY)))
    # The larger scales continue the 5x5 PPO run with PPO alone (the network does not depend on the scale, and at
    # 10x10 and 20x20 the 5x5 run already matched the extended policy of that scale on the validation set).
    for s in DAGGER_PPO_SCALES:
        name = f"dagger/{s}-ppo-from-5x5" if s in DAGGER_DOWNWARD_SCALES else f"dagger/{s}-ppo"
        runs.append(Run(name, "dagger", continued(s, "dagger/5x5-ppo", policy=DAGGER_POLICY)))

    def validated_ppo(scale: str, start: str, **changes) -> TrainConfig:
        """The extended recipe's PPO at ``scale`` continuing the DAgger network of run ``start``. The validation set
        is five times the usual: on 10 instances the runs' differences (tenths of a percent) are within the
        selection's own noise."""
        return continued(scale, start, policy=DAGGER_POLICY, validation_instances=50, **changes)

    def downward(scale: str, **changes) -> TrainConfig:
        """That PPO from the 20x20 DAgger policy."""
        return validated_ppo(scale, "dagger/20x20-ppo", **changes)

    for s in DAGGER_DOWNWARD_SCALES:
        name = f"dagger/{s}-ppo-from-20x20" if s in DAGGER_RELABELLED_SCALES else f"dagger/{s}-ppo"
        runs.append(Run(name, "dagger", downward(s)))
    # At 10x10 that PPO made the validation worse from its first iterations. A probe, not shipped: the same with a
    # tenth of the entropy bonus and a third of the learning rate, for a start that already plays well.
    gentle = dict(entropy_start=0.005, entropy_end=0.005, learning_rate=3e-4)
    runs.append(Run("dagger/10x10-ppo-gentle", "dagger", downward("10x10", **gentle)))
    # The shipped 10x10 policy: the 20x20 one taught again by the search on its own states at 10x10, without noise
    # (40 labelled states per episode: a label costs about 0.2 s there), then the same PPO (best validation of the
    # four PPO runs at 10x10 on the same 50 instances: 38414, against 38498 to 38606). Probes: the same at 5x5, where
    # it was worse than the DAgger stage from scratch (37598 against 37171 on 20 validation instances without noise),
    # and that stage's DAgger continued at the smaller learning rate.
    fine_tuning = dict(imitation_iterations=60, iterations=60, learning_rate=3e-4, validation_instances=20)
    relabel = fine_tuning | dict(init_from=str(CHECKPOINTS / "dagger/20x20-ppo.pt"), instances_per_iteration=1,
                                 imitation_labels=40)  # fmt: skip
    runs += [Run(f"dagger/{s}-from-20x20", "dagger", dagger(s, **relabel)) for s in ("5x5", *DAGGER_RELABELLED_SCALES)]

    def after_taught_again(scale: str, **changes) -> TrainConfig:
        """The same PPO from the 20x20 policy taught again at ``scale``."""
        return validated_ppo(scale, f"dagger/{scale}-from-20x20", **changes)

    runs += [Run(f"dagger/{s}-ppo", "dagger", after_taught_again(s)) for s in DAGGER_RELABELLED_SCALES]
    runs.append(Run("dagger/10x10-from-20x20-ppo-gentle", "dagger", after_taught_again("10x10", **gentle)))
    refine = fine_tuning | dict(init_from=str(CHECKPOINTS / "dagger/5x5.pt"))
    runs.append(Run("dagger/5x5-continued", "dagger", dagger("5x5", **refine)))
    # Probes, not shipped. At 5x5: the 10x10 DAgger stage, as good as the search there without noise, taught again
    # the same way (best validation 37150, against 37171 from scratch); and the best 5x5 stage on validation
    # continued with four instances per iteration at a tenth of the first learning rate, for from one iteration to
    # the next its validation moved by up to 2% (37179 to 37416 in 60 iterations against its start's 37081; its
    # best is that of iteration 20, the same after its last 30 iterations as when it was stopped at 30).
    relabel_10x10 = relabel | dict(init_from=str(CHECKPOINTS / "dagger/10x10-from-20x20.pt"))
    runs.append(Run("dagger/5x5-from-10x10", "dagger", dagger("5x5", **relabel_10x10)))
    refine_batched = refine | dict(init_from=str(CHECKPOINTS / "dagger/5x5-continued.pt"), instances_per_iteration=4,
                                   learning_rate=1e-4)  # fmt: skip
    runs.append(Run("dagger/5x5-batched", "dagger", dagger("5x5", **refine_batched)))
    # The 5x5 stage closest to the search on the test set without noise (the 20x20 policy taught again at 5x5)
    # continued the same way for 30 iterations, validated on 50 instances: the stages above take a choice as good
    # as the search's in a third to a half of their decisions (notebook 09), and each continuation at a smaller
    # learning rate did so more often. Its best validation, 35764 (iteration 15), against its start's 36232 and the
    # search's 34962 on the same 50 instances.
    closer = refine_batched | dict(init_from=str(CHECKPOINTS / "dagger/5x5-from-20x20.pt"), iterations=30,
                                   imitation_iterations=30, validation_instances=50)  # fmt: skip
    runs.append(Run("dagger/5x5-from-20x20-batched", "dagger", dagger("5x5", **closer)))
    # At 10x10: the shipped PPO continued with four instances per iteration (8 episodes each) instead of one of 16,
    # the gentle settings and 50 validation instances, for its validation was still at its best at its last
    # iteration (stopped at 56 of 80: 38444 to 38505 against 38414).
    batched = gentle | dict(instances_per_iteration=4, rollouts=8)
    runs.append(Run("dagger/10x10-ppo-batched", "dagger", validated_ppo("10x10", "dagger/10x10-ppo", **batched)))
    # A probe for the curriculum's root: the 20x20 PPO's validation still improved at its last iteration; 80 more
    # at the entropy bonus it ended with (0.005), validated on 50 instances.
    longer = dict(policy=DAGGER_POLICY, entropy_start=0.005, entropy_end=0.005, validation_instances=50)
    runs.append(Run("dagger/20x20-ppo-longer", "dagger", continued("20x20", "dagger/20x20-ppo", **longer)))
    # The DAgger policy's training seeds at 20x20 are those of its last PPO stage: they start from the same 5x5
    # policy (the DAgger stage, 0.5 h on two cores, is not repeated per seed).
    for seed in TRAINING_SEEDS:
        recipe = continued(SEED_SCALE, "dagger/5x5-ppo", policy=DAGGER_POLICY, seed=seed)
        runs.append(Run(f"seeds/dagger/{SEED_SCALE}-seed{seed}", "seeds", recipe))
    # Stopped early, kept for what they showed: the extended policy itself (32 wide) fine-tuned by the same DAgger,
    # with soft labels and with the search's own choice as a hard label (its entropy grew and its validation did not
    # improve), and with hard labels on the calibrated model's states.
    fine_tuned = dict(init_from=str(CHECKPOINTS / "extended/5x5.pt"), policy=extended.policy)
    runs.append(Run("dagger/5x5-narrow", "dagger", dagger("5x5", **fine_tuned)))
    runs.append(Run("dagger/5x5-hard-labels", "dagger", dagger("5x5", **fine_tuned, imitation_temperature=0.0)))
    noisy = dict(model=extended.model, iterations=170, imitation_iterations=120, imitation_temperature=0.0,
                 entropy_start=0.005, entropy_end=0.005, entropy_decay_iterations=0)  # fmt: skip
    runs.append(Run("dagger/5x5-noisy-states", "dagger", dagger("5x5", **fine_tuned, **noisy)))
    return runs, tuple(step for step, _, _ in ablation)


_runs, ABLATION_STEPS = _registry()  # ABLATION_STEPS: the ablation table's rows, in order
RUNS: dict[str, Run] = {run.name: run for run in _runs}
"""Every shipped run, by name."""
GROUPS: tuple[str, ...] = tuple(dict.fromkeys(run.group for run in RUNS.values()))


def run(name: str) -> Run:
    """The run named ``name`` (or its ``-`` spelling, ``extended-20x20``); a ``KeyError`` naming the choices."""
    aliases = {n.replace("/", "-"): n for n in RUNS}
    key = name if name in RUNS else aliases.get(name)
    if key is None:
        raise KeyError(f"{name!r}: unknown; the runs are {', '.join(RUNS)}")
    return RUNS[key]


def selected(names: list[str]) -> list[Run]:
    """The runs of the given groups or names, each after the run it continues (which is included, as training
    it is needed first): the order in which they are trained."""
    chosen: dict[str, Run] = {}
    for name in names:
        for r in [r for r in RUNS.values() if r.group == name] if name in GROUPS else [run(name)]:
            chain = [r]
            while chain[-1].after is not None:
                chain.append(RUNS[chain[-1].after])
            for link in reversed(chain):
                chosen.setdefault(link.name, link)
    return list(chosen.values())


def relocated(run: Run, root: str | os.PathLike = CHECKPOINTS) -> tuple[TrainConfig, Path]:
    """``run``'s config and checkpoint with the checkpoints folder at ``root`` (a run it continues included)."""
    root = Path(root)
    config = run.config
    if run.after is not None:
        config = replace(config, init_from=str(root / f"{run.after}.pt"))
    return config, root / f"{run.name}.pt"


def smoke(config: TrainConfig) -> TrainConfig:
    """The quick path's stand-in of a recipe: three iterations of two rollouts (the warm start kept if any)."""
    return replace(config, iterations=3, imitation_iterations=min(2, config.imitation_iterations), rollouts=2,
                   validation_instances=2)  # fmt: skip


def plan(names: list[str], root: str | os.PathLike = CHECKPOINTS, quick: bool = False) -> list:
    """The training plan (:class:`~mrta.training.plan.PlannedRun`) of the runs of ``names`` (:func:`selected`) with
    their checkpoints under ``root``; ``quick``: their :func:`smoke` versions (never into the shipped checkpoints)."""
    from mrta.training.plan import PlannedRun

    if quick and Path(root).resolve() == CHECKPOINTS.resolve():
        raise ValueError("the quick path's runs never go into the shipped checkpoints; give another root")
    out = []
    for r in selected(names):
        config, path = relocated(r, root)
        out.append(PlannedRun(r.name, smoke(config) if quick else config, path, r.after))
    return out


def train_runs(
    names: list[str], root: str | os.PathLike = CHECKPOINTS, quick: bool = False, backend: str | None = None
) -> list[Path]:
    """Train (or continue) the runs of ``names`` into ``root`` (:func:`plan`), each after the run it continues, on
    the library's one executor (:func:`mrta.training.plan.train_plan`; the Ray backend submits them all at once).
    Returns the checkpoints."""
    from mrta.training.plan import train_plan

    runs = plan(names, root, quick)
    train_plan(runs, backend=backend)
    return [r.path for r in runs]


REPOSITORY = Path(__file__).resolve().parents[2]
"""The repository's root: relative paths of the replication are read from it, whatever the working directory
(``make lab`` runs its kernels in ``notebooks/``)."""


def in_repository(path: str | os.PathLike) -> Path:
    """``path`` itself if absolute, else the same path under :data:`REPOSITORY`."""
    path = Path(path)
    return path if path.is_absolute() else REPOSITORY / path


def checkpoint_path(name: str, root: str | os.PathLike = CHECKPOINTS) -> Path:
    """Run ``name``'s checkpoint with the checkpoints folder at ``root`` (a relative root is the repository's)."""
    return in_repository(relocated(run(name), root)[1])


def table1_runs(scales, root: str | os.PathLike = CHECKPOINTS) -> dict[tuple[int, int], str]:
    """Table I's "Ours" at each scale: the paper policy at the paper's budget (``paper-budget/SCALE``) where its
    checkpoint is under ``root``, else the shipped 500-iteration run."""
    out = {}
    for m, n in scales:
        longer = f"paper-budget/{m}x{n}"
        found = longer in RUNS and checkpoint_path(longer, root).exists()
        out[(m, n)] = longer if found else f"{m}x{n}"
    return out


def best_validation(log) -> tuple[int, float]:
    """The iteration of a training log's (:func:`~mrta.training.checkpoint.read_log`) best (lowest) greedy
    validation, and that validation: the weights a checkpoint schedules with."""
    validated = log.dropna(subset=["validation/average_completion"])
    best = validated.loc[validated["validation/average_completion"].idxmin()]
    return int(best["iteration"]), float(best["validation/average_completion"])


def describe(name: str, root: str | os.PathLike = CHECKPOINTS) -> str:
    """A run's checkpoint in words: its name, its iterations of those planned, and which iteration's weights it
    holds (the best validation's, what every table uses)."""
    from mrta.training.checkpoint import read_log

    log = read_log(checkpoint_path(name, root))
    best, _ = best_validation(log)
    done, planned = int(log["iteration"].max()), run(name).config.iterations
    return f"`{name}` ({done} of {planned} iterations; the weights of iteration {best}, its best validation)"


SHIPPED_POLICIES = {"paper": "{}", "extended": "extended/{}", "dagger": "dagger/{}-ppo"}
"""Each learned policy's shipped run at a scale (``{}``), as the tables use it: the one place that names them."""


def policy_checkpoints(policy: str, scales, root: str | os.PathLike = CHECKPOINTS) -> dict[tuple[int, int], Path]:
    """The shipped checkpoint of ``policy`` at each scale, under ``root``: ``paper``, ``extended``, ``dagger`` (the
    DAgger policy after PPO at that scale), or ``table1`` (:func:`table1_runs`); a missing one is a
    ``FileNotFoundError`` naming it (a table never loses its policy column silently)."""
    if policy == "table1":
        names = table1_runs(scales, root)
    else:
        names = {(m, n): SHIPPED_POLICIES[policy].format(f"{m}x{n}") for m, n in scales}
    out = {scale: checkpoint_path(name, root) for scale, name in names.items()}
    missing = [str(p) for p in out.values() if not p.exists()]
    if missing:
        raise FileNotFoundError(f"missing checkpoint(s): {', '.join(missing)} (make train writes them)")
    return out
