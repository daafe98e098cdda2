# sam2act-ms: `make demo` runs the main job end to end on the CPU defaults; `make test` runs the test suite.
# Both bootstrap the machine first (Mesa lavapipe for SAPIEN, .venv with the project), idempotently.
PY := .venv/bin/python
export OMP_NUM_THREADS ?= 2
DEMO_EPISODES ?= 4
DEMO_WORKERS ?= 2
DEMO_OUT ?= data/demos
TASKS := ReopenDrawer-v1 PutBlockBack-v1 RearrangeBlock-v1

.PHONY: setup test test-slow demo gallery bench clean

setup:
	@bash scripts/setup.sh

test: setup
	$(PY) -m pytest -q

test-slow: setup
	$(PY) -m pytest -q -m slow

# Until training lands: a few demos per task, then the task gallery.
demo: setup
	@for t in $(TASKS); do \
		$(PY) -m tasks.generate --task $$t --episodes $(DEMO_EPISODES) --out $(DEMO_OUT) --workers $(DEMO_WORKERS) || exit 1; \
	done
	$(PY) -m tasks.task_gallery --out docs

bench: setup
	$(PY) -m tasks.bench
	$(PY) -m sam2act_ms.geometry.bench
	$(PY) -m sam2act_ms.models.bench

clean:
	rm -rf data runs .pytest_cache
