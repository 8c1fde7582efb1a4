#!/usr/bin/env bash
# Accuracy of `zedi run` on synthetic scenes with known damage: for each (seed, damage) it makes a
# scene with `zedi synth`, runs the pipeline against the scene's own profile and prints the
# estimate, the truth, the error and whether the truth lies in the interval.
#
#   POINTS=3000000 bash tools/bench/damage_accuracy.sh [WORKDIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release --quiet
ZEDI=$PWD/target/release/zedi
WORK=${1:-$(mktemp -d)}
POINTS=${POINTS:-3000000}
mkdir -p "$WORK"
CASES=(
  "1 none"
  "2 none"
  "3 spire:45%"
  "4 corner:1:2,corner:2:1.8:3,wedge:5:90"
  "5 spire:30%"
  "6 spire:28%,corner:1:2"
  "7 spire:20%"
  "8 spire:19%,corner:1:2:2"
  "9 wedge:5:180,spire:60%"
  "10 spire:40%,corner:2:1.5"
)
printf '%-4s %-30s %9s %9s %7s %18s %s\n' seed damage truth estimate error interval inside
for c in "${CASES[@]}"; do
  read -r seed dmg <<<"$c"
  scene=$WORK/s$seed.ply
  args=()
  [ "$dmg" != none ] && args=(--damage "$dmg")
  "$ZEDI" --quiet synth --out "$scene" --points "$POINTS" --seed "$seed" "${args[@]}" --force >/dev/null
  "$ZEDI" --quiet run "$scene" --reference "$WORK/s$seed.profile.toml" --out "$WORK/r$seed" --force --json >"$WORK/r$seed.json"
  python3 - "$WORK/s$seed.truth.json" "$WORK/r$seed.json" "$seed" "$dmg" <<'PY'
import json, sys
t = json.load(open(sys.argv[1])); r = json.load(open(sys.argv[2]))
lo, hi = r["damage_percent_interval"]; d = r["damage_percent"]; truth = t["damage_percent"]
print(f"{sys.argv[3]:<4} {sys.argv[4]:<30} {truth:9.3f} {d:9.3f} {d - truth:+7.3f} [{lo:7.3f}, {hi:7.3f}] {lo <= truth <= hi}")
PY
done
