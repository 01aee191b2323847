#!/usr/bin/env bash
# MuJoCo cross-check of rrs3 (SPEC §5): builds the release binary, installs the pinned mujoco
# Python package in a virtual environment (.venv-mujoco in the repository root) and runs
# scripts/mujoco_check.py, which exits non-zero when a check fails and writes
# out/mujoco_check.json (recording the model checked). Arguments go to the script:
# `bash scripts/mujoco_check.sh --model my.toml` checks a model file.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=.venv-mujoco
PYTHON=${PYTHON:-python3}
if ! "$PYTHON" -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; then
    echo "mujoco_check: needs Python >= 3.11 with venv (the pinned wheels need it); $PYTHON is $("$PYTHON" --version 2>&1 || echo missing); set PYTHON=/path/to/python3.11" >&2
    exit 2
fi
if [ ! -x "$VENV/bin/python" ]; then
    echo "== creating $VENV"
    "$PYTHON" -m venv "$VENV"
fi
# pip is quick when the pinned versions are already there.
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r scripts/requirements.txt
echo "== cargo build --release"
cargo build --release --quiet
echo "== mujoco_check.py"
"$VENV/bin/python" scripts/mujoco_check.py "$@"
