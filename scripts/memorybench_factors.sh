#!/usr/bin/env bash
# The MemoryBench tasks under every Colosseum factor (make memorybench-factors): each task's published SAM2Act+ and
# SAM2Act (results/weights/<task>/) evaluated closed loop on the test seeds, variations cycled, once per factor;
# then python -m eval.memorybench writes the per-factor block ("factors") of results/memorybench_cpu.json and its
# table and heat map, results/memorybench_cpu_factors.md and .png. No training: the published weights are evaluated as they are.
#   bash scripts/memorybench_factors.sh
# Every evaluated episode is committed on its own, so the script can be stopped and run again. Sizes and places
# come from the environment:
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
read -r -a TASKS <<< "${FACTORS_TASKS:-ReopenDrawer-v1 RearrangeBlock-v1 PutBlockBack-v1}"
read -r -a POLICIES <<< "${FACTORS_POLICIES:-sam2act_plus sam2act}"
read -r -a SETTINGS <<< "${FACTORS_SETTINGS:-$($PY -c "from tasks.perturbations.factors import FACTORS; print(*FACTORS)")}"
EPISODES=${FACTORS_EPISODES:-8}     # test episodes per task, policy and factor (seeds from 1,000,000)
WORKERS=${FACTORS_WORKERS:-2}       # processes of python -m eval, one thread each
WEIGHTS=${FACTORS_WEIGHTS:-results/weights}
OUT=${FACTORS_OUT:-runs/memorybench_factors}
RESULTS=${FACTORS_RESULTS:-results}  # the folder of memorybench_cpu.json

# What the published block lacks, SAM2Act+ first (whether a memory survives a factor is the question); an
# evaluation whose episodes are under $OUT already reruns none of them.
TODO=$($PY - "$RESULTS/memorybench_cpu.json" "$EPISODES" "${TASKS[*]}" "${POLICIES[*]}" "${SETTINGS[*]}" <<'EOF'
import sys

from eval.memorybench_factors import evaluations_to_run
from sam2act_ms.utils.cli import InputError

try:
    print("\n".join(evaluations_to_run(sys.argv[1], int(sys.argv[2]), *(names.split() for names in sys.argv[3:]))))
except InputError as e:
    sys.exit(f"scripts/memorybench_factors.sh: FACTORS_POLICIES / FACTORS_SETTINGS: {e}")
EOF
)
echo "[memorybench-factors] $(grep -c . <<< "$TODO" || true) evaluations to run"
while read -r task policy setting; do
    [ -n "$task" ] || continue
    echo "[memorybench-factors] $task $policy $setting"
    $PY -m eval checkpoint="$WEIGHTS/$task/$policy.safetensors" tasks="$task" episodes="$EPISODES" \
        perturbation="$setting" out="$OUT/$task/$policy" workers="$WORKERS" video=false < /dev/null
done <<< "$TODO"
if [ -d "$OUT" ]; then
    $PY -m eval.memorybench runs=null factors="$OUT" out="$RESULTS"
    echo "[memorybench-factors] wrote the factors block of $RESULTS/memorybench_cpu.json," \
         "memorybench_cpu_factors.md and .png"
fi
