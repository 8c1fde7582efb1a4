#!/usr/bin/env bash
# Renders a report.html headless with Debian's chromium (apt-get install chromium) and writes a
# PNG screenshot beside it, to check the charts render without a network.
#   bash tools/report_screenshot.sh zedi-demo/report/report.html [OUT.png]
set -euo pipefail
html=$(realpath "$1")
out=${2:-${html%.html}.png}
browser=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$browser" ]; then
  echo "report_screenshot: chromium not found (apt-get install chromium)" >&2
  exit 1
fi
"$browser" --headless --no-sandbox --disable-gpu --window-size=1100,2600 \
  --screenshot="$out" "file://$html" 2>/dev/null
echo "$out"
