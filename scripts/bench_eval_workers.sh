#!/usr/bin/env bash
# Closed-loop evaluation throughput, one worker against several, in one run on the same seeds: the table of
# README's "workers" line. Each run evaluates the same episodes into its own scratch folder; the records must agree.
#   bash scripts/bench_eval_workers.sh [CHECKPOINT] [TASKS] [EPISODES] [WORKERS...]
# Defaults: the published Colosseum policy, CloseBox-v1,ReachAndDrag-v1, 10 episodes per task, workers 1 and 2.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
CHECKPOINT=${1:-results/weights/colosseum/sam2act.safetensors}
TASKS=${2:-CloseBox-v1,ReachAndDrag-v1}
EPISODES=${3:-10}
WORKERS=(1 2)
if [ $# -gt 3 ]; then WORKERS=("${@:4}"); fi
SCRATCH=$(mktemp -d)
trap 'rm -rf "$SCRATCH"' EXIT
NTASKS=$(tr ',' '\n' <<< "$TASKS" | wc -l)
echo "| workers | episodes | wall s | episodes / min |"
echo "|---|---|---|---|"
for w in "${WORKERS[@]}"; do
    start=$(date +%s.%N)
    $PY -m eval checkpoint="$CHECKPOINT" tasks="$TASKS" episodes="$EPISODES" workers="$w" video=false \
        out="$SCRATCH/w$w" > "$SCRATCH/w$w.log" 2>&1 || { cat "$SCRATCH/w$w.log" >&2; exit 1; }
    seconds=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
    echo "| $w | $(( NTASKS * EPISODES )) | $seconds | $(awk -v n=$(( NTASKS * EPISODES )) -v s="$seconds" 'BEGIN { printf "%.1f", 60 * n / s }') |"
done
# The same episodes whatever the workers: success and keyframes per seed.
$PY - "$SCRATCH" "${WORKERS[@]}" <<'PYEOF'
import json, sys
from pathlib import Path
root, workers = Path(sys.argv[1]), sys.argv[2:]
def outcomes(w):
    return {(p.parent.name, p.name): (r["result"]["success"], r["result"]["keyframes"])
            for p in sorted((root / f"w{w}" / "none").glob("*/seed_*.json")) for r in [json.loads(p.read_text())]}
first = outcomes(workers[0])
same = all(outcomes(w) == first for w in workers[1:])
print(f"records of the same episodes agree: {'yes' if same else 'NO'}")
sys.exit(0 if same else 1)
PYEOF
