#!/usr/bin/env bash
# make reproduce: the published MemoryBench table (results/memorybench_cpu.{json,md}, README.md) at CPU scale. Runs
# every task whose published rows are missing or stale (python -m eval.memorybench plan=true: their demos, model,
# trainer or executor code differs from this checkout's) with the sizes it is published with (docs/results.md), and
# the random-pose baseline if its rows are; fresh rows are carried over without training. A finished run folder of
# other code is moved aside to runs/memorybench_stale/ first, so its steps run again; an unfinished one resumes.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
RUNS=runs/memorybench
TASKS=(ReopenDrawer-v1 PutBlockBack-v1 RearrangeBlock-v1)

run_task() {
    case $1 in
        ReopenDrawer-v1) REPRO_STAGE1_STEPS=3000 REPRO_STAGE2_STEPS=1000 bash scripts/reproduce_task.sh "$1" ;;
        PutBlockBack-v1) REPRO_TRAIN_EPISODES=100 REPRO_STAGE1_EPISODES=20 REPRO_STAGE1_STEPS=4000 \
            REPRO_AUGMENT_YAW_DEG=0 REPRO_STAGE2_STEPS=2000 REPRO_STAGE2_PROCS=2 bash scripts/reproduce_task.sh "$1" ;;
        RearrangeBlock-v1) REPRO_STAGE1_STEPS=4000 REPRO_STAGE2_STEPS=700 REPRO_STAGE2_PROCS=2 \
            REPRO_AUGMENT_YAW_DEG=0 bash scripts/reproduce_task.sh "$1" ;;
        random) $PY -m eval checkpoint=random tasks="$(IFS=,; echo "${TASKS[*]}")" episodes=30 out="$RUNS/random" ;;
        *) echo "reproduce.sh: no recipe for $1" >&2; exit 2 ;;
    esac
}

plan=$($PY -m eval.memorybench runs="$RUNS" out=results plan=true)
if [ -n "$plan" ]; then echo "make reproduce: to run: ${plan//$'\n'/, }"; else echo "make reproduce: every row is fresh"; fi
mapfile -t steps <<< "$plan"  # an array, not a read loop: a step's commands must not read the plan from stdin
for step in "${steps[@]}"; do
    read -r task action <<< "$step"
    [ -n "${task:-}" ] || continue
    if [ "$action" = rerun ]; then
        aside="runs/memorybench_stale/$task-$(date -u +%Y%m%dT%H%M%S)"
        mkdir -p runs/memorybench_stale && mv "$RUNS/$task" "$aside"
        echo "make reproduce: $RUNS/$task was made by other code: moved to $aside"
    fi
    run_task "$task"
done
$PY -m eval.memorybench runs="$RUNS" out=results publish_weights=results/weights readme=README.md
