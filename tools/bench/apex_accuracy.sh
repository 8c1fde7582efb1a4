#!/usr/bin/env bash
# Accuracy of the Hough baseline's apex on synthetic scenes: for each seed it makes a scene with
# `zedi synth` (intact, or with DAMAGE), cleans it with `zedi clean`, runs `zedi hough --json`
# with the truth's base height (so that the height error is the apex's alone) and prints the
# apex's distance from the true apex (intact) and the intact-height error.
#
#   POINTS=2000000 SEEDS="1 2 3 4 5 6 7 8" DAMAGE=none bash tools/bench/apex_accuracy.sh [WORKDIR]
#   DAMAGE=spire:70% bash tools/bench/apex_accuracy.sh
#
# Inputs are kept in WORKDIR (default: a new temporary folder) and reused when present.
set -euo pipefail
cd "$(dirname "$0")/../.."
command -v python3 >/dev/null || { echo "apex_accuracy.sh: python3 is needed" >&2; exit 1; }
cargo build --release --quiet
ZEDI=$PWD/target/release/zedi
WORK=${1:-$(mktemp -d)}
POINTS=${POINTS:-2000000}
SEEDS=${SEEDS:-1 2 3 4 5 6 7 8}
DAMAGE=${DAMAGE:-none}
mkdir -p "$WORK"
printf '%-5s %9s %8s %8s %8s %11s %6s %7s\n' seed "apex(cm)" "dx(cm)" "dy(cm)" "dz(cm)" "height(%)" lines seconds
for seed in $SEEDS; do
  name=$WORK/p${POINTS}_${DAMAGE//[:%,]/}_s$seed
  if [[ ! -s $name.m.ply ]]; then
    args=(--quiet --force --seed "$seed" --points "$POINTS" --out "$name.ply")
    [[ $DAMAGE != none ]] && args+=(--damage "$DAMAGE")
    "$ZEDI" synth "${args[@]}" >/dev/null
    "$ZEDI" clean --quiet --force "$name.ply" --out "$name.m.ply" >/dev/null
    rm -f "$name.ply"
  fi
  base=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['base_center'][2])" "$name.truth.json")
  "$ZEDI" hough --quiet --json --base-z "$base" "$name.m.ply" >"$name.hough.json" || true
  python3 - "$seed" "$name.truth.json" "$name.hough.json" <<'PY'
import json, math, sys
seed, truth, got = sys.argv[1], json.load(open(sys.argv[2])), sys.argv[3]
try:
    j = json.load(open(got))
except ValueError:
    print(f"{seed:<5} zedi hough failed"); sys.exit()
c, h = truth["base_center"], truth["height_m"]
want = [c[0], c[1], c[2] + h]
if j["apex"] is None:
    print(f"{seed:<5} no apex: {'; '.join(j['notes'])}"); sys.exit()
d = [j["apex"][k] - want[k] for k in range(3)]
err = math.sqrt(sum(x * x for x in d))
dh = (j["intact_height_m"] - h) / h * 100
print(f"{seed:<5} {err*100:9.1f} {d[0]*100:+8.1f} {d[1]*100:+8.1f} {d[2]*100:+8.1f} {dh:+11.2f} "
      f"{len(j['apex_lines']):6d} {j['seconds']:7.1f}")
PY
done
