#!/usr/bin/env bash
# The report and the 3-D viewer in real browsers: Chromium (DevTools protocol) and Firefox
# (WebDriver BiDi, built into Firefox; no geckodriver). Installs Debian's chromium and
# firefox-esr when they are missing (as root, with apt-get), writes the report and the viewer
# into out/browser, and runs tests/browser_check.py (Python standard library only) on them in
# each browser. Screenshots land in out/browser/shots/chromium and out/browser/shots/firefox.
# A browser is skipped, with a message, only where it cannot be installed; the check fails if
# either browser's check fails.
set -euo pipefail
cd "$(dirname "$0")/.."
CHROMIUM=${CHROMIUM:-}
FIREFOX=${FIREFOX:-}
if [ -z "$CHROMIUM" ]; then
    CHROMIUM=$(command -v chromium || command -v chromium-browser || true)
fi
if [ -z "$FIREFOX" ]; then
    FIREFOX=$(command -v firefox-esr || command -v firefox || true)
fi
missing=()
[ -z "$CHROMIUM" ] && missing+=(chromium)
[ -z "$FIREFOX" ] && missing+=(firefox-esr)
if [ ${#missing[@]} -gt 0 ] && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "== installing ${missing[*]} (apt-get)"
    apt-get update -qq
    for pkg in "${missing[@]}"; do
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$pkg" >/dev/null ||
            echo "== apt-get install $pkg failed"
    done
    [ -z "$CHROMIUM" ] && CHROMIUM=$(command -v chromium || true)
    [ -z "$FIREFOX" ] && FIREFOX=$(command -v firefox-esr || command -v firefox || true)
fi
if [ -z "$CHROMIUM" ] && [ -z "$FIREFOX" ]; then
    echo "== browser check SKIPPED: neither chromium nor firefox on PATH and they cannot be" \
        "installed here (needs root and apt-get; or set CHROMIUM=/path or FIREFOX=/path)"
    exit 0
fi
PYTHON=${PYTHON:-python3}
OUT=out/browser
echo "== cargo build --release"
cargo build --release --quiet
echo "== rrs3 paper and rrs3 view into $OUT"
./target/release/rrs3 paper --out "$OUT/paper" >/dev/null
./target/release/rrs3 view --out "$OUT/view.html" >/dev/null
status=0
if [ -n "$CHROMIUM" ]; then
    echo "== browser_check.py in Chromium ($("$CHROMIUM" --version 2>/dev/null | head -1))"
    "$PYTHON" tests/browser_check.py --chromium "$CHROMIUM" --report "$OUT/paper/report.html" \
        --viewer "$OUT/view.html" --shots "$OUT/shots/chromium" || status=1
else
    echo "== Chromium check SKIPPED: no chromium on PATH and it cannot be installed here"
fi
if [ -n "$FIREFOX" ]; then
    echo "== browser_check.py in Firefox ($("$FIREFOX" --version 2>/dev/null | head -1))"
    "$PYTHON" tests/browser_check.py --firefox "$FIREFOX" --report "$OUT/paper/report.html" \
        --viewer "$OUT/view.html" --shots "$OUT/shots/firefox" || status=1
else
    echo "== Firefox check SKIPPED: no firefox-esr on PATH and it cannot be installed here"
fi
exit $status
