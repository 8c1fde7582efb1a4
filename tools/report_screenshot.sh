#!/usr/bin/env bash
# Renders zedi's HTML pages headless with Debian's chromium (apt-get install chromium) to PNGs,
# and checks that report.html's 3-D view drew (the page's own pixel check, read from its DOM).
#
#   bash tools/report_screenshot.sh PAGE.html [PAGE.html …]   → PAGE.png beside each
#   bash tools/report_screenshot.sh --make DIR                → makes the demo and a 4-site
#        survey in DIR with zedi ($ZEDI, else target/release/zedi, else zedi on PATH), then
#        renders DIR/demo/report/report.html, DIR/survey/index.html and
#        DIR/survey/site-01/report.html
#   WIDTH=1280 HEIGHT=4000 bash tools/report_screenshot.sh …    (window size; defaults shown)
#
# Each page gets a fresh temporary chromium profile; background networking, component updates,
# sync and first-run dialogs are off, so the browser makes no request of its own, and WebGL
# runs in software (SwiftShader), so the 3-D view draws without a GPU. Exit 1 when a report's
# 3-D view is blank or failed.
set -euo pipefail
if [ $# -lt 1 ]; then
  echo "usage: report_screenshot.sh PAGE.html [PAGE.html …] | --make DIR" >&2
  exit 2
fi
browser=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$browser" ]; then
  echo "report_screenshot: chromium not found (apt-get install chromium)" >&2
  exit 1
fi
if [ "$1" = "--make" ]; then
  dir=${2:?--make DIR}
  here=$(cd "$(dirname "$0")/.." && pwd)
  zedi=${ZEDI:-$here/target/release/zedi}
  [ -x "$zedi" ] || zedi=$(command -v zedi)
  mkdir -p "$dir/survey"
  "$zedi" demo --quiet --force --out "$dir/demo" >/dev/null
  "$zedi" synth --quiet --force --sites 4 --points 400000 --seed 3 --out "$dir/survey/mosaic.las"
  # Exit 5 (a site unreliable) still writes every page.
  "$zedi" survey --quiet --force "$dir/survey/mosaic.sites.toml" "$dir/survey/mosaic.las" \
    --out "$dir/survey" || [ $? -eq 5 ]
  set -- "$dir/demo/report/report.html" "$dir/survey/index.html" "$dir/survey/site-01/report.html"
fi
width=${WIDTH:-1280}
height=${HEIGHT:-4000}
flags=(--headless --no-sandbox --disable-gpu --use-angle=swiftshader --enable-unsafe-swiftshader
  --disable-background-networking --disable-component-update --disable-sync --no-first-run
  --hide-scrollbars --virtual-time-budget=8000 --window-size="$width,$height")
status=0
for page in "$@"; do
  html=$(realpath "$page")
  out=${html%.html}.png
  profile=$(mktemp -d)
  "$browser" "${flags[@]}" --user-data-dir="$profile" --screenshot="$out" "file://$html" \
    >/dev/null 2>&1
  rm -rf "$profile"
  note=""
  if grep -q 'id=view3d-data' "$html"; then
    profile=$(mktemp -d)
    state=$("$browser" "${flags[@]}" --user-data-dir="$profile" --dump-dom "file://$html" \
      2>/dev/null | grep -o 'data-view3d="[a-z]*"' | head -1 || true)
    rm -rf "$profile"
    note=" (3-D view: ${state:-no answer})"
    [ "$state" = 'data-view3d="drawn"' ] || status=1
  fi
  echo "$out$note"
done
exit $status
