#!/usr/bin/env bash
# Runs the main job at its quick scale and renders DIR/report.html in headless Chromium: passes when the
# page reports every image decoded (the report's own load check), fails on any missing or broken image.
set -euo pipefail
r2s2=$1
browser=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$browser" ]; then
  echo "SKIP: chromium not installed (scripts/install-deps.sh installs it)"
  exit 77
fi
out=$(mktemp -d); profile=$(mktemp -d)
trap 'rm -rf "$out" "$profile"' EXIT
"$r2s2" demo --quick --out "$out/main" > "$out/demo.log" 2>&1 || { cat "$out/demo.log"; exit 1; }
expected=$(grep -o '<img ' "$out/main/report.html" | wc -l)
dom=$(timeout 120 "$browser" --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
  --disable-background-networking --disable-component-update --disable-sync --user-data-dir="$profile" \
  --virtual-time-budget=10000 --dump-dom "file://$out/main/report.html" 2>/dev/null)
line=$(printf '%s\n' "$dom" | grep -o '<p id="image-check"[^<]*</p>' || true)
echo "report: $expected <img> tags; browser says: $line"
[ "$expected" -ge 3 ] || { echo "FAIL: report has only $expected images"; exit 1; }
printf '%s' "$line" | grep -q "data-state=\"ok\" data-images=\"$expected\"" || { echo "FAIL: not every image loaded"; exit 1; }
