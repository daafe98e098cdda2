# sam2act-ms: `make demo` runs the main job end to end on the CPU defaults; `make test` runs the test suite.
# Both bootstrap the machine first (Mesa lavapipe for SAPIEN, .venv with the project), idempotently.
PY := .venv/bin/python
export OMP_NUM_THREADS ?= 2
DEMO_EPISODES ?= 8
DEMO_WORKERS ?= 2
DEMO_OUT ?= data/demos
EVAL_EPISODES ?= 3
TASKS := ReopenDrawer-v1 PutBlockBack-v1 RearrangeBlock-v1

.PHONY: setup test test-slow demo gallery bench clean

setup:
	@bash scripts/setup.sh

test: setup
	$(PY) -m pytest -q

test-slow: setup
	$(PY) -m pytest -q -m slow

# The whole pipeline at CPU scale: demos -> stage 1 (SAM2Act) -> stage 2 (SAM2Act+) -> closed-loop evaluation of
# both. Every step resumes where it stopped; rerunning skips what is done.
demo: setup
	@for t in $(TASKS); do \
		$(PY) -m tasks.generate --task $$t --episodes $(DEMO_EPISODES) --out $(DEMO_OUT) --workers $(DEMO_WORKERS) || exit 1; \
	done
	$(PY) -m tasks.task_gallery --out docs
	$(PY) -m trainer.stage1 --config configs/train/stage1_cpu.yaml data.demos=$(DEMO_OUT)
	$(PY) -m trainer.stage2 --config configs/train/stage2_cpu.yaml data.demos=$(DEMO_OUT)
	$(PY) -m eval --checkpoint runs/stage1/checkpoints/last.pt --episodes $(EVAL_EPISODES) --out runs/eval/sam2act
	$(PY) -m eval --checkpoint runs/stage2/checkpoints/last.pt --episodes $(EVAL_EPISODES) --out runs/eval/sam2act_plus

bench: setup
	$(PY) -m tasks.bench
	$(PY) -m sam2act_ms.geometry.bench
	$(PY) -m sam2act_ms.models.bench

clean:
	rm -rf data runs .pytest_cache
