#!/usr/bin/env bash
# `zedi run` on one large scene of a large monument, as PLY and as LAZ: how many times each run
# decoded its input and how many points it read back from its spill (from report.json's
# stages), wall and CPU time, peak RSS and the time per stage; then, for the LAZ, one full decode
# (`zedi --quiet info --json`) and issue 14's bound: LAZ run ≤ 1.5 × one decode + the PLY run,
# in wall and in CPU seconds (both printed: on a loaded machine the CPU is the steadier).
#
#   bash tools/bench/single_pass.sh
#
# Environment (all optional):
#   POINTS=25000000        points in the scene
#   SEED=1                 scene seed (layout, damage, sampling)
#   MEMORY=256M            zedi run --memory
#   FORMATS="ply laz"      which copies of the scene to run on
#   BASELINE=PATH          also run this zedi binary (e.g. a build of main) before each run of
#                          the current one, back to back, and print the ratios
#   ZEDI_BENCH_DIR=DIR     work directory [${TMPDIR:-/tmp}/zedi-single-pass]; the scene is kept
#   SKIP_BUILD=1           use target/release/zedi as it is
#
# The scene: `zedi synth --profile` of a wide four-terrace stupa (30 m square base, 37.5 m tall,
# written below), damage random: about 16 % of its points are monument candidates (≥ 4 M at
# 25 M points), the size of monument issue 14 asks to measure in ≤ 10 s on 2 cores.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
POINTS=${POINTS:-25000000}
SEED=${SEED:-1}
MEMORY=${MEMORY:-256M}
FORMATS=${FORMATS:-ply laz}
WORK=${ZEDI_BENCH_DIR:-${TMPDIR:-/tmp}/zedi-single-pass}
TARGET=${CARGO_TARGET_DIR:-$ROOT/target}
ZEDI=$TARGET/release/zedi

say() { printf '%s\n' "$*" >&2; }
die() { say "single_pass.sh: $*"; exit 1; }
command -v python3 >/dev/null || die "python3 is needed to read zedi's JSON"
[[ -x /usr/bin/time ]] && /usr/bin/time -v true >/dev/null 2>&1 || die "/usr/bin/time -v is needed"

if [[ ${SKIP_BUILD:-0} != 1 ]]; then
    say "== building (release)"
    (cd "$ROOT" && cargo build --release --bin zedi)
fi
[[ -x $ZEDI ]] || die "$ZEDI is missing: build with cargo build --release"
mkdir -p "$WORK"
cd "$WORK"

cat > wide.profile.toml <<'EOF'
name = "wide four-terrace stupa (bench)"

[[tier]]
shape = "square"
from_m = 0.0
to_m = 12.5
width_bottom_m = 30.0
width_top_m = 30.0

[[tier]]
shape = "square"
from_m = 12.5
to_m = 25.0
width_bottom_m = 29.0
width_top_m = 29.0

[[tier]]
shape = "square"
from_m = 25.0
to_m = 32.0
width_bottom_m = 28.0
width_top_m = 28.0

[[tier]]
shape = "octagon"
from_m = 32.0
to_m = 37.5
width_bottom_m = 26.0
width_top_m = 14.0
EOF

scene=scene-$POINTS-$SEED
if [[ ! -s $scene.ply || $(cat "$scene.ok" 2>/dev/null) != "$POINTS $SEED" ]]; then
    say "== synth $scene.ply"
    "$ZEDI" synth --quiet --force --out "$scene.ply" --profile wide.profile.toml \
        --points "$POINTS" --seed "$SEED" --damage random >/dev/null
    rm -f "$scene.laz"
    echo "$POINTS $SEED" > "$scene.ok"
fi
if [[ $FORMATS == *laz* && ! -s $scene.laz ]]; then
    say "== convert $scene.laz"
    "$ZEDI" convert --quiet --force "$scene.ply" "$scene.laz"
fi

# One run: prints a line; $1 label, $2 binary, $3 input.
run_one() {
    local label=$1 bin=$2 input=$3
    local out=$WORK/out-$label
    cat "$input" > /dev/null
    set +e
    /usr/bin/time -v "$bin" --quiet run "$input" --reference "$scene.profile.toml" \
        --memory "$MEMORY" --out "$out" --force --json > "$out.json" 2> "$out.time"
    local rc=$?
    set -e
    [[ $rc == 0 || $rc == 5 ]] || { cat "$out.time" >&2; die "$label: zedi run failed ($rc)"; }
    python3 - "$label" "$out.json" "$out.time" <<'PY'
import json, re, sys
label, report, timing = sys.argv[1:4]
j = json.load(open(report))
t = open(timing).read()
wall = t.split("Elapsed (wall clock) time (h:mm:ss or m:ss):")[1].split()[0]
parts = [float(p) for p in wall.split(":")]
secs = sum(p * 60 ** i for i, p in enumerate(reversed(parts)))
rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", t).group(1)) / 1024
cpu = sum(float(re.search(rf"{k} time \(seconds\): ([\d.]+)", t).group(1)) for k in ("User", "System"))
n = j["points"]["input"]
stages = j["stages"]
decoded = sum(s.get("points_decoded", 0) for s in stages)
spilled = sum(s.get("points_from_spill", 0) for s in stages)
# Builds without points_decoded: count the stages that read the input.
counted = "points_decoded" in stages[0]
print(f"{label:<14} points {n:>10}  candidates {j['points']['roi'] - j['points']['ground']:>9}"
      f"  decodes {decoded / n if counted else float('nan'):>4.1f}  from spill {spilled / n:>4.1f}"
      f"  wall {secs:7.2f} s  cpu {cpu:7.2f} s"
      f"  peak RSS {rss:6.1f} MiB  damage {j['damage_percent']!r}"
      f"  interval {j['damage_percent_interval']}")
print("    " + "  ".join(f"{s['name']} {s['seconds']:.2f}" for s in stages))
open(f"{report}.secs", "w").write(f"{secs} {cpu}\n")
PY
}

# One full decode of $2 by binary $1: `zedi --quiet info --json`; prints a line, keeps the times.
decode_one() {
    local bin=$1 input=$2 out=$WORK/decode-${2##*.}
    cat "$input" > /dev/null
    /usr/bin/time -v "$bin" --quiet info --json "$input" > "$out.json" 2> "$out.time"
    python3 - "$input" "$out.time" <<'PY'
import re, sys
name, timing = sys.argv[1:3]
t = open(timing).read()
wall = t.split("Elapsed (wall clock) time (h:mm:ss or m:ss):")[1].split()[0]
secs = sum(float(p) * 60 ** i for i, p in enumerate(reversed(wall.split(":"))))
cpu = sum(float(re.search(rf"{k} time \(seconds\): ([\d.]+)", t).group(1)) for k in ("User", "System"))
print(f"one decode     {name}  wall {secs:7.2f} s  cpu {cpu:7.2f} s")
open(f"{timing}.secs", "w").write(f"{secs} {cpu}\n")
PY
}

# Issue 14's bound from the times kept: LAZ run ≤ 1.5 × one LAZ decode + the PLY run.
bound() {
    python3 - "$WORK/out-current-laz.json.secs" "$WORK/decode-laz.time.secs" \
        "$WORK/out-current-ply.json.secs" <<'PY'
import sys
laz, dec, ply = ([float(v) for v in open(f).read().split()] for f in sys.argv[1:4])
for k, what in enumerate(("wall", "cpu")):
    b = 1.5 * dec[k] + ply[k]
    verdict = "met" if laz[k] <= b else "NOT met"
    print(f"bound ({what}): LAZ run {laz[k]:.2f} s vs 1.5 × {dec[k]:.2f} + {ply[k]:.2f} = {b:.2f} s: {verdict}")
PY
}

echo "machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg); zedi $(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null || echo '?')"
for f in $FORMATS; do
    if [[ -n ${BASELINE:-} ]]; then
        run_one "baseline-$f" "$BASELINE" "$scene.$f"
    fi
    run_one "current-$f" "$ZEDI" "$scene.$f"
done
if [[ $FORMATS == *laz* ]]; then
    decode_one "$ZEDI" "$scene.laz"
    [[ $FORMATS == *ply* ]] && bound
fi
