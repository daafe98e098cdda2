# shellcheck shell=bash
# Wall seconds per phase of a resumable script, summed over its runs in one file of "<phase> <seconds>" lines (a
# rerun that skips what is done adds the seconds of its checks), written atomically after each phase and when the
# script ends inside one (an error, Ctrl-C: the seconds it ran are kept, as the work it committed is):
#   source scripts/lib/phases.sh; phases_init FILE demos train eval
#   phase_start demos; ...; phase_end demos; phase_minutes demos   # -> 12.3
declare -A PHASE_SECONDS=()
PHASE_RUNNING=""
phases_init() {
    PHASES_FILE=$1
    shift
    local name phase seconds
    for name in "$@"; do PHASE_SECONDS[$name]=0; done
    if [ -f "$PHASES_FILE" ]; then
        while read -r phase seconds; do PHASE_SECONDS[$phase]=$seconds; done < "$PHASES_FILE"
    fi
    trap '_phases_on_exit' EXIT
}
phase_start() { PHASE_RUNNING=$1; PHASE_T0=$(date +%s); }
phase_end() {
    local name
    if [ "$1" != "$PHASE_RUNNING" ]; then
        echo "phases.sh: phase_end $1, but the phase running is '${PHASE_RUNNING}'" >&2
        return 2
    fi
    PHASE_SECONDS[$1]=$(( ${PHASE_SECONDS[$1]:-0} + $(date +%s) - PHASE_T0 ))
    PHASE_RUNNING=""
    for name in "${!PHASE_SECONDS[@]}"; do echo "$name ${PHASE_SECONDS[$name]}"; done | sort > "$PHASES_FILE.tmp"
    mv "$PHASES_FILE.tmp" "$PHASES_FILE"
}
_phases_on_exit() {
    local status=$?
    if [ -n "$PHASE_RUNNING" ]; then phase_end "$PHASE_RUNNING"; fi
    return $status
}
phase_minutes() { awk -v s="${PHASE_SECONDS[$1]:-0}" 'BEGIN { printf "%.1f", s / 60 }'; }
