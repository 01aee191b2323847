#!/usr/bin/env bash
# The whole test suite: the Rust tests (unit, integration, CLI end to end, doc tests) in release
# mode, the MuJoCo cross-check (which makes its own Python virtual environment), the report
# and 3-D viewer in headless Chromium and Firefox (installed with apt-get when missing), and the Python
# package's tests (pip install ./python and pytest in another virtual environment).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --release
bash scripts/mujoco_check.sh
bash scripts/pinocchio_bench.sh --check
bash scripts/browser_check.sh
bash scripts/python_test.sh
