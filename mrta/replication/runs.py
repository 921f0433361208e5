"""The registry of the shipped training runs, as data: each run's name, group, recipe, status and note.

A run's name is its checkpoint's path under :data:`CHECKPOINTS` without ``.pt`` (``extended/20x20`` is
``results/checkpoints/extended/20x20.pt``; ``extended-20x20`` is accepted too); the run it continues is its recipe's
``init_from``. Where the checkpoints lie and how a group is trained: :mod:`mrta.replication.checkpoints`. What each
run reached is in its own training log beside its checkpoint (``results/runs.md`` tabulates them), never here.

Groups:

* ``paper``: the paper policy at 5x5 .. 20x20 (Table I's "Ours"): the MinInterfere warm start (40 iterations, our
  addition), then the paper's REINFORCE, 500 iterations in all.
* ``extended`` (ours): decision features with srpt's advice, cloning srpt, then PPO at 10x10; 5x5, 15x15 and 20x20
  continue the 10x10 run.
* ``seeds`` (ours): the learned policies' seeds 1 and 2 at 20x20, each trained as its seed-0 run.
* ``ablation`` (ours): one change at a time from the paper policy towards the extended one (:data:`ABLATION_STEPS`).
* ``paper-budget`` (ours): the paper policy's 5x5 and 10x10 runs continued to the paper's 12000 iterations.
* ``dagger`` (ours): the extended network, three times as wide, taught by the noise-free search on its own states
  (DAgger), then the extended recipe's PPO on the calibrated model (``-ppo``), with the runs it was chosen from;
  ``-mc``: taught again on its noisy states by the Monte Carlo search.
* ``slim`` (ours): the DAgger policy taught by itself without noise: self-labeling (SLIM, the best of its greedy,
  sampled and the search's episodes cloned, :func:`mrta.training.experience.self_labels`), expert iteration (the
  search over the policy as teacher, :func:`mrta.training.experience.search_labels`), then PPO (``-own-ppo``);
  ``-exact``: taught again on its own states by the branch and bound (exact labels, DAgger).

A run's status is ``shipped`` when a table in ``results/`` reads its weights, ``probe`` when none does: a probe's
log and config stay in git, its weights do not (``python -m mrta.replication train RUN`` makes them again).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

from mrta.generate import parse_scale, scale_name
from mrta.nn.config import DAGGER_POLICY, EXTENDED_POLICY, PolicyConfig
from mrta.training.config import EXACT_TEACHER, TrainConfig

CHECKPOINTS = Path("results/checkpoints")
"""Where the shipped checkpoints lie, relative to the repository root."""
CLIENT = "client/maskable_ppo_5x5"
"""The one shipped run that is not a :class:`TrainConfig` run: the Gymnasium env's reference client, sb3-contrib's
MaskablePPO (:mod:`mrta.gym.client`, trained by ``make train-client``)."""
SCALES = ("5x5", "10x10", "15x15", "20x20")
ABLATION_SCALES = ("10x10", "20x20")
SEED_SCALE = "20x20"
TRAINING_SEEDS = (1, 2)
"""The seeds beside each shipped seed-0 run."""
DAGGER_DOWNWARD_SCALES = ("10x10", "15x15")
"""The scales whose shipped DAgger policy descends from the 20x20 one (a curriculum 5x5, 20x20, then down): there the
20x20 policy did as well as the runs continued from 5x5, which stay as ``dagger/{scale}-ppo-from-5x5``."""
DAGGER_RELABELLED_SCALES = ("10x10",)
"""Of those, the scales where the 20x20 policy is first taught again by the search (``dagger/{scale}-from-20x20``),
then continued by PPO; the PPO from the 20x20 policy itself stays as ``dagger/{scale}-ppo-from-20x20``."""

Status = Literal["shipped", "probe"]


@dataclass(frozen=True)
class Run:
    """One training run of the registry."""

    name: str
    """Its checkpoint's path under :data:`CHECKPOINTS`, without ``.pt``."""
    group: str
    config: TrainConfig
    status: Status = "shipped"
    note: str = ""
    """Why the run exists, in a sentence."""
    method: str | None = None
    """Its key in the tables where it stands as a method at its scale (the harness's ``method`` column)."""
    label: str | None = None
    """That method's label, where :data:`mrta.replication.methods.LABELS` has none."""

    @property
    def path(self) -> Path:
        return CHECKPOINTS / f"{self.name}.pt"

    @property
    def after(self) -> str | None:
        """The run whose checkpoint this one starts from (``init_from``), if any."""
        if not self.config.init_from:
            return None
        return Path(self.config.init_from).relative_to(CHECKPOINTS).with_suffix("").as_posix()

    @property
    def scale(self) -> str:
        return scale_name((self.config.robots, self.config.groups))


# The recipes. Each run below is one of them at a scale, with its changes.


def _square(scale: str, config: TrainConfig) -> TrainConfig:
    robots, groups = parse_scale(scale)
    return replace(config, robots=robots, groups=groups)


def _paper(scale: str, **changes) -> TrainConfig:
    """The paper policy's recipe: the paper's REINFORCE after a MinInterfere warm start."""
    base = TrainConfig(iterations=500, imitation_iterations=40, validate_every=20)
    return replace(_square(scale, base), **changes)


EXTENDED = TrainConfig(
    robots=10,
    groups=10,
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
"""The extended policy's recipe at 10x10: srpt's advice as input, cloning srpt, then PPO."""
_GENTLE = dict(entropy_start=0.005, entropy_end=0.005, learning_rate=3e-4)
"""A tenth of the entropy bonus and a third of the learning rate, for a start that already plays well."""
_FINE_TUNING = dict(imitation_iterations=60, iterations=60, learning_rate=3e-4, validation_instances=20)


def _from(start: str) -> str:
    return str(CHECKPOINTS / f"{start}.pt")


def _continued(scale: str, start: str, **changes) -> TrainConfig:
    """The extended recipe at ``scale``, continuing run ``start`` for 80 PPO iterations."""
    continuing = dict(iterations=80, imitation_iterations=0, entropy_decay_iterations=80, init_from=_from(start))
    return replace(_square(scale, EXTENDED), **(continuing | changes))


def _dagger(scale: str, **changes) -> TrainConfig:
    """The DAgger network taught from scratch by the noise-free search on its own states, without noise."""
    recipe = dict(imitation_states="learner", imitation_expert="rollout_nominal", imitation_temperature=0.002,
                  imitation_iterations=100, iterations=100, rollouts=4, instances_per_iteration=2, validate_every=5,
                  model=EXTENDED.model.nominal(), policy=DAGGER_POLICY)  # fmt: skip
    return replace(_square(scale, EXTENDED), **(recipe | changes))


def _dagger_ppo(scale: str, start: str, **changes) -> TrainConfig:
    """The extended recipe's PPO at ``scale`` on the DAgger network of run ``start``."""
    return _continued(scale, start, policy=DAGGER_POLICY, **changes)


def _validated_ppo(scale: str, start: str, **changes) -> TrainConfig:
    """That PPO validated on 50 instances: on 10 the runs' differences are within the selection's own noise."""
    return _dagger_ppo(scale, start, validation_instances=50, **changes)


def _relabelled(scale: str, start: str, **changes) -> TrainConfig:
    """Run ``start``'s policy taught again by the search at ``scale`` (DAgger, 40 labelled states per episode)."""
    return _dagger(scale, **(_FINE_TUNING | dict(init_from=_from(start), instances_per_iteration=1,
                                                 imitation_labels=40) | changes))  # fmt: skip


def _refined(scale: str, start: str, **changes) -> TrainConfig:
    """Run ``start``'s DAgger continued at a third of the learning rate."""
    return _dagger(scale, **(_FINE_TUNING | dict(init_from=_from(start)) | changes))


def _self_labelled(scale: str, start: str, **changes) -> TrainConfig:
    """Self-labeling from run ``start``'s policy: per iteration one instance, the best of 32 episodes of the policy
    (its greedy one and 31 sampled) and the noise-free search's, without noise, its decisions cloned at a tenth of
    the learning rate; validated without noise on 50 instances."""
    recipe = dict(imitation_states="self", imitation_expert="rollout_nominal", imitation_temperature=0.0,
                  rollouts=32, instances_per_iteration=1, iterations=400, imitation_iterations=400,
                  learning_rate=1e-4, validate_every=10, validation_instances=50, init_from=_from(start))  # fmt: skip
    return _dagger(scale, **(recipe | changes))


def _noisy_dagger(scale: str, start: str, **changes) -> TrainConfig:
    """Run ``start``'s policy taught again by DAgger on its own noisy states, each labelled by ``rollout_mc`` (soft
    labels over its candidates' mean scores), 60 iterations at a tenth of the rate; validated under noise on 50."""
    recipe = dict(model=EXTENDED.model, imitation_expert="rollout_mc", iterations=60, imitation_iterations=60,
                  learning_rate=1e-4, validation_instances=50, init_from=_from(start))  # fmt: skip
    return _dagger(scale, **(recipe | changes))


def _expert_iteration(scale: str, start: str, **changes) -> TrainConfig:
    """Expert iteration from run ``start``'s policy: per iteration two episodes of the search over the policy itself
    (its greedy episode and 16 sampled ones at every decision), without noise, each state labelled with the search's
    action, at a tenth of the learning rate; validated without noise on 50 instances."""
    recipe = dict(imitation_states="search", search_width=1, search_samples=16, rollouts=2,
                  instances_per_iteration=1, iterations=100, imitation_iterations=100, learning_rate=1e-4,
                  validate_every=5, validation_instances=50, init_from=_from(start))  # fmt: skip
    return _dagger(scale, **(recipe | changes))


def _exactly_labelled(scale: str, start: str, **changes) -> TrainConfig:
    """DAgger with exact labels from run ``start``'s policy: per iteration two instances, four episodes of the
    policy each, every state labelled by the branch and bound from it (:data:`EXACT_TEACHER`), without noise, at a
    tenth of the learning rate; validated without noise on 50 instances."""
    recipe = dict(imitation_expert=EXACT_TEACHER, imitation_temperature=0.0, learning_rate=1e-4,
                  validation_instances=50, instances_per_iteration=2)  # fmt: skip
    return _relabelled(scale, start, **(recipe | changes))


_FINE_TUNED = dict(init_from=_from("extended/5x5"), policy=EXTENDED.policy)
"""The extended policy itself (32 wide) as a DAgger start."""
_BATCHED = dict(instances_per_iteration=4, learning_rate=1e-4)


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


ABLATION_STEPS: tuple[AblationStep, ...] = (
    AblationStep("paper-no-free-input", "the paper network as first shipped: free robots only in the masks",
                 "ablation/paper-no-free-input/{scale}"),
    AblationStep("policy", "+ free robots and group busy as inputs (the paper's state; Table I's 'Ours')", "{scale}"),
    AblationStep("features", "+ decision features (work, paths, locality, coalition times), no advice",
                 "ablation/features/{scale}"),
    AblationStep("features-srpt", "+ imitation of srpt instead of MinInterfere", "ablation/features-srpt/{scale}"),
    AblationStep("advice-srpt", "+ srpt's advice as input (residual on the rule)", "ablation/advice-srpt/{scale}"),
    AblationStep("advice-srpt-imitation-only", "+ srpt's advice, cloning srpt only (40 iterations, no RL)",
                 "ablation/advice-srpt-imitation-only/{scale}"),
    AblationStep("extended", "+ PPO, 16 rollouts, entropy 0.05 (the extended policy)", "extended/{scale}"),
    AblationStep("dagger-5x5", "instead of cloning srpt: 3x wider, taught by the search (DAgger at 5x5, no noise), "
                 "then PPO at 5x5; not trained at this scale", "dagger/5x5-ppo"),
    AblationStep("dagger-from-5x5", "+ PPO at this scale from that 5x5 policy", "dagger/{scale}-ppo-from-5x5",
                 DAGGER_DOWNWARD_SCALES),
    AblationStep("dagger-20x20", "instead: that 5x5 policy after PPO at 20x20; not trained at this scale",
                 "dagger/20x20-ppo", DAGGER_DOWNWARD_SCALES),
    AblationStep("dagger-from-20x20", "+ PPO at this scale from that 20x20 policy", "dagger/{scale}-ppo-from-20x20",
                 DAGGER_RELABELLED_SCALES),
    AblationStep("dagger-relabelled", "instead: that 20x20 policy taught again by the search at this scale (DAgger, "
                 "no noise)", "dagger/{scale}-from-20x20", DAGGER_RELABELLED_SCALES),
    AblationStep("dagger", "+ PPO at this scale from the policy above (the DAgger policy)", "dagger/{scale}-ppo"),
)  # fmt: skip
"""The ablation table's rows, in order."""

_DAGGER_STAGE = "the DAgger stage: the 3x wider network taught from scratch by the noise-free search (soft labels)"
_DOWNWARD = "PPO at this scale from the 20x20 DAgger policy"
_RUNS: list[Run] = [
    *(Run(s, "paper", _paper(s), method="policy", note="Table I's 'Ours' (500 iterations)") for s in SCALES),
    Run("extended/10x10", "extended", EXTENDED, method="extended", note="the extended recipe's root"),
    *(Run(f"extended/{s}", "extended", _continued(s, "extended/10x10"), method="extended",
          note="the 10x10 extended policy continued by PPO at this scale") for s in ("5x5", "15x15", "20x20")),
    *(run for seed in TRAINING_SEEDS for run in (
        Run(f"seeds/paper/{SEED_SCALE}-seed{seed}", "seeds", _paper(SEED_SCALE, seed=seed),
            note=f"the paper policy's recipe, seed {seed}"),
        Run(f"seeds/extended/10x10-seed{seed}", "seeds", replace(EXTENDED, seed=seed),
            note=f"the extended recipe's root, seed {seed}"),
        Run(f"seeds/extended/{SEED_SCALE}-seed{seed}", "seeds",
            _continued(SEED_SCALE, f"seeds/extended/10x10-seed{seed}", seed=seed),
            note=f"the extended policy at {SEED_SCALE}, seed {seed}"),
    )),
    # The ablation's own runs (its other rows are runs of other groups).
    *(Run(f"ablation/paper-no-free-input/{s}", "ablation", _paper(s, policy=PolicyConfig(free_robot_input=False)),
          note="the paper network as first shipped (version-2 files of an earlier trainer, kept as they were made)")
      for s in SCALES),
    *(run for s in ABLATION_SCALES for run in (
        Run(f"ablation/features/{s}", "ablation", _paper(s, policy=PolicyConfig(decision_features=True)),
            note="the paper recipe with decision features"),
        Run(f"ablation/features-srpt/{s}", "ablation",
            _paper(s, policy=PolicyConfig(decision_features=True), imitation_expert="srpt"),
            note="and cloning srpt instead of MinInterfere"),
        Run(f"ablation/advice-srpt/{s}", "ablation", _paper(s, policy=EXTENDED_POLICY, imitation_expert="srpt"),
            note="and srpt's advice as input"),
        Run(f"ablation/advice-srpt-imitation-only/{s}", "ablation",
            replace(_square(s, EXTENDED), iterations=EXTENDED.imitation_iterations),
            note="the extended recipe's warm start alone"),
    )),
    *(Run(f"paper-budget/{s}", "paper-budget", _paper(s, iterations=12000),
          note="the paper policy continued to the paper's 12000 iterations") for s in ("5x5", "10x10")),
    # The DAgger runs, in the order of notebook 09's comparison. First three that fine-tuned the extended policy
    # itself, stopped early: its entropy grew and its validation did not improve.
    Run("dagger/5x5-narrow", "dagger", _dagger("5x5", **_FINE_TUNED), method="dagger_narrow",
        label="DAgger fine-tuning the extended policy, soft labels (ours; stopped early)",
        note="the extended policy itself fine-tuned by DAgger, soft labels"),
    Run("dagger/5x5-hard-labels", "dagger", _dagger("5x5", **_FINE_TUNED, imitation_temperature=0.0),
        method="dagger_hard_labels", label="the same with hard labels (ours; stopped early)",
        note="the same with the search's own choice as a hard label"),
    Run("dagger/5x5-noisy-states", "dagger",
        _dagger("5x5", **_FINE_TUNED, model=EXTENDED.model, iterations=170, imitation_iterations=120,
                imitation_temperature=0.0, entropy_start=0.005, entropy_end=0.005, entropy_decay_iterations=0),
        method="dagger_noisy_states", label="the same on the calibrated model's states (ours; stopped early)",
        note="the same, hard labels, on the calibrated model's states"),
    Run("dagger/5x5", "dagger", _dagger("5x5"), method="dagger_stage",
        label="DAgger, a 3x wider network from scratch, soft labels, no noise (ours)", note=_DAGGER_STAGE),
    Run("dagger/5x5-continued", "dagger", _refined("5x5", "dagger/5x5"), method="dagger_continued",
        label="that DAgger continued, a third of the learning rate (ours)",
        note="the DAgger stage continued at a smaller learning rate"),
    Run("dagger/5x5-batched", "dagger", _refined("5x5", "dagger/5x5-continued", **_BATCHED),
        method="dagger_batched",
        label="that continued again, 4 instances per iteration, a tenth of the first learning rate (ours)",
        note="the continued stage again, with larger batches: its validation moved much from one iteration to the "
             "next"),
    *(Run(f"dagger/{s}-from-20x20", "dagger", _relabelled(s, "dagger/20x20-ppo"), method="dagger_from_20x20",
          label="DAgger again at this scale from the DAgger policy of 20x20, no noise (ours)",
          note="the 20x20 DAgger policy taught again by the search at this scale" + (
              " (the shipped 10x10 policy's stage)" if s in DAGGER_RELABELLED_SCALES else
              " (worse than the stage from scratch here)")) for s in ("5x5", *DAGGER_RELABELLED_SCALES)),
    Run("dagger/5x5-from-20x20-batched", "dagger",
        _refined("5x5", "dagger/5x5-from-20x20", **_BATCHED, iterations=30, imitation_iterations=30,
                 validation_instances=50), method="dagger_from_20x20_batched",
        label="that continued, 4 instances per iteration, a third of its learning rate (ours)",
        note="the 5x5 stage closest to the search continued with larger batches, validated on 50 instances"),
    Run("dagger/5x5-from-10x10", "dagger", _relabelled("5x5", "dagger/10x10-from-20x20"),
        method="dagger_from_10x10", label="DAgger again at this scale from the 10x10 DAgger stage, no noise (ours)",
        note="the 10x10 DAgger stage, as good as the search there without noise, taught again at 5x5"),
    *(Run(f"dagger/{s}-ppo-from-5x5", "dagger", _dagger_ppo(s, "dagger/5x5-ppo"), method="dagger_ppo_from_5x5",
          label="DAgger (at 5x5), then PPO on the calibrated model at 5x5, then at this scale (ours)",
          note="PPO at this scale from the 5x5 DAgger policy (replaced by the 20x20 one's descendant)")
      for s in DAGGER_DOWNWARD_SCALES),
    *(Run(f"dagger/{s}-ppo-from-20x20", "dagger", _validated_ppo(s, "dagger/20x20-ppo"),
          method="dagger_ppo_from_20x20", label="the DAgger policy of 20x20, then PPO at this scale (ours)",
          note=_DOWNWARD + " (worse from its first iterations than the policy it started from)")
      for s in DAGGER_RELABELLED_SCALES),
    # The shipped DAgger policy: at 5x5 and 20x20 the 5x5 DAgger stage after PPO (the network does not depend on
    # the scale); at 15x15 from the 20x20 one; at 10x10 from the 20x20 one taught again there.
    Run("dagger/5x5-ppo", "dagger", _dagger_ppo("5x5", "dagger/5x5"), method="dagger",
        note="the DAgger policy at 5x5: the stage after PPO on the calibrated model"),
    Run("dagger/10x10-ppo", "dagger", _validated_ppo("10x10", "dagger/10x10-from-20x20"), method="dagger",
        note="the DAgger policy at 10x10: the best validation of the four PPO runs at 10x10"),
    Run("dagger/15x15-ppo", "dagger", _validated_ppo("15x15", "dagger/20x20-ppo"), method="dagger",
        note="the DAgger policy at 15x15: " + _DOWNWARD),
    Run("dagger/20x20-ppo", "dagger", _dagger_ppo("20x20", "dagger/5x5-ppo"), method="dagger",
        note="the DAgger policy at 20x20 and the curriculum's root: PPO at 20x20 from the 5x5 one"),
    Run("dagger/10x10-ppo-batched", "dagger",
        _validated_ppo("10x10", "dagger/10x10-ppo", **_GENTLE, instances_per_iteration=4, rollouts=8),
        method="dagger_ppo_batched",
        label="that PPO continued, four instances per iteration, gentle settings (ours; stopped early)",
        note="the shipped 10x10 PPO continued with larger batches, for its validation was at its best at its end"),
    Run("dagger/10x10-ppo-gentle", "dagger", _validated_ppo("10x10", "dagger/20x20-ppo", **_GENTLE), status="probe",
        note="the 10x10 PPO from the 20x20 policy with gentle settings"),
    Run("dagger/10x10-from-20x20-ppo-gentle", "dagger", _validated_ppo("10x10", "dagger/10x10-from-20x20", **_GENTLE),
        status="probe", note="the shipped 10x10 PPO with gentle settings"),
    Run("dagger/20x20-ppo-longer", "dagger",
        _dagger_ppo("20x20", "dagger/20x20-ppo", entropy_start=0.005, entropy_end=0.005, validation_instances=50),
        status="probe", note="80 more PPO iterations at 20x20, for its validation still improved at its end "
                             "(stopped early)"),
    Run("slim/5x5", "slim", _self_labelled("5x5", "dagger/5x5-ppo"), status="probe",
        note="self-labeling from the DAgger policy at 5x5, the search's episode a candidate (stopped early: its "
             "validation was best at its 20th iteration and worse at each of the next six)"),
    Run("slim/5x5-own", "slim", _self_labelled("5x5", "dagger/5x5-ppo", self_label_teacher=0),
        note="the same with the policy's own episodes alone"),
    Run("slim/5x5-search", "slim", _expert_iteration("5x5", "slim/5x5-own"),
        note="expert iteration after it: the policy learns the search over itself"),
    *(Run(f"slim/5x5-search-{n}", "slim", _expert_iteration("5x5", "slim/5x5-search" + (f"-{n - 1}" if n > 2 else "")),
          note=f"round {n} of the same expert iteration, from round {n - 1}'s policy: does the loop keep improving")
      for n in (2, 3)),
    *(Run(f"slim/5x5-own-seed{seed}", "slim", _self_labelled("5x5", "dagger/5x5-ppo", self_label_teacher=0, seed=seed),
          note=f"slim/5x5-own with training seed {seed}") for seed in TRAINING_SEEDS),
    Run("slim/3x3-own", "slim", _self_labelled("3x3", "slim/5x5-own", self_label_teacher=0),
        note="self-labeling continued at 3x3, where the exact benchmark proves most optima"),
    Run("slim/3x3-exact", "slim", _exactly_labelled("3x3", "slim/3x3-own"),
        note="the self-labeled policy at 3x3 taught again on its own states by the branch and bound"),
    Run("slim/10x10-own", "slim", _self_labelled("10x10", "dagger/10x10-ppo", self_label_teacher=0, iterations=200,
                                                 imitation_iterations=200),
        note="self-labeling from the DAgger policy at 10x10 (200 iterations: a 10x10 one costs four 5x5 ones)"),
    # Self-labeling is noise-free: the DAgger recipe's last stage, PPO on the calibrated model, follows it.
    *(Run(f"slim/{s}-own-ppo", "slim", _validated_ppo(s, f"slim/{s}-own"),
          note=f"slim/{s}-own, then the DAgger recipe's PPO on the calibrated model") for s in ("5x5", "10x10")),
    # Under noise the noise-free teacher's labels are not the best legal actions; the Monte Carlo search's are.
    Run("dagger/5x5-mc", "dagger", _noisy_dagger("5x5", "dagger/5x5-ppo"),
        note="the DAgger policy at 5x5 taught again on noisy states by the Monte Carlo search (rollout_mc)"),
    # The DAgger policy's training seeds are those of its last PPO stage, from the same 5x5 policy.
    *(Run(f"seeds/dagger/{SEED_SCALE}-seed{seed}", "seeds", _dagger_ppo(SEED_SCALE, "dagger/5x5-ppo", seed=seed),
          note=f"the DAgger policy's last stage at {SEED_SCALE}, seed {seed}") for seed in TRAINING_SEEDS),
]  # fmt: skip

RUNS: dict[str, Run] = {run.name: run for run in _RUNS}
"""Every run, by name."""
GROUPS: tuple[str, ...] = tuple(dict.fromkeys(run.group for run in RUNS.values()))


def run(name: str) -> Run:
    """The run named ``name`` (or its ``-`` spelling, ``extended-20x20``); a ``KeyError`` naming the choices."""
    aliases = {n.replace("/", "-"): n for n in RUNS}
    key = name if name in RUNS else aliases.get(name)
    if key is None:
        raise KeyError(f"{name!r}: unknown; the runs are {', '.join(RUNS)}")
    return RUNS[key]


_STANDING = {(r.method, r.scale): r for r in RUNS.values() if r.method and r.status == "shipped"}


def run_of(method: str, scale: str) -> Run:
    """The shipped run that stands as ``method`` at ``scale`` (:attr:`Run.method`): a learned policy's checkpoint
    there, as every table uses it; a ``KeyError`` if there is none."""
    try:
        return _STANDING[(method, scale)]
    except KeyError:
        raise KeyError(f"no shipped run stands as {method!r} at {scale}") from None


def selected(names: list[str]) -> list[Run]:
    """The runs of the given groups (their shipped runs) or names (probes too), each after the run it continues
    (which is included, as training it is needed first): the order in which they are trained."""
    chosen: dict[str, Run] = {}
    for name in names:
        group = [r for r in RUNS.values() if r.group == name and r.status == "shipped"]
        for r in group if name in GROUPS else [run(name)]:
            chain = [r]
            while chain[-1].after is not None:
                chain.append(RUNS[chain[-1].after])
            for link in reversed(chain):
                chosen.setdefault(link.name, link)
    return list(chosen.values())
