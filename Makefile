# mrta: every target that needs the environment builds it first, so a fresh clone needs only `make <target>`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
WARMUP := $(BIN)/python -m mrta.warmup && $(BIN)/python -m mrta.exact.warmup

.DEFAULT_GOAL := help
.PHONY: help install test test-fast lint bench train train-seeds train-ablation train-paper-budget train-dagger train-slim train-client search-samples searched-policies exact reproduce lab clean FORCE

help: ## Show this help
	@grep -hE '^[a-zA-Z_-]+:.*?## ' $(MAKEFILE_LIST) | awk 'BEGIN {FS = ":.*?## "}; {printf "  make %-15s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	# One resolve, torch pinned: the local CPU build, never the multi-GB CUDA one.
	$(BIN)/pip install --quiet torch==2.13.0 -e '.[dev,ray,sb3]'
	@# Compile the core and the exact search once, into the disk cache: no later command waits for numba. Two
	@# processes at once (numba writes each cache file whole, under a temporary name), then each again in turn,
	@# which loads in a second and compiles whatever the other process's index write left out.
	$(BIN)/python -m mrta.warmup & core=$$!; $(BIN)/python -m mrta.exact.warmup && wait $$core
	$(WARMUP)
	touch $(STAMP)

install: $(STAMP) ## Create .venv and install torch (CPU) and the package with its dev tools

test: $(STAMP) ## Lint, every test, and the notebooks' quick path (sets everything up from nothing; CI runs it)
	$(MAKE) --no-print-directory lint
	@# Compile once (cached on disk; again only where a source changed), not once in each of pytest's workers.
	$(WARMUP)
	$(BIN)/pytest -q -n 2 --durations=10
	$(MAKE) --no-print-directory -j2 reproduce QUICK=1
	$(BIN)/python -m mrta.replication check-notebooks .quick

test-fast: $(STAMP) ## The tests not marked slow (no subprocesses, Ray, README commands or package checks)
	$(WARMUP)
	$(BIN)/pytest -q -n 2 -m "not slow"

lint: $(STAMP) ## Check the code with ruff
	$(BIN)/ruff check mrta tests notebooks
	$(BIN)/ruff format --check mrta tests notebooks

bench: $(STAMP) ## Print simulator speed against the targets
	$(BIN)/mrta bench

# The shipped checkpoints: every run, its recipe, status and note are listed once, in mrta/replication/runs.py.
# `python -m mrta.replication train GROUP` trains a group's runs into results/checkpoints, each after the run it continues (the
# extended 5x5, 15x15 and 20x20 start from 10x10), resuming where each stopped; rerunning it finishes what is left.
# BACKEND=ray: every run of the target at once, as one graph of Ray tasks (RAY_ADDRESS's cluster, else local Ray).
BACKEND ?= local
export MRTA_BACKEND := $(BACKEND)

train: $(STAMP) ## Train (or continue) the paper and extended policies' checkpoints in results/checkpoints (BACKEND=ray)
	$(BIN)/python -m mrta.replication train paper extended

train-seeds: $(STAMP) ## Train (or continue) the learned policies' training seeds 1 and 2 at 20x20 (results/checkpoints/seeds)
	$(BIN)/python -m mrta.replication train seeds

train-ablation: $(STAMP) ## Train (or continue) the ablation's runs (results/checkpoints/ablation)
	$(BIN)/python -m mrta.replication train ablation

train-paper-budget: $(STAMP) ## Continue the paper policy at 5x5 and 10x10 to the paper's 12000 iterations (hours)
	$(BIN)/python -m mrta.replication train paper-budget

train-dagger: $(STAMP) ## Train (or continue) the DAgger runs: the extended policy taught by the rollout search, then PPO
	$(BIN)/python -m mrta.replication train dagger

train-slim: $(STAMP) ## Train (or continue) the self-labeling runs: the DAgger policy taught by its own best episodes
	$(BIN)/python -m mrta.replication train slim

train-client: $(STAMP) ## Train the Gymnasium env's reference client, sb3-contrib's MaskablePPO at 5x5 (minutes)
	$(BIN)/python -m mrta.replication.experiments.client

search-samples: $(STAMP) ## The Monte Carlo search by samples and candidates under noise (results/search_samples_episodes.csv; resumable)
	$(BIN)/python -m mrta.replication.experiments.search_samples

searched-policies: $(STAMP) ## The searches over the learned policies, noise-free and under noise (results/searched_*_episodes.csv; 25 min on 2 cores, resumable)
	$(BIN)/python -m mrta.replication.experiments.searched

# The defaults make the shipped files (results/exact; each records its seconds); more scales are the same commands
# (EXACT_SCALES="3x3 4x4 5x5 10x10", HINDSIGHT_SCALES="3x3 4x4 5x5"), hours each beyond 4x4.
COLGEN_SCALES ?= 3x3 4x4 5x5 10x10
EXACT_SCALES ?= 3x3 4x4
HINDSIGHT_SCALES ?= 3x3
# The penalized search proves too few episodes beyond 3x3 for its bound to pass the plain one (results/penalized.md).
PENALIZED_SCALES ?= 3x3
# The column generation with exact group pricing costs minutes an instance at 3x3: the first instances only.
COLGEN_EXACT_SCALES ?= 3x3
COLGEN_EXACT_COUNT  ?= 6
EXACT_NODES  ?=
exact: $(STAMP) ## Exact schedules and bounds of the test sets (noise-free, and in hindsight under noise) into results/exact (hours; resumable)
	$(BIN)/mrta exact sweep
	$(BIN)/mrta exact colgen $(COLGEN_SCALES)
	$(BIN)/mrta exact colgen $(COLGEN_EXACT_SCALES) --exact-states 200000 --count $(COLGEN_EXACT_COUNT)
	$(BIN)/mrta exact solve $(EXACT_SCALES) $(if $(EXACT_NODES),--nodes $(EXACT_NODES))
	$(BIN)/mrta exact hindsight $(HINDSIGHT_SCALES) $(if $(EXACT_NODES),--nodes $(EXACT_NODES))
	$(BIN)/mrta exact penalized $(PENALIZED_SCALES) --end-weight 0.5 $(if $(EXACT_NODES),--nodes $(EXACT_NODES))

# Reproduction: every notebook runs through papermill into $(OUT); QUICK=1 runs the tiny parameters into .quick/.
NOTEBOOKS := $(sort $(wildcard notebooks/*.ipynb))
QUICK   ?= 0
RETRAIN ?= 0
ifeq ($(QUICK),1)
OUT    := .quick
PARAMS := -p quick True
else
OUT    := results
# CP-SAT: 0.5 deterministic seconds per instance (a few wall seconds here); the lookahead only where it is cheap.
PARAMS := -p quick False -p instances 50 -p cpsat_limit 0.5 \
	-y '{groups: [25, 30, 35, 40, 45, 50, 55, 60, 65, 70, 75, 80], cpsat_scales: [5x5, 10x10], lookahead_scales: [5x5, 10x10, 15x15, 20x20], rollout_scales: [5x5, 10x10, 15x15, 20x20], search_scales_noise_free: [5x5, 10x10, 15x15, 20x20], search_scales_noisy: [5x5, 10x10, 15x15, 20x20], deep_scales: [5x5, 10x10], clairvoyant_scales: [5x5, 10x10], regret_scales: [5x5, 10x10], regret_instances: 10, size_instances: 10, first_settings: null, probe_instances: 3, large_instances: 20, \
	ablation_scales: [10x10, 20x20], noisy_instances: 50, noise_free_scales: [3x3, 4x4, 5x5, 10x10], \
	noisy_scales: [5x5, 10x10, 20x20], teacher_scales: [3x3], loss_instances: 10, score_starts: True}'
endif
ifeq ($(RETRAIN),1)
PARAMS += -p retrain True
endif
# ONLY=1: only the notebook targets named (`make results/10_optimality.ipynb ONLY=1`), reading what the notebooks
# before them left in $(OUT) instead of running them again.
ONLY ?= 0
# Every "Made by" line names the command that made it (a manual papermill run says so instead).
MADE_BY := make $(if $(filter 1,$(ONLY)),$(MAKECMDGOALS) ONLY=1,reproduce)$(if $(filter 1,$(QUICK)), QUICK=1)$(if $(filter 1,$(RETRAIN)), RETRAIN=1)$(if $(filter ray,$(BACKEND)), BACKEND=ray)
PARAMS += -p made_by '$(MADE_BY)'
EXECUTED := $(patsubst notebooks/%.ipynb,$(OUT)/%.ipynb,$(NOTEBOOKS))

reproduce: $(EXECUTED) ## Regenerate calibration, Tables I-II, Figure 4, strong baselines and bounds, verdict (QUICK=1: tiny; RETRAIN=1: train first; BACKEND=ray)
	@echo "done: $(OUT)/"

# The quick path runs each notebook from notebooks/, as Jupyter does (make lab, nbconvert --execute), so that
# make test sees every notebook find the repository's files wherever it starts; the full run from the root.
NOTEBOOK_CWD := $(if $(filter 1,$(QUICK)),notebooks,.)
# Each notebook prints its elapsed time; its log goes to $(OUT)/.NAME.log. It runs through papermill with only the
# parameters it declares (python -m mrta.replication execute), so its injected cell says what it ran with.
$(OUT)/%.ipynb: notebooks/%.ipynb $(STAMP) FORCE
	@mkdir -p $(OUT)
	@echo "==> $< -> $@"
	@start=$$(date +%s); \
	$(BIN)/python -m mrta.replication execute --cwd $(NOTEBOOK_CWD) $(PARAMS) -p out_dir $(OUT) $< $@ > $(OUT)/.$*.log 2>&1 \
		|| { tail -40 $(OUT)/.$*.log; exit 1; }; \
	echo "    $@: $$(( $$(date +%s) - start )) s"

FORCE:

# Each notebook after the notebooks whose files it reads (from the manifest, mrta/replication/artifacts.py), so any
# notebook target builds what it reads first and `make -j2 reproduce` runs them in a correct order.
ifneq ($(ONLY),1)
include notebooks/dependencies.mk
endif

LAB_STAMP := $(VENV)/.lab-installed
$(LAB_STAMP): $(STAMP)
	$(BIN)/pip install --quiet -e '.[dev,lab]'
	touch $(LAB_STAMP)

# LAB_ARGS: more options for JupyterLab (--port=8889, --no-browser, ...); as root it needs --allow-root, added here.
LAB_ARGS ?=
# Served from the root, so that both notebooks/ and the executed notebooks in results/ (with their figures) open.
lab: $(LAB_STAMP) ## Open the notebooks (notebooks/) and the executed ones (results/) in JupyterLab (LAB_ARGS=...)
	$(BIN)/jupyter lab $(if $(filter 0,$(shell id -u)),--allow-root) --ServerApp.root_dir=. \
		--LabApp.default_url=/lab/tree/notebooks $(LAB_ARGS)

clean: ## Remove the environment and caches
	rm -rf $(VENV) .quick notebooks/.quick .pytest_cache .ruff_cache .hypothesis build *.egg-info
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
