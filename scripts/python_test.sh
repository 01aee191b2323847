#!/usr/bin/env bash
# Tests of the Python package (python/): makes the virtual environment .venv-python with the
# pinned versions of python/requirements-test.txt, builds and installs the package with
# `pip install ./python` (maturin, release build of the extension), builds the rrs3 binary the
# tests compare against, and runs pytest on python/tests. Fails when a test fails and when no
# test ran (pytest exit status 5).
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=.venv-python
PYTHON=${PYTHON:-python3}
if [ ! -x "$VENV/bin/python" ]; then
    echo "== creating $VENV"
    "$PYTHON" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r python/requirements-test.txt
echo "== pip install ./python"
# The pinned maturin of the environment builds it (no isolated build environment to fetch).
PATH="$PWD/$VENV/bin:$PATH" "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check --no-build-isolation ./python
echo "== cargo build --release (the rrs3 binary the tests compare with)"
cargo build --release --quiet
echo "== pytest python/tests"
status=0
RRS3_BIN="$PWD/target/release/rrs3" RRS3_REQUIRE_ALL=1 MPLBACKEND=Agg "$VENV/bin/python" -m pytest -q python/tests "$@" || status=$?
if [ "$status" -eq 5 ]; then
    echo "python_test.sh: pytest collected no test" >&2
    exit 1
fi
exit "$status"
