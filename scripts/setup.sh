#!/usr/bin/env bash
# Idempotent set-up for a fresh Debian 12 machine (root, Python 3.11, no GPU).
# Installs the system libraries that are missing (apt-get), creates .venv and installs wheelsim into it.
# A second run skips every finished step.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"

need_apt=()
ldconfig -p | grep -q 'libusb-1.0.so.0' || need_apt+=(libusb-1.0-0)        # open3d
ldconfig -p | grep -q 'libEGL.so.1' || need_apt+=(libegl1)                  # MuJoCo EGL rendering
[ -e /usr/lib/x86_64-linux-gnu/libEGL_mesa.so.0 ] || [ -e /usr/lib/aarch64-linux-gnu/libEGL_mesa.so.0 ] || need_apt+=(libegl-mesa0 libgl1-mesa-dri)
ldconfig -p | grep -q 'libgomp.so.1' || need_apt+=(libgomp1)                # open3d, torch
ldconfig -p | grep -q 'libGL.so.1' || need_apt+=(libgl1)
if ((${#need_apt[@]})); then
  echo "[setup] apt-get install ${need_apt[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y --no-install-recommends "${need_apt[@]}" >/dev/null 2>&1 || {
    apt-get update >/dev/null && apt-get install -y --no-install-recommends "${need_apt[@]}" >/dev/null; }
fi

py="${PYTHON:-python3.11}"
command -v "$py" >/dev/null || py=python3
if [ ! -x .venv/bin/python ]; then
  echo "[setup] creating .venv with $py"
  "$py" -m venv .venv
fi
stamp=".venv/.wheelsim-installed-$(sha256sum pyproject.toml | cut -c1-16)"
if [ ! -f "$stamp" ]; then
  echo "[setup] installing wheelsim and its dependencies into .venv (first run takes a few minutes)"
  # torch is pinned in pyproject.toml (torch==2.13.0): the CPU build, not the multi-GB CUDA one.
  if ! .venv/bin/python -m pip install -q -e ".[test,ray,gym]" >.venv/pip-install.log 2>&1; then
    grep -v 'is ignored: it is neither' .venv/pip-install.log | tail -40; echo "[setup] pip install failed (log: .venv/pip-install.log)"; exit 1
  fi
  rm -f .venv/.wheelsim-installed-*
  touch "$stamp"
fi
# Nothing may phone home: Rerun's analytics off (config file) and in the environment of every command.
if [ ! -f .venv/.rerun-analytics-off ]; then
  .venv/bin/rerun analytics disable >/dev/null 2>&1 || true
  touch .venv/.rerun-analytics-off
fi
