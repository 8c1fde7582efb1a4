#!/usr/bin/env bash
# Measures `zedi hough` (wall time, peak RSS) on a 1 M- and a 10 M-point monument, and, when it
# is built, runs the same clouds through the paper's reference implementation (cdalitz/
# hough-3d-lines) and compares the lines found.
#
#   bash tools/bench/hough.sh
#
# Environment (all optional):
#   ZEDI_BENCH_DIR=DIR   work directory [${TMPDIR:-/tmp}/zedi-bench-hough]; inputs are kept
#   HOUGH3D=PATH         the reference binary `hough3dlines` [$ZEDI_BENCH_DIR/h3d/hough3dlines];
#                        build it from its published source (see docs/performance.md, "Hough")
#   SCENE_POINTS=11500000  points of the synthetic scene whose cleaned monument is the 1 M cloud
#   SKIP_BUILD=1         use target/release/zedi as it is
#   SKIP_REFERENCE=1     do not run the reference
#
# The clouds: `zedi synth --points $SCENE_POINTS --seed 1` (the built-in 24 m pagoda, intact),
# cleaned with `zedi clean` to the monument (≈ 1 M points: m1.ply); m10.ply is m1 repeated ten
# times, each copy with fresh N(0, 2 cm) jitter per axis (seeded), so the same structure at ten
# times the density. Both are also written as comma-separated text (m1.xyz, m10.xyz), the
# reference's input format.
#
# Runs (each under /usr/bin/time -v, warm page cache):
#   zedi hough --json --quiet m1.ply                       (defaults)
#   zedi hough --json --quiet m10.ply                      (defaults: a 1 M uniform sample)
#   zedi hough --json --quiet --max-points 10000000 m10.ply  (all 10 M points)
#   hough3dlines -nlines 100 -minvotes 100 m1.xyz / m10.xyz  (zedi's default limits; the
#       reference's own defaults, all lines down to 2 points, run for hours on a million points)
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
WORK=${ZEDI_BENCH_DIR:-${TMPDIR:-/tmp}/zedi-bench-hough}
TARGET=${CARGO_TARGET_DIR:-$ROOT/target}
ZEDI=$TARGET/release/zedi
HOUGH3D=${HOUGH3D:-$WORK/h3d/hough3dlines}
SCENE_POINTS=${SCENE_POINTS:-11500000}

say() { printf '%s\n' "$*" >&2; }
die() { say "hough.sh: $*"; exit 1; }
command -v python3 >/dev/null || die "python3 (with numpy) is needed"
[[ -x /usr/bin/time ]] || die "/usr/bin/time (GNU time) is needed for peak RSS"

if [[ ${SKIP_BUILD:-0} != 1 ]]; then
    (cd "$ROOT" && cargo build --release --bin zedi)
fi
[[ -x $ZEDI ]] || die "$ZEDI is missing"
mkdir -p "$WORK"
cd "$WORK"

echo "machine : $(nproc) cores, $(grep -m1 '^model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//'), $(uname -sr)"
echo "zedi    : $(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null || echo unknown)"

# --- inputs ------------------------------------------------------------------------------------
if [[ ! -s m1.ply ]]; then
    say "== synth $SCENE_POINTS points, clean"
    "$ZEDI" synth --quiet --force --seed 1 --points "$SCENE_POINTS" --out scene.ply >/dev/null
    "$ZEDI" clean --quiet --force scene.ply --out m1.ply >/dev/null
    rm -f scene.ply m10.ply
fi
if [[ ! -s m10.ply || ! -s m1.xyz || ! -s m10.xyz ]]; then
    say "== m10.ply (m1 × 10, jittered) and the text copies"
    python3 "$ROOT/tools/bench/hough_clouds.py" m1.ply m10.ply
fi

# --- runs --------------------------------------------------------------------------------------
# run NAME CMD...: stdout to NAME.out, /usr/bin/time -v to NAME.time; prints wall s and peak MiB.
run() {
    local name=$1
    shift
    /usr/bin/time -v -o "$name.time" "$@" >"$name.out"
    python3 - "$name" <<'PY'
import re, sys
name = sys.argv[1]
t = open(name + ".time").read()
wall = t.split("Elapsed (wall clock) time (h:mm:ss or m:ss):")[1].split()[0].split(":")
secs = sum(float(x) * 60 ** i for i, x in enumerate(reversed(wall)))
rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", t).group(1)) / 1024
cpu = re.search(r"Percent of CPU this job got: (\d+)%", t).group(1)
print(f"{name:<16} wall {secs:8.2f} s   peak RSS {rss:8.1f} MiB   CPU {cpu}%")
PY
}

echo
echo "== zedi hough"
run zedi-1M "$ZEDI" hough --json --quiet m1.ply
run zedi-10M-sample "$ZEDI" hough --json --quiet m10.ply
run zedi-10M-all "$ZEDI" hough --json --quiet --max-points 10000000 m10.ply
python3 "$ROOT/tools/bench/hough_clouds.py" --summary zedi-1M.out zedi-10M-sample.out zedi-10M-all.out

if [[ ${SKIP_REFERENCE:-0} != 1 ]]; then
    if [[ -x $HOUGH3D ]]; then
        echo
        echo "== reference: $HOUGH3D -nlines 100 -minvotes 100"
        run ref-1M "$HOUGH3D" -nlines 100 -minvotes 100 m1.xyz
        run ref-10M "$HOUGH3D" -nlines 100 -minvotes 100 m10.xyz
        echo
        echo "== lines: zedi against the reference"
        python3 "$ROOT/tools/bench/hough_clouds.py" --compare zedi-1M.out ref-1M.out
        python3 "$ROOT/tools/bench/hough_clouds.py" --compare zedi-10M-all.out ref-10M.out
    else
        say "reference not run: $HOUGH3D is missing (HOUGH3D=path, or SKIP_REFERENCE=1)"
    fi
fi
