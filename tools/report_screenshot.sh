#!/usr/bin/env bash
# Renders zedi's HTML pages (report.html, index.html) headless with Debian's chromium
# (apt-get install chromium) and writes a PNG beside each, to check the pages and the 3-D view
# draw from file:// with no network.
#   bash tools/report_screenshot.sh PAGE.html [PAGE.html …]      → PAGE.png beside each
#   WIDTH=1280 HEIGHT=4000 bash tools/report_screenshot.sh …      (window size; defaults shown)
# The chromium profile is a fresh temporary folder per page; background networking, component
# updates, sync and the first-run dialogs are off, so the browser makes no request of its own.
set -euo pipefail
if [ $# -lt 1 ]; then
  echo "usage: report_screenshot.sh PAGE.html [PAGE.html …]" >&2
  exit 2
fi
browser=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$browser" ]; then
  echo "report_screenshot: chromium not found (apt-get install chromium)" >&2
  exit 1
fi
width=${WIDTH:-1280}
height=${HEIGHT:-4000}
for page in "$@"; do
  html=$(realpath "$page")
  out=${html%.html}.png
  profile=$(mktemp -d)
  # --use-angle=swiftshader: WebGL in software, so the 3-D view draws without a GPU.
  "$browser" --headless --no-sandbox --disable-gpu --use-angle=swiftshader \
    --enable-unsafe-swiftshader --disable-background-networking --disable-component-update \
    --disable-sync --no-first-run --user-data-dir="$profile" --hide-scrollbars \
    --virtual-time-budget=8000 --window-size="$width,$height" \
    --screenshot="$out" "file://$html" >/dev/null 2>&1
  rm -rf "$profile"
  echo "$out"
done
