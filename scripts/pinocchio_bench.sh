#!/usr/bin/env bash
# Pinocchio cross-check and benchmark of rrs3's closed-loop inverse dynamics.
#
# Installs the pinned `pin` wheel (Pinocchio's C++ headers and libpinocchio_default) in a
# virtual environment (target/pinocchio-venv), writes the model parameters and joint states of
# seeded states with rrs3's virtual-work torques (examples/pinocchio_states.rs), compiles
# bench/pinocchio/rrs3_pinocchio.cpp with g++ and checks that Pinocchio's torques (RNEA on the
# tree cut at the spherical joints, frame Jacobians of the cut points, a 12x12 solve) equal
# rrs3's to 1e-9 relative; it exits non-zero when they do not. g++ is installed with apt-get
# when it is missing (as root).
#
#   bash scripts/pinocchio_bench.sh --check      the check only (scripts/test.sh runs it)
#   bash scripts/pinocchio_bench.sh [ROUNDS]     the check, then ROUNDS (default 3) rounds of
#                                                `rrs3 bench --json` and the Pinocchio timing,
#                                                alternated, and the medians and their ratio
#
# The C++ side is compiled with PINOCCHIO_CXXFLAGS (default: -O3 -DNDEBUG, no -march=native, like
# rrs3's portable release build), twice for the timing: calling the algorithms instantiated
# in libpinocchio_default (what Pinocchio's CMake package sets up,
# PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION) and with them instantiated inline in the
# benchmark's own translation unit; the ratio is taken against the faster of the two.
set -euo pipefail
cd "$(dirname "$0")/.."
CHECK_ONLY=0
ROUNDS=3
case "${1:-}" in
    --check) CHECK_ONLY=1 ;;
    "") ;;
    *[!0-9]*) echo "usage: bash scripts/pinocchio_bench.sh [--check | ROUNDS]" >&2; exit 2 ;;
    *) ROUNDS=$1 ;;
esac
VENV=target/pinocchio-venv
OUT=target/pinocchio
PYTHON=${PYTHON:-python3}
CXX=${CXX:-g++}
CXXFLAGS=${PINOCCHIO_CXXFLAGS:--O3 -DNDEBUG}
if ! "$PYTHON" -c 'import sys, venv; sys.exit(sys.version_info < (3, 9))' 2>/dev/null; then
    echo "pinocchio_bench: needs Python >= 3.9 with venv; $PYTHON is $("$PYTHON" --version 2>&1 || echo missing); set PYTHON=/path/to/python3" >&2
    exit 2
fi
if ! command -v "$CXX" >/dev/null && [ "$CXX" = g++ ] && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "== installing g++ (apt-get)"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq g++ >/dev/null || echo "== apt-get install g++ failed"
fi
if ! command -v "$CXX" >/dev/null; then
    echo "pinocchio_bench: needs a C++17 compiler; $CXX not found (install g++ or set CXX)" >&2
    exit 2
fi
mkdir -p "$OUT"
if [ ! -x "$VENV/bin/python" ]; then
    echo "== creating $VENV"
    "$PYTHON" -m venv "$VENV"
fi
# pip is quick when the pinned versions are already there.
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r scripts/pinocchio_requirements.txt
PREFIX=$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/cmeel.prefix
if [ ! -f "$PREFIX/include/pinocchio/config.hpp" ] || [ ! -e "$PREFIX/lib/libpinocchio_default.so" ]; then
    echo "pinocchio_bench: Pinocchio's headers or library are missing under $PREFIX" >&2
    exit 1
fi

echo "== cargo build --release (rrs3 and examples/pinocchio_states)"
cargo build --release --quiet --bin rrs3 --example pinocchio_states
target/release/examples/pinocchio_states "$OUT/states.txt"

# Compiles bench/pinocchio/rrs3_pinocchio.cpp to $OUT/$1 with the extra flags $2 (skipped
# when the source, compiler, flags and Pinocchio are those of the last build).
build() {
    local exe=$OUT/$1 extra=$2
    local flags="-std=c++17 $CXXFLAGS $extra -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12"
    local stamp
    stamp=$( { cat bench/pinocchio/rrs3_pinocchio.cpp; "$CXX" --version; echo "$flags"; grep -h PINOCCHIO_VERSION "$PREFIX/include/pinocchio/config.hpp"; } | sha256sum | cut -d' ' -f1)
    if [ -x "$exe" ] && [ "$(cat "$exe.stamp" 2>/dev/null)" = "$stamp" ]; then
        return
    fi
    echo "== $CXX $flags ($1)"
    # shellcheck disable=SC2086
    "$CXX" $flags -I"$PREFIX/include" -I"$PREFIX/include/eigen3" bench/pinocchio/rrs3_pinocchio.cpp \
        -o "$exe.tmp" -L"$PREFIX/lib" -Wl,-rpath,"$PREFIX/lib" -lpinocchio_default
    mv "$exe.tmp" "$exe"
    echo "$stamp" > "$exe.stamp"
}
build rrs3_pinocchio -DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION

echo "== Pinocchio against rrs3 (torques of every state)"
"$OUT/rrs3_pinocchio" "$OUT/states.txt" --check
if [ "$CHECK_ONLY" = 1 ]; then
    exit 0
fi
build rrs3_pinocchio_inline ""

# Two timings per round, alternated: (1) `rrs3 bench --json` against the Pinocchio program
# with the same timer settings (median of 21 batches of ~20 ms); (2) the same two calls with
# many short batches (median of 2001 batches of ~50 us, `pinocchio_states --time`, the same
# timer and call as rrs3 bench), which fit inside a scheduler time slice and so hold up when
# the machine is loaded.
SHORT="2001 5e-5"
echo "== timing, $ROUNDS rounds; load average at start: $(cut -d' ' -f1-3 /proc/loadavg)"
: > "$OUT/rounds.jsonl"
for r in $(seq 1 "$ROUNDS"); do
    rrs3=$(target/release/rrs3 bench --json | "$VENV/bin/python" -c 'import json, sys; print(json.load(sys.stdin)["id_virtual_work_ns"])')
    lib=$("$OUT/rrs3_pinocchio" "$OUT/states.txt" | tail -n 1)
    inl=$("$OUT/rrs3_pinocchio_inline" "$OUT/states.txt" | tail -n 1)
    # shellcheck disable=SC2086
    set -- $SHORT
    rrs3_s=$(target/release/examples/pinocchio_states --time "$1" "$2")
    lib_s=$("$OUT/rrs3_pinocchio" "$OUT/states.txt" --batches "$1" --batch-seconds "$2" | tail -n 1)
    inl_s=$("$OUT/rrs3_pinocchio_inline" "$OUT/states.txt" --batches "$1" --batch-seconds "$2" | tail -n 1)
    echo "{\"round\": $r, \"rrs3_bench\": $rrs3, \"library\": $lib, \"inline\": $inl, \"rrs3_short\": $rrs3_s, \"library_short\": $lib_s, \"inline_short\": $inl_s, \"load\": \"$(cut -d' ' -f1-3 /proc/loadavg)\"}" >> "$OUT/rounds.jsonl"
    "$VENV/bin/python" bench/pinocchio/summary.py "$OUT/rounds.jsonl" --last
done
"$VENV/bin/python" bench/pinocchio/summary.py "$OUT/rounds.jsonl"
