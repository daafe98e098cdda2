#!/usr/bin/env bash
# The Colosseum result (make colosseum): one multi-task stage-1 SAM2Act trained on the unperturbed demos of the
# chosen suite tasks, evaluated closed loop under none, every factor that applies to each task, and all, beside the
# random-pose baseline under none; then python -m eval.colosseum out=... publishes results/colosseum_cpu.{json,md,png}.
#   bash scripts/colosseum.sh
# Every step resumes or skips what is done (tasks.generate, trainer.stage1 and eval resume), so the script can be
# stopped and run again. Sizes and places come from the environment, with CPU defaults:
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
# The default tasks: the 8 suite tasks whose demonstrators are both reliable (>= 95 % solved) and fast (<= 6.2 s a
# demo) in results/colosseum_demonstrators.json (seeds 600000-600099): BasketballInHoop 99 % 1.7 s, CloseBox 100 %
# 2.1 s, CloseLaptopLid 100 % 1.5 s, MeatOnGrill 95 % 3.3 s, OpenDrawer 100 % 1.6 s, SlideBlockToColorTarget 100 %
# 2.4 s, ReachAndDrag 99 % 6.2 s, PlaceWineAtRackLocation 100 % 5.5 s. Left out: Hockey (97 %, 6.3 s),
# InsertOntoSquarePeg (96 %, 7.9 s), TurnOvenOn (96 %, 8.0 s), StackCups (16 s a demo) and GetIceFromFridge (not
# measured there). Together the 8 take all 14 factors (ro_texture only on PlaceWineAtRackLocation). In the suite's
# (the paper's table's) order:
TASKS_DEFAULT="BasketballInHoop-v1 CloseBox-v1 CloseLaptopLid-v1 MeatOnGrill-v1 OpenDrawer-v1"
TASKS_DEFAULT+=" SlideBlockToColorTarget-v1 ReachAndDrag-v1 PlaceWineAtRackLocation-v1"
read -r -a TASKS <<< "${COLOSSEUM_TASKS-$TASKS_DEFAULT}"
read -r -a SETTINGS <<< "${COLOSSEUM_SETTINGS:-}"   # default: none, every factor that applies somewhere, all
TRAIN_EPISODES=${COLOSSEUM_TRAIN_EPISODES:-20}     # training demos per task, seeds 0..N-1, unperturbed
VAL_EPISODES=${COLOSSEUM_VAL_EPISODES:-3}          # per task, the in-training open-loop metrics of every task
EPISODES=${COLOSSEUM_EPISODES:-10}                 # test episodes per task and setting (the test seeds, sam2act_ms/data/seeds.py)
RANDOM_EPISODES=${COLOSSEUM_RANDOM_EPISODES:-5}  # the random-pose baseline's, per task, under none: 5, as most of its
# episodes run all their keyframes (10 per task took 15.1 of the 96.2 evaluation minutes on 2026-12-22)
STEPS=${COLOSSEUM_STEPS:-6000}
# The SE(3) augmentation's yaw range (degrees; configs/train/stage1_cpu.yaml has RVT-2's 45). 0 by default: with
# +-45 deg the policy read the gripper's yaw off the rotated views and missed it by up to 40 deg in closed loop on the
# tasks whose demos hold one yaw throughout (PlaceWineAtRackLocation 0/10, MeatOnGrill 5/10; docs/results.md).
AUGMENT_YAW_DEG=${COLOSSEUM_AUGMENT_YAW_DEG:-0}
EVAL_EVERY=${COLOSSEUM_EVAL_EVERY:-1000}
WORKERS=${COLOSSEUM_WORKERS:-2}                    # processes of tasks.generate and of python -m eval (workers): the
# 2 cores the result was measured on (one intra-op thread each; benchmarks.eval_workers: 1.31x over one)
MAX_KEYFRAMES=${COLOSSEUM_MAX_KEYFRAMES:-25}       # policy steps before an episode fails (RVT-2 / SAM2Act: 25)
VIDEO_EPISODES=${COLOSSEUM_VIDEO_EPISODES:-1}      # filmed episodes per task and setting; 0: no videos
CONFIG=${COLOSSEUM_CONFIG:-configs/train/stage1_cpu.yaml}
read -r -a TRAIN_ARGS <<< "${COLOSSEUM_TRAIN_ARGS:-}"  # more trainer overrides, e.g. model.encoder.checkpoint=...
TRAIN_PROCS=${COLOSSEUM_TRAIN_PROCS:-1}            # > 1: torchrun processes (one per GPU at paper scale)
RETRAIN=${COLOSSEUM_RETRAIN:-0}                    # 1: train even when the published weights match the code
# 1: evaluate $WEIGHTS as they are (weights trained elsewhere, or whose record the reusable check refuses): no demos,
# no training; the result still carries the weights' own record of the code that trained them.
EVAL_ONLY=${COLOSSEUM_EVAL_ONLY:-0}
DATA=${COLOSSEUM_DATA:-data/colosseum}
OUT=${COLOSSEUM_OUT:-runs/colosseum}
RESULT=${COLOSSEUM_RESULT:-results/colosseum_cpu.json}  # writes it and the .md and .png beside it
WEIGHTS=${COLOSSEUM_WEIGHTS:-results/weights/colosseum/sam2act.safetensors}
README=${COLOSSEUM_README-README.md}               # gets the result's short table (its colosseum-table block); empty: none

say() { echo "[colosseum] $*"; }
VALIDATION_SEED_START=$($PY -c "import sam2act_ms.data.seeds as seeds; print(seeds.VALIDATION_SEED_START)")

# What to evaluate, from the tasks' Colosseum configs; this also checks the task and setting names, before any
# heavy work.
TASK_LIST=$(IFS=,; echo "${TASKS[*]}")
SETTINGS_ARGS=()
if [ "${#SETTINGS[@]}" -gt 0 ]; then SETTINGS_ARGS=(settings="$(IFS=,; echo "${SETTINGS[*]}")"); fi
if ! PLAN=$($PY -m eval.colosseum plan=true tasks="$TASK_LIST" ${SETTINGS_ARGS[@]+"${SETTINGS_ARGS[@]}"}); then
    echo "scripts/colosseum.sh: COLOSSEUM_TASKS='${TASKS[*]}' / COLOSSEUM_SETTINGS='${SETTINGS[*]}' refused" \
         "(the reason is above)" >&2
    exit 2
fi
mapfile -t PLAN_LINES <<< "$PLAN"
say "tasks: ${TASKS[*]}; settings: $(cut -d' ' -f1 <<< "$PLAN" | tr '\n' ' ')"

# Phase seconds, summed over the runs of this script into the same $OUT (a rerun that skips adds its checks).
mkdir -p "$OUT"
source scripts/lib/phases.sh
phases_init "$OUT/phase_seconds" demos train eval

REUSE=0
if [ "$EVAL_ONLY" = 1 ]; then
    if [ "$RETRAIN" = 1 ] || [ ! -f "$WEIGHTS" ]; then
        echo "scripts/colosseum.sh: COLOSSEUM_EVAL_ONLY=1 evaluates COLOSSEUM_WEIGHTS='$WEIGHTS' as they are: it needs" \
             "that file and excludes COLOSSEUM_RETRAIN=1" >&2
        exit 2
    fi
    REUSE=1
    say "evaluating $WEIGHTS as they are (COLOSSEUM_EVAL_ONLY=1): no demos, no training"
elif [ "$RETRAIN" != 1 ] && [ -f "$WEIGHTS" ]; then
    if $PY -m eval.colosseum reusable="$WEIGHTS" tasks="$TASK_LIST" steps="$STEPS" \
            train_episodes="$TRAIN_EPISODES" augment_yaw_deg="$AUGMENT_YAW_DEG"; then
        REUSE=1
        say "evaluating the published $WEIGHTS: no demos, no training (COLOSSEUM_RETRAIN=1 trains anew)"
    fi
fi

if [ "$REUSE" = 0 ]; then
    phase_start demos
    $PY -m tasks.generate tasks="$TASK_LIST" episodes="$TRAIN_EPISODES" out="$DATA/train" workers="$WORKERS"
    $PY -m tasks.generate tasks="$TASK_LIST" episodes="$VAL_EPISODES" seed_start="$VALIDATION_SEED_START" \
        obs_every=100000 out="$DATA/val" workers="$WORKERS"
    phase_end demos

    # One stage-1 run over every task: the replay draws each task equally often (data.task_uniform) and the
    # open-loop metrics are logged per task (eval/<task>/... in metrics.jsonl).
    phase_start train
    STAGE1=("$PY" -m trainer.stage1)
    if [ "$TRAIN_PROCS" -gt 1 ]; then
        STAGE1=("$(dirname "$PY")/torchrun" --standalone --nproc_per_node "$TRAIN_PROCS" -m trainer.stage1)
    fi
    "${STAGE1[@]}" --config "$CONFIG" data.tasks="[$TASK_LIST]" data.demos="$DATA/train" \
        data.replay="$DATA/replay" data.episodes_per_task="$TRAIN_EPISODES" data.task_uniform=true \
        data.eval_demos="$DATA/val" run.eval_every="$EVAL_EVERY" run.dir="$OUT/stage1" run.steps="$STEPS" \
        augment.yaw_range_deg="$AUGMENT_YAW_DEG" \
        ${TRAIN_ARGS[@]+"${TRAIN_ARGS[@]}"}
    phase_end train
    CKPT=$OUT/stage1/checkpoints/last.pt
    if [ ! -f "$WEIGHTS" ] || [ "$CKPT" -nt "$WEIGHTS" ]; then
        $PY -m eval.publish checkpoint="$CKPT" out="$WEIGHTS" minutes.demos="$(phase_minutes demos)" \
            minutes.train="$(phase_minutes train)"
    fi
fi
# The demos' and the training's minutes in the result are those of the run that made the weights (recorded in their
# JSON by eval.publish), also when this run reuses them; none when the weights do not record them.
read -r DEMOS_MINUTES TRAIN_MINUTES <<< "$($PY -c 'import json, sys
minutes = json.load(open(sys.argv[1])).get("minutes") or {}
print(minutes.get("demos", ""), minutes.get("train", ""))' "${WEIGHTS%.safetensors}.json")"

# Closed loop from the published weights: per setting, only on the tasks it applies to.
VIDEO=(video_episodes="$VIDEO_EPISODES")
if [ "$VIDEO_EPISODES" = 0 ]; then VIDEO=(video=false); fi
phase_start eval
for line in "${PLAN_LINES[@]}"; do
    read -r setting applies <<< "$line"
    read -r -a where <<< "$applies"
    PERTURBATION=()
    if [ "$setting" != none ]; then PERTURBATION=(perturbation="$setting"); fi
    say "$setting: ${where[*]}"
    $PY -m eval checkpoint="$WEIGHTS" tasks="$(IFS=,; echo "${where[*]}")" episodes="$EPISODES" out="$OUT/eval" \
        max_keyframes="$MAX_KEYFRAMES" workers="$WORKERS" ${PERTURBATION[@]+"${PERTURBATION[@]}"} "${VIDEO[@]}"
done
$PY -m eval checkpoint=random tasks="$TASK_LIST" episodes="$RANDOM_EPISODES" out="$OUT/random" \
    max_keyframes="$MAX_KEYFRAMES" workers="$WORKERS" video=false
phase_end eval

MINUTES=()
if [ -n "$TRAIN_MINUTES" ]; then
    MINUTES=(minutes.demos="$DEMOS_MINUTES" minutes.train="$TRAIN_MINUTES" minutes.eval="$(phase_minutes eval)")
fi
README_ARGS=()
if [ -n "$README" ]; then README_ARGS=(readme="$README"); fi
$PY -m eval.colosseum results="$OUT/eval" out="$RESULT" random="$OUT/random" weights="$WEIGHTS" \
    ${MINUTES[@]+"${MINUTES[@]}"} \
    ${README_ARGS[@]+"${README_ARGS[@]}"}
say "wrote $RESULT and the .md and .png beside it${README:+, and its table into $README}"
