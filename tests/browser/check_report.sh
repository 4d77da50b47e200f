#!/usr/bin/env bash
# Opens the design-check report of a built-in scenario in headless Chromium and checks that it
# loads without errors (the page's own self-check counts script errors, console.error calls and
# failed resources; Chromium's console log is scanned as well), that every picture decodes, that
# the verdict box and the machine table are there, and takes a screenshot; then prints it to PDF
# and checks the page count, that no word runs off the page (pdftotext -bbox) and that nothing
# of the page's self-check is visible.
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
# The exit status is the verdict (0 pass, 3 warnings, 4 failure); only 1 and 2 are errors.
status=0
cargo run --release --quiet -- check "$scenario" --out "$out" --compact || status=$?
if [ "$status" -ne 0 ] && [ "$status" -ne 3 ] && [ "$status" -ne 4 ]; then
  echo "check_report: vibrosync check failed (exit status $status)" >&2
  exit 1
fi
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
for id in verdicts machine; do
  if ! grep -q "id=\"$id\"" "$out/dom.html"; then
    echo "check_report: no element #$id (verdict box / machine table) in the page" >&2
    fail=1
  fi
done
rows=$(grep -o '<td class="grade">' "$out/dom.html" | wc -l)
if [ "$rows" -lt 5 ]; then
  echo "check_report: expected at least 5 verdict rows, found $rows" >&2
  fail=1
fi
"$browser" "${flags[@]}" --no-pdf-header-footer --print-to-pdf="$out/report.pdf" "file://$report" \
  >/dev/null 2>&1 || true
if [ ! -s "$out/report.pdf" ]; then
  echo "check_report: no PDF" >&2
  fail=1
else
  pages=$(pdfinfo "$out/report.pdf" | awk '/^Pages:/ {print $2}')
  if [ "${pages:-0}" -lt 2 ] || [ "${pages:-0}" -gt 30 ]; then
    echo "check_report: the PDF has ${pages:-0} pages (expected 2 to 30)" >&2
    fail=1
  fi
  pdftotext -bbox "$out/report.pdf" "$out/report-bbox.html"
  off=$(python3 - "$out/report-bbox.html" <<'PY'
import re, sys
s = open(sys.argv[1]).read()
bad = 0
for w, body in re.findall(r'<page width="([\d.]+)" height="[\d.]+">(.*?)</page>', s, re.S):
    for x0, x1 in re.findall(r'<word xMin="([\d.]+)" yMin="[\d.]+" xMax="([\d.]+)"', body):
        if float(x0) < 1 or float(x1) > float(w) - 1:
            bad += 1
print(bad)
PY
)
  if [ "$off" != "0" ]; then
    echo "check_report: $off words run off the PDF's pages" >&2
    fail=1
  fi
  pdftotext "$out/report.pdf" "$out/report.txt"
  if grep -q "script errors" "$out/report.txt"; then
    echo "check_report: the page's self-check text is visible in print" >&2
    fail=1
  fi
  if ! grep -q "Verdict:" "$out/report.txt"; then
    echo "check_report: no verdict box in the PDF" >&2
    fail=1
  fi
fi
if [ ! -s "$out/screenshot.png" ]; then
  echo "check_report: no screenshot" >&2
  fail=1
fi
[ $fail -eq 0 ] && echo "check_report: $scenario report OK ($images pictures, ${pages:-?} PDF pages, no text off the page, screenshot $out/screenshot.png)"
exit $fail
