#!/usr/bin/env bash
# Create the virtual environment and install rfgrasp-bt with everything it needs, system libraries included.
set -euo pipefail
# Usage: setup.sh [PYTHON] [VENV] [EXTRAS]; EXTRAS is empty (what runs: `make demo`) or e.g. "dev" (`make test`).
PYTHON="${1:-python3.11}"
VENV="${2:-.venv}"
EXTRAS="${3:-}"
TORCH="torch==2.13.0"
TORCH_CPU_INDEX="https://download.pytorch.org/whl/cpu"

need_system_package() {
    dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed" && return 1
    return 0
}

# open3d loads libusb-1.0 at import time; EGL/GL libraries are not needed (headless TINY renderer).
SYSTEM_PACKAGES=(libusb-1.0-0 libgomp1)
missing=()
for pkg in "${SYSTEM_PACKAGES[@]}"; do
    if command -v dpkg-query >/dev/null && need_system_package "$pkg"; then missing+=("$pkg"); fi
done
if [ "${#missing[@]}" -gt 0 ]; then
    if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null; then
        if [ -z "$(ls -A /var/lib/apt/lists 2>/dev/null | grep -v -e lock -e partial)" ]; then
            apt-get update -qq
        fi
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" \
            || { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}"; }
    else
        echo "rfgrasp-bt needs the system package(s): ${missing[*]}" >&2
        echo "Install them with: sudo apt-get install ${missing[*]}" >&2
        exit 1
    fi
fi

if ! command -v "$PYTHON" >/dev/null; then PYTHON=python3; fi
"$PYTHON" -c 'import sys; sys.exit(0 if sys.version_info[:2] == (3, 11) else 1)' || {
    echo "rfgrasp-bt needs Python 3.11 (found $("$PYTHON" --version 2>&1))" >&2; exit 1; }

[ -x "$VENV/bin/python" ] || "$PYTHON" -m venv "$VENV"
"$VENV/bin/python" -m pip install -q --upgrade pip
# torch first, pinned, from PyTorch's CPU-only index: the default Linux wheel depends on several GB of CUDA
# runtime packages. Where that index cannot be reached (a machine that reaches only its configured index),
# the configured index is used: one short try, no retries, so setup does not hang.
if ! "$VENV/bin/python" -m pip install -q --timeout 5 --retries 0 --index-url "$TORCH_CPU_INDEX" "$TORCH"; then
    echo "setup: $TORCH_CPU_INDEX cannot be reached; installing $TORCH from the configured index" >&2
    "$VENV/bin/python" -m pip install -q "$TORCH"
fi
"$VENV/bin/python" -c 'import sys, torch; sys.exit(0 if torch.version.cuda is None else 1)' \
    || echo "setup: warning: the configured index gave a CUDA build of torch (a CPU one is wanted)" >&2
"$VENV/bin/python" -m pip install -q -e ".${EXTRAS:+[$EXTRAS]}"
