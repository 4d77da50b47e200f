#!/usr/bin/env bash
# Opens the design-check report of a built-in scenario in headless Chromium and checks that it
# loads without errors (the page's own self-check counts script errors, console.error calls and
# failed resources; Chromium's console log is scanned as well), that every picture decodes, and
# takes a screenshot.
# Usage: tests/browser/check_report.sh [SCENARIO] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
scenario=${1:-paper-fig9}
out=${2:-target/browser-check/$scenario}
browser=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$browser" ]; then
  echo "check_report: chromium not found (install Debian's chromium)" >&2
  exit 1
fi
rm -rf "$out"
cargo run --release --quiet -- check "$scenario" --out "$out" --compact
report="$(cd "$out" && pwd)/report.html"
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
flags=(--headless --no-sandbox --disable-gpu --disable-quic --no-first-run
  --disable-background-networking --disable-component-update --disable-sync
  --user-data-dir="$profile" --virtual-time-budget=10000)
"$browser" "${flags[@]}" --enable-logging=stderr --v=0 --dump-dom "file://$report" \
  >"$out/dom.html" 2>"$out/console.log" || true
"$browser" "${flags[@]}" --window-size=1200,2400 --screenshot="$out/screenshot.png" "file://$report" \
  >/dev/null 2>&1 || true
fail=0
if ! grep -q 'id="selfcheck"[^>]*data-broken="0"' "$out/dom.html"; then
  echo "check_report: pictures missing or page script did not run:" >&2
  grep -o '<p id="selfcheck"[^>]*>[^<]*' "$out/dom.html" >&2 || echo "(no self-check element)" >&2
  fail=1
fi
if ! grep -q 'id="selfcheck"[^>]*data-errors="0"' "$out/dom.html"; then
  echo "check_report: the page recorded script or resource errors:" >&2
  grep -o '<p id="selfcheck"[^>]*>[^<]*' "$out/dom.html" >&2 || true
  fail=1
fi
images=$(grep -o 'data-images="[0-9]*"' "$out/dom.html" | grep -o '[0-9]*' || echo 0)
if [ "${images:-0}" -lt 3 ]; then
  echo "check_report: expected at least 3 pictures, found ${images:-0}" >&2
  fail=1
fi
if grep -E 'CONSOLE\([0-9]+\).*(Error|error)|Uncaught' "$out/console.log" >&2; then
  echo "check_report: console errors (above)" >&2
  fail=1
fi
if [ ! -s "$out/screenshot.png" ]; then
  echo "check_report: no screenshot" >&2
  fail=1
fi
[ $fail -eq 0 ] && echo "check_report: $scenario report OK ($images pictures, screenshot $out/screenshot.png)"
exit $fail
