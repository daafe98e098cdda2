# shellcheck shell=bash
# Wall seconds per phase of a resumable script, summed over its runs in one file of "<phase> <seconds>" lines (a
# rerun that skips what is done adds the seconds of its checks), written atomically after each phase:
#   source scripts/lib/phases.sh; phases_init FILE demos train eval
#   phase_start; ...; phase_end demos; phase_minutes demos   # -> 12.3
declare -A PHASE_SECONDS=()
phases_init() {
    PHASES_FILE=$1
    shift
    local name phase seconds
    for name in "$@"; do PHASE_SECONDS[$name]=0; done
    if [ -f "$PHASES_FILE" ]; then
        while read -r phase seconds; do PHASE_SECONDS[$phase]=$seconds; done < "$PHASES_FILE"
    fi
}
phase_start() { PHASE_T0=$(date +%s); }
phase_end() {
    local name
    PHASE_SECONDS[$1]=$(( ${PHASE_SECONDS[$1]:-0} + $(date +%s) - PHASE_T0 ))
    for name in "${!PHASE_SECONDS[@]}"; do echo "$name ${PHASE_SECONDS[$name]}"; done | sort > "$PHASES_FILE.tmp"
    mv "$PHASES_FILE.tmp" "$PHASES_FILE"
}
phase_minutes() { awk -v s="${PHASE_SECONDS[$1]:-0}" 'BEGIN { printf "%.1f", s / 60 }'; }
