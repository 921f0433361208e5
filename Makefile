# mrta: every target that needs the environment builds it first, so a fresh clone needs only `make <target>`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.DEFAULT_GOAL := help
.PHONY: help install test lint bench train train-seeds train-ablation reproduce lab clean FORCE

help: ## Show this help
	@grep -E '^[a-zA-Z_-]+:.*?## ' $(MAKEFILE_LIST) | awk 'BEGIN {FS = ":.*?## "}; {printf "  make %-15s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	# torch first, pinned: the local CPU build, never the multi-GB CUDA one.
	$(BIN)/pip install --quiet torch==2.13.0
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $(STAMP)

install: $(STAMP) ## Create .venv and install torch (CPU) and the package with its dev tools

test: $(STAMP) ## Run the test suite and the notebooks' quick path (sets everything up from nothing)
	$(BIN)/pytest -q -n 2
	$(MAKE) --no-print-directory reproduce QUICK=1
	$(BIN)/python -m mrta.replication.notebook_check .quick

lint: $(STAMP) ## Check the code with ruff
	$(BIN)/ruff check mrta tests notebooks
	$(BIN)/ruff format --check mrta tests notebooks

bench: $(STAMP) ## Print simulator speed against the targets
	$(BIN)/mrta bench

# The shipped checkpoints, from the presets in mrta/train.py; resumable at any point. The paper policy: warm
# start by cloning MinInterfere, then REINFORCE. The extended policy (ours): cloning srpt, then PPO; its 15x15 and
# 20x20 runs start from the 10x10 one, so 10x10 comes first.
CHECKPOINTS := results/checkpoints
SCALES := 5x5 10x10 15x15 20x20
EXTENDED_SCALES := 10x10 5x5 15x15 20x20

train: $(STAMP) ## Train (or continue) the paper and extended policies' checkpoints in results/checkpoints
	@for scale in $(SCALES); do \
		echo "$(BIN)/mrta train --preset $$scale --resume --out $(CHECKPOINTS)/$$scale.pt"; \
		$(BIN)/mrta train --preset $$scale --resume --out $(CHECKPOINTS)/$$scale.pt || exit 1; \
	done
	@for scale in $(EXTENDED_SCALES); do \
		echo "$(BIN)/mrta train --preset extended-$$scale --resume --out $(CHECKPOINTS)/extended/$$scale.pt"; \
		$(BIN)/mrta train --preset extended-$$scale --resume --out $(CHECKPOINTS)/extended/$$scale.pt || exit 1; \
	done

# Training variance (our addition): two more seeds of both policies at 20x20, each trained as its shipped seed-0
# checkpoint was (the extended one through its own 10x10 run). Notebook 07 reports the three seeds' spread.
SEEDS := 1 2
train-seeds: $(STAMP) ## Train (or continue) the seed runs of both policies at 20x20 (results/checkpoints/seeds)
	@for seed in $(SEEDS); do \
		dir=$(CHECKPOINTS)/seeds; \
		for run in "20x20 paper/20x20-seed$$seed" "extended-10x10 extended/10x10-seed$$seed" \
			"extended-20x20 extended/20x20-seed$$seed --init-from $$dir/extended/10x10-seed$$seed.pt"; do \
			set -- $$run; preset=$$1; out=$$2; shift 2; \
			echo "$(BIN)/mrta train --preset $$preset --seed $$seed $$* --resume --out $$dir/$$out.pt"; \
			$(BIN)/mrta train --preset $$preset --seed $$seed $$* --resume --out $$dir/$$out.pt || exit 1; \
		done; \
	done

# The ablation's runs (our addition, notebook 07): one change at a time from the paper policy's preset.
ABLATION := features features-srpt advice-srpt advice-srpt-imitation-only
ABLATION_SCALES := 20x20 10x10
train-ablation: $(STAMP) ## Train (or continue) the ablation's runs (results/checkpoints/ablation)
	@for scale in $(ABLATION_SCALES); do for key in $(ABLATION); do \
		echo "$(BIN)/mrta train --preset ablation-$$key-$$scale --resume --out $(CHECKPOINTS)/ablation/$$key/$$scale.pt"; \
		$(BIN)/mrta train --preset ablation-$$key-$$scale --resume --out $(CHECKPOINTS)/ablation/$$key/$$scale.pt \
			|| exit 1; \
	done; done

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
	-y '{groups: [25, 30, 35, 40, 45, 50, 55, 60, 65, 70, 75, 80], cpsat_scales: [5x5, 10x10], lookahead_scales: [5x5, 10x10], \
	ablation_scales: [10x10, 20x20]}'
endif
ifeq ($(RETRAIN),1)
PARAMS += -p retrain True
endif
EXECUTED := $(patsubst notebooks/%.ipynb,$(OUT)/%.ipynb,$(NOTEBOOKS))

reproduce: $(EXECUTED) ## Regenerate calibration, Tables I-II, Figure 4, strong baselines and bounds, verdict (QUICK=1: tiny; RETRAIN=1: train first)
	@echo "done: $(OUT)/"

# Each notebook prints its elapsed time; papermill's cell progress goes to the terminal, its log to $(OUT)/.NAME.log.
$(OUT)/%.ipynb: notebooks/%.ipynb $(STAMP) FORCE
	@mkdir -p $(OUT)
	@echo "==> $< -> $@"
	@start=$$(date +%s); \
	$(BIN)/papermill --cwd . --log-level WARNING $(PARAMS) -p out_dir $(OUT) $< $@ > $(OUT)/.$*.log \
		|| { tail -40 $(OUT)/.$*.log; exit 1; }; \
	echo "    $@: $$(( $$(date +%s) - start )) s"

FORCE:

LAB_STAMP := $(VENV)/.lab-installed
$(LAB_STAMP): $(STAMP)
	$(BIN)/pip install --quiet -e '.[dev,lab]'
	touch $(LAB_STAMP)

lab: $(LAB_STAMP) ## Open the notebooks in JupyterLab with the project's environment
	$(BIN)/jupyter lab notebooks/

clean: ## Remove the environment and caches
	rm -rf $(VENV) .quick .pytest_cache .ruff_cache .hypothesis build *.egg-info
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
