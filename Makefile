# sam2act-ms: `make demo` runs the main job end to end on the CPU defaults; `make test` runs the test suite.
# Every target but clean bootstraps the machine first (Mesa lavapipe for SAPIEN, .venv), idempotently.
# What each target does and how long it takes: README.md; the detail: docs/.
PY := .venv/bin/python
export OMP_NUM_THREADS ?= 2
DEMO_EPISODES ?= 20
DEMO_STAGE1_STEPS ?= 1000
DEMO_STAGE2_STEPS ?= 500
DEMO_WORKERS ?= 2
EVAL_EPISODES ?= 6

.PHONY: setup test test-slow demo reproduce memorybench-factors colosseum gallery bench clean

setup:
	@bash scripts/setup.sh

# The test files run in one process per core (pytest-xdist; a file's tests share its fixtures in one process),
# each with one intra-op thread, for speed: two 2-thread processes on 2 cores wait on each other's threads. The
# resume tests set 1 and 2 threads themselves (tests/test_trainer.py, ``threads``).
test: setup
	OMP_NUM_THREADS=1 $(PY) -m pytest -q -n auto --dist loadfile

test-slow: setup
	$(PY) -m pytest -q -m slow

# The project's result, short: ReopenDrawer only (20 demos, 1,000 stage-1 steps, 500 stage-2 steps of 2 windows in 2
# torchrun processes), SAM2Act (stage 1) against SAM2Act+ (stage 2) on 6 test episodes, open loop and closed loop.
# Every step resumes; rerunning skips what is done.
demo: setup
	REPRO_OUT=runs/demo REPRO_DATA=data/demo REPRO_TRAIN_EPISODES=$(DEMO_EPISODES) REPRO_VAL_EPISODES=3 \
		REPRO_TEST_EPISODES=$(EVAL_EPISODES) REPRO_STAGE1_STEPS=$(DEMO_STAGE1_STEPS) \
		REPRO_STAGE2_STEPS=$(DEMO_STAGE2_STEPS) REPRO_EVAL_EVERY=400 REPRO_WORKERS=$(DEMO_WORKERS) REPRO_STAGE2_PROCS=2 \
		bash scripts/reproduce_task.sh ReopenDrawer-v1
	$(PY) -m eval.memorybench runs=runs/demo out=runs/demo
	@echo "Rollout videos of test seed 1000000, SAM2Act then SAM2Act+:"
	@for policy in sam2act sam2act_plus; do \
		ls runs/demo/ReopenDrawer-v1/eval_$$policy/none/ReopenDrawer-v1/seed_1000000.mp4 || exit 1; done

# The published numbers (results/memorybench_cpu.{json,md}): every MemoryBench task whose published rows are missing
# or stale (made by other code), with the sizes they were measured with (docs/results.md), and the random-pose
# baseline; fresh rows are carried over. Resumable: each step skips what is done.
reproduce: setup
	bash scripts/reproduce.sh

# The MemoryBench tasks under every Colosseum factor: the published SAM2Act+ and SAM2Act of each task (results/weights)
# on 8 test episodes per factor, into the "factors" block of results/memorybench_cpu.json and its table in the .md.
# No training. Sizes: the FACTORS_* variables of scripts/memorybench_factors.sh. Resumable: each episode is kept.
memorybench-factors: setup
	bash scripts/memorybench_factors.sh

# The Colosseum result (results/colosseum_cpu.{json,md,png}, docs/evaluation.md): one multi-task stage-1 SAM2Act on
# the unperturbed demos of 8 suite tasks, evaluated under none, each factor that applies and all, and the random-pose
# baseline. Sizes: the COLOSSEUM_* variables of scripts/colosseum.sh. Resumable: each step skips what is done.
colosseum: setup
	bash scripts/colosseum.sh

gallery: setup
	$(PY) -m tasks.demo_gallery out=docs

bench: setup
	$(PY) -m benchmarks.env_steps
	$(PY) -m benchmarks.renderer
	$(PY) -m benchmarks.models
	$(PY) -m benchmarks.variation_signature
	@for r in data/memorybench/replay/ReopenDrawer-v1 data/demo/replay/ReopenDrawer-v1; do \
		if [ -d $$r ]; then $(PY) -m trainer.bench replay=$$r; exit $$?; fi; \
	done; echo "trainer.bench: no ReopenDrawer replay yet (run make demo or make reproduce first)"

clean:
	rm -rf data runs .pytest_cache
