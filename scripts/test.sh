#!/usr/bin/env bash
# The whole test suite: the Rust tests (unit, integration, CLI end to end, doc tests) in release
# mode, then the MuJoCo cross-check (which makes its own Python virtual environment).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --release
bash scripts/mujoco_check.sh
