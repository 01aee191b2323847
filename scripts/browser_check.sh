#!/usr/bin/env bash
# The report and the 3-D viewer in a real browser: installs Debian's chromium when it is
# missing (as root, with apt-get), writes the report and the viewer into out/browser, and runs
# tests/browser_check.py (Python standard library only) on them. Screenshots land in
# out/browser/shots. Skipped, with a message, only where no browser can be installed.
set -euo pipefail
cd "$(dirname "$0")/.."
CHROMIUM=${CHROMIUM:-}
if [ -z "$CHROMIUM" ]; then
    CHROMIUM=$(command -v chromium || command -v chromium-browser || true)
fi
if [ -z "$CHROMIUM" ]; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        echo "== installing chromium (apt-get)"
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
        CHROMIUM=$(command -v chromium || true)
    fi
fi
if [ -z "$CHROMIUM" ]; then
    echo "== browser check SKIPPED: no chromium on PATH and it cannot be installed here" \
        "(needs root and apt-get; or set CHROMIUM=/path/to/chromium)"
    exit 0
fi
PYTHON=${PYTHON:-python3}
OUT=out/browser
echo "== cargo build --release"
cargo build --release --quiet
echo "== rrs3 paper and rrs3 view into $OUT"
./target/release/rrs3 paper --out "$OUT/paper" >/dev/null
./target/release/rrs3 view --out "$OUT/view.html" >/dev/null
echo "== browser_check.py ($("$CHROMIUM" --version 2>/dev/null | head -1))"
"$PYTHON" tests/browser_check.py --chromium "$CHROMIUM" --report "$OUT/paper/report.html" \
    --viewer "$OUT/view.html" --shots "$OUT/shots"
