#!/usr/bin/env bash
# One MemoryBench task at CPU scale, end to end: demos (train, validation, test) -> stage 1 (SAM2Act) -> stage 2
# (SAM2Act+) -> open-loop metrics and closed-loop evaluation of both on the test seeds.
#   bash scripts/reproduce_task.sh ReopenDrawer-v1
# Every step resumes or skips what is done, so the script can be stopped and run again. Sizes come from the
# environment (the Makefile's reproduce and demo targets set them):
set -euo pipefail
cd "$(dirname "$0")/.."
TASK=${1:?usage: reproduce_task.sh <task id>}
PY=${PY:-.venv/bin/python}
OUT=${REPRO_OUT:-runs/memorybench}/$TASK
DATA=${REPRO_DATA:-data/memorybench}
TRAIN_EPISODES=${REPRO_TRAIN_EPISODES:-20}       # training demos, seeds 0..N-1 (stage 2 trains on all of them)
STAGE1_EPISODES=${REPRO_STAGE1_EPISODES:-$TRAIN_EPISODES}  # stage 1 trains on the first N of them
seed_start() { $PY -c "import sam2act_ms.data.seeds as seeds; print(seeds.$1)"; }  # sam2act_ms/data/seeds.py
VALIDATION_SEED_START=$(seed_start VALIDATION_SEED_START)
TEST_SEED_START=$(seed_start TEST_SEED_START)
VAL_EPISODES=${REPRO_VAL_EPISODES:-9}            # in-training open-loop metrics, validation seeds
TEST_EPISODES=${REPRO_TEST_EPISODES:-30}         # measured only: test seeds, variations cycled
STAGE1_STEPS=${REPRO_STAGE1_STEPS:-3000}
STAGE2_STEPS=${REPRO_STAGE2_STEPS:-1000}
AUGMENT_YAW_DEG=${REPRO_AUGMENT_YAW_DEG:-45}     # yaw range (degrees) of the SE(3) augmentation, both stages (RVT-2: 45)
EVAL_EVERY=${REPRO_EVAL_EVERY:-500}
STAGE2_AUGMENT=${REPRO_STAGE2_AUGMENT:-false}    # one SE(3) draw per window (PutBlockBack needs it, see docs/results.md)
WORKERS=${REPRO_WORKERS:-1}
STAGE2_PROCS=${REPRO_STAGE2_PROCS:-1}            # stage-2 processes (torchrun, one thread and one window each per step)

# Wall seconds per phase, summed over the runs of this script: the rows' "minutes" (eval.memorybench_rows).
mkdir -p "$OUT"
source scripts/lib/phases.sh
phases_init "$OUT/phase_seconds" demos stage1 stage2 eval

phase_start demos
$PY -m tasks.generate tasks="$TASK" episodes="$TRAIN_EPISODES" out="$DATA/train" workers="$WORKERS"
$PY -m tasks.generate tasks="$TASK" episodes="$VAL_EPISODES" seed_start="$VALIDATION_SEED_START" obs_every=100000 \
    out="$DATA/val" workers="$WORKERS"
$PY -m tasks.generate tasks="$TASK" episodes="$TEST_EPISODES" seed_start="$TEST_SEED_START" obs_every=100000 \
    out="$DATA/test" workers="$WORKERS"
phase_end demos

COMMON=(data.tasks="[$TASK]" data.demos="$DATA/train" data.eval_demos="$DATA/val" run.eval_every="$EVAL_EVERY")
STAGE1_DATA=(data.replay="$DATA/replay/$TASK")
if [ "$STAGE1_EPISODES" -lt "$TRAIN_EPISODES" ]; then
    STAGE1_DATA=(data.replay="$DATA/replay/$TASK-first$STAGE1_EPISODES" data.episodes_per_task="$STAGE1_EPISODES")
fi
phase_start stage1
$PY -m trainer.stage1 --config configs/train/stage1_cpu.yaml "${COMMON[@]}" "${STAGE1_DATA[@]}" \
    run.dir="$OUT/stage1" run.steps="$STAGE1_STEPS" augment.yaw_range_deg="$AUGMENT_YAW_DEG"
phase_end stage1
# A window is unrolled step by step through small convolutions that one thread runs nearly as fast as two, so on a
# CPU two single-threaded processes train about 1.4x the windows per second of one two-threaded process.
STAGE2=("$PY" -m trainer.stage2)
if [ "$STAGE2_PROCS" -gt 1 ]; then
    STAGE2=(env OMP_NUM_THREADS=1 "$(dirname "$PY")/torchrun" --standalone --nproc_per_node "$STAGE2_PROCS"
            -m trainer.stage2)
fi
phase_start stage2
"${STAGE2[@]}" --config configs/train/stage2_cpu.yaml "${COMMON[@]}" data.replay="$DATA/replay/$TASK" \
    run.dir="$OUT/stage2" run.steps="$STAGE2_STEPS" windows="$STAGE2_PROCS" \
    init="$OUT/stage1/checkpoints/last.pt" augment.enabled="$STAGE2_AUGMENT" augment.per_window=true \
    augment.yaw_range_deg="$AUGMENT_YAW_DEG"
phase_end stage2

phase_start eval
for policy in sam2act:stage1 sam2act_plus:stage2; do
    name=${policy%%:*}
    ckpt="$OUT/${policy##*:}/checkpoints/last.pt"
    $PY -m eval.offline checkpoint="$ckpt" demos="$DATA/test" tasks="$TASK" out="$OUT/offline_$name"
    $PY -m eval checkpoint="$ckpt" tasks="$TASK" episodes="$TEST_EPISODES" out="$OUT/eval_$name"
done
phase_end eval
