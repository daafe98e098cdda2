#!/usr/bin/env bash
# Idempotent bootstrap for a fresh Debian 12 / 13 machine:
#   1. the software Vulkan driver SAPIEN renders with (Mesa lavapipe >= 24.3),
#   2. a .venv with torch, sam2 and the project installed with its extras,
#   3. `pip check`.
# Re-running it only redoes a step whose inputs changed.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
VENV="$ROOT/.venv"
PY=${PYTHON:-python3}
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
LOG="$ROOT/.setup.log"  # every tool's own output; shown only when a step fails

# step "what" cmd...: one progress line per step, the command's output into $LOG, the log's tail on failure.
step() {
    local what=$1; shift
    printf '[setup] %s ... ' "$what"
    if "$@" >>"$LOG" 2>&1; then
        echo ok
    else
        echo FAILED
        echo "[setup] the last lines of $LOG:" >&2
        tail -n 40 "$LOG" >&2
        exit 1
    fi
}

mesa_ok() {
    local v
    v=$(dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null || true)
    [ -n "$v" ] && dpkg --compare-versions "$v" ge 24.3
}

install_vulkan() {
    if mesa_ok; then return 0; fi
    local major
    major=$(cut -d. -f1 /etc/debian_version 2>/dev/null || echo "")
    local release=()
    if [ "$major" = "12" ]; then
        if ! grep -rqs "bookworm-backports" /etc/apt/sources.list /etc/apt/sources.list.d/; then
            echo "deb http://deb.debian.org/debian bookworm-backports main" | $SUDO tee /etc/apt/sources.list.d/backports.list >/dev/null
        fi
        release=(-t bookworm-backports)
    fi
    step "apt-get update" $SUDO apt-get update -qq
    step "Mesa lavapipe (Debian ${major:-unknown})" env DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq \
        "${release[@]}" mesa-vulkan-drivers libvulkan1
    mesa_ok || echo "[setup] WARNING: Mesa lavapipe >= 24.3 not available; SAPIEN rendering will fail, state-only tasks still work" >&2
}

install_python() {
    [ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"
    local stamp="$VENV/.sam2act-ms-installed"
    local want
    want=$(cat pyproject.toml scripts/setup.sh | sha256sum | cut -d' ' -f1)
    if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then return 0; fi
    step "pip, setuptools, wheel" "$VENV/bin/pip" install -q --upgrade pip setuptools wheel
    # torch first (pip resolves it to the newest release the ranges admit: 2.14.1 / 0.29.1 here).
    step "torch, torchvision, numpy<2" "$VENV/bin/pip" install -q "torch>=2.5,<2.15" "torchvision>=0.20,<0.30" \
        "numpy>=1.24,<2"
    # sam2 ships as an sdist whose build wants torch: build against the installed one, without its CUDA kernel.
    if ! "$VENV/bin/python" -c "import sam2" 2>/dev/null; then
        step "sam2 1.1.0 (built without its CUDA kernel)" env SAM2_BUILD_CUDA=0 "$VENV/bin/pip" install -q \
            --no-build-isolation "sam2==1.1.0"
    fi
    step "the project and its extras (mani-skill, torchrl, ...)" "$VENV/bin/pip" install -q -e ".[language,dev]"
    step "pip check" "$VENV/bin/pip" check
    echo "$want" > "$stamp"
}

: >"$LOG"
install_vulkan
install_python
echo "[setup] ready: $VENV (tool output in $LOG)"
