#!/usr/bin/env bash
# Create the virtual environment and install rfgrasp-bt with everything it needs, system libraries included.
set -euo pipefail
PYTHON="${1:-python3.11}"
VENV="${2:-.venv}"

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
# torch first, pinned, so no other requirement pulls a multi-GB CUDA build.
"$VENV/bin/python" -m pip install -q "torch==2.13.0"
"$VENV/bin/python" -m pip install -q -e ".[dev,ray]"
