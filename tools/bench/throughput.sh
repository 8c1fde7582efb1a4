#!/usr/bin/env bash
# Measures `zedi info` read throughput and peak resident memory on large PLY, LAS and LAZ files.
#
#   bash tools/bench/throughput.sh
#
# Environment (all optional):
#   POINTS=25000000        points in the generated cloud
#   SEED=1                 make-cloud seed
#   RUNS=3                 runs per measurement; the best time is reported
#   ZEDI_BENCH_DIR=DIR     work directory [${TMPDIR:-/tmp}/zedi-bench]; its files are kept
#   VARIANTS=1             also measure --chunk-points $CHUNKS, --threads 1 and --threads 4
#                          (0: only the defaults)
#   CHUNKS="262144 524288" chunk sizes for the variants
#   SKIP_BUILD=1           use the binaries already in target/release
#
# The work directory keeps big.ply, big.las and big.laz between runs: big.ply is regenerated only
# when its size or vertex count is wrong, the LAS/LAZ only when missing, older than big.ply, or
# declaring another point count. Results are also written to results.tsv there.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
POINTS=${POINTS:-25000000}
SEED=${SEED:-1}
RUNS=${RUNS:-3}
VARIANTS=${VARIANTS:-1}
CHUNKS=${CHUNKS:-262144 524288}
WORK=${ZEDI_BENCH_DIR:-${TMPDIR:-/tmp}/zedi-bench}
TARGET=${CARGO_TARGET_DIR:-$ROOT/target}
ZEDI=$TARGET/release/zedi
MAKE_CLOUD=$TARGET/release/examples/make-cloud

say() { printf '%s\n' "$*" >&2; }
die() { say "throughput.sh: $*"; exit 1; }

command -v python3 >/dev/null || die "python3 is needed to read zedi's JSON"
TIME_BIN=
if [[ -x /usr/bin/time ]] && /usr/bin/time -v true >/dev/null 2>&1; then
    TIME_BIN=/usr/bin/time
fi

# --- build -------------------------------------------------------------------------------------
if [[ ${SKIP_BUILD:-0} != 1 ]]; then
    say "== building (release)"
    (cd "$ROOT" && cargo build --release --examples && cargo build --release --bin zedi)
fi
[[ -x $ZEDI ]] || die "$ZEDI is missing: build with cargo build --release"
[[ -x $MAKE_CLOUD ]] || die "$MAKE_CLOUD is missing: build with cargo build --release --examples"

# --- machine -----------------------------------------------------------------------------------
commit=unknown
if git -C "$ROOT" rev-parse --git-dir >/dev/null 2>&1; then
    commit=$(git -C "$ROOT" rev-parse --short HEAD)
    if [[ -n $(git -C "$ROOT" status --porcelain --untracked-files=no -- src Cargo.toml Cargo.lock) ]]; then
        commit="$commit (+ uncommitted changes in src/ or Cargo.*)"
    fi
fi
cpu=$(grep -m1 '^model name' /proc/cpuinfo 2>/dev/null | cut -d: -f2- | sed 's/^ *//' || true)
mem=$(awk '/^MemTotal/ {printf "%.1f GiB", $2 / 1048576}' /proc/meminfo 2>/dev/null || true)
echo "machine   : $(nproc) cores, ${cpu:-unknown CPU}, ${mem:-? GiB} RAM, $(uname -sr)"
echo "toolchain : $(rustc --version 2>/dev/null || echo unknown)"
echo "zedi      : $("$ZEDI" --version) at commit $commit"
echo "load avg  : $(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo unknown) (before the runs)"
echo "work dir  : $WORK"

mkdir -p "$WORK"
PLY=$WORK/big.ply
LAS=$WORK/big.las
LAZ=$WORK/big.laz

# --- inputs ------------------------------------------------------------------------------------
# True when $1 is a make-cloud PLY of exactly $POINTS vertices (header + 15 bytes per vertex).
ply_ok() {
    [[ -f $1 ]] || return 1
    python3 - "$1" "$POINTS" <<'EOF'
import os, sys
path, n = sys.argv[1], int(sys.argv[2])
with open(path, "rb") as f:
    head = f.read(4096)
end = head.find(b"end_header\n")
ok = end >= 0 and b"\nelement vertex %d\n" % n in head[:end]
sys.exit(0 if ok and os.path.getsize(path) == end + len(b"end_header\n") + 15 * n else 1)
EOF
}

# True when $1 is a LAS/LAZ newer than the PLY whose header declares $POINTS points.
las_ok() {
    [[ -f $1 && $1 -nt $PLY ]] || return 1
    python3 - "$1" "$POINTS" <<'EOF'
import struct, sys
path, n = sys.argv[1], int(sys.argv[2])
with open(path, "rb") as f:
    h = f.read(375)
if h[:4] != b"LASF":
    sys.exit(1)
legacy = struct.unpack_from("<I", h, 107)[0]
minor = h[25]
count = struct.unpack_from("<Q", h, 247)[0] if minor >= 4 and len(h) >= 255 and legacy == 0 else legacy
sys.exit(0 if count == n else 1)
EOF
}

elapsed() { python3 -c 'import sys; print(f"{float(sys.argv[2]) - float(sys.argv[1]):.1f}")' "$@"; }
now() { date +%s.%N; }

if ply_ok "$PLY"; then
    echo "input     : $PLY present ($POINTS points), kept"
else
    t0=$(now)
    "$MAKE_CLOUD" "$PLY" "$POINTS" "$SEED"
    echo "input     : generated $PLY ($POINTS points) in $(elapsed "$t0" "$(now)") s"
fi
for out in "$LAS" "$LAZ"; do
    if las_ok "$out"; then
        echo "input     : $out present, kept"
    else
        t0=$(now)
        "$ZEDI" convert --quiet --force "$PLY" "$out"
        echo "input     : converted $out in $(elapsed "$t0" "$(now)") s"
    fi
done
for f in "$PLY" "$LAS" "$LAZ"; do
    echo "size      : $(basename "$f") $(du -m "$f" | cut -f1) MiB"
done

# --- measurements ------------------------------------------------------------------------------
RESULTS=$WORK/results.tsv
printf 'format\tflags\tpoints\tbest_s\tmedian_s\tmpts_per_s\tpeak_rss_mib\ttime_maxrss_mib\n' >"$RESULTS"
tmp=$(mktemp -d "${TMPDIR:-/tmp}/zedi-bench-run.XXXXXX")
trap 'rm -rf "$tmp"' EXIT

# measure LABEL FILE [GLOBAL FLAGS...]: RUNS runs of `zedi FLAGS info --json --quiet FILE` on a
# warm page cache. Reports the best time and the highest peak RSS seen over the runs.
measure() {
    local label=$1 file=$2
    shift 2
    cat "$file" >/dev/null
    local i
    for ((i = 1; i <= RUNS; i++)); do
        if [[ -n $TIME_BIN ]]; then
            "$TIME_BIN" -v -o "$tmp/time.$i" "$ZEDI" "$@" info --json --quiet "$file" >"$tmp/run.$i.json"
        else
            "$ZEDI" "$@" info --json --quiet "$file" >"$tmp/run.$i.json"
            : >"$tmp/time.$i"
        fi
    done
    python3 - "$label" "${*:-default}" "$RUNS" "$tmp" "$POINTS" >>"$RESULTS" <<'EOF'
import json, re, sys
label, flags, runs, tmp, want = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4], int(sys.argv[5])
docs = [json.load(open(f"{tmp}/run.{i}.json")) for i in range(1, runs + 1)]
best = min(docs, key=lambda d: d["seconds"])
median = sorted(d["seconds"] for d in docs)[len(docs) // 2]
if any(d["points"] != want for d in docs):
    print(f"throughput.sh: warning: {label} read {docs[0]['points']} points, not {want}", file=sys.stderr)
rss = max(d["peak_rss_bytes"] or 0 for d in docs) / 2**20
tmax = []
for i in range(1, runs + 1):
    m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", open(f"{tmp}/time.{i}").read())
    if m:
        tmax.append(int(m.group(1)) / 1024)
tcol = f"{max(tmax):.1f}" if tmax else "-"
print(f"{label}\t{flags}\t{best['points']}\t{best['seconds']:.3f}\t{median:.3f}\t{best['points_per_second'] / 1e6:.1f}\t{rss:.1f}\t{tcol}")
EOF
    tail -n 1 "$RESULTS" | cut -f1,2,4,6,7 | tr '\t' ' ' | sed 's/^/measured  : /' >&2
}

measure ply "$PLY"
measure las "$LAS"
measure laz "$LAZ"
if [[ $VARIANTS == 1 ]]; then
    for c in $CHUNKS; do
        measure ply "$PLY" --chunk-points "$c"
        measure las "$LAS" --chunk-points "$c"
        measure laz "$LAZ" --chunk-points "$c"
    done
    measure ply "$PLY" --threads 1
    measure las "$LAS" --threads 1
    measure laz "$LAZ" --threads 1
    # More threads than this machine may have: shows how the memory bound grows with threads.
    measure ply "$PLY" --threads 4
    measure las "$LAS" --threads 4
fi

echo
echo "zedi info, $RUNS runs each on a warm page cache: M points/s from the best run, peak RSS the"
echo "highest of the runs (from zedi's JSON, and from /usr/bin/time -v when present)"
python3 - "$RESULTS" <<'EOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1]), delimiter="\t"))
head = ["format", "flags", "points", "best s", "median s", "M points/s", "peak RSS MiB", "time -v MiB"]
keys = ["format", "flags", "points", "best_s", "median_s", "mpts_per_s", "peak_rss_mib", "time_maxrss_mib"]
table = [head] + [[r[k] for k in keys] for r in rows]
w = [max(len(row[i]) for row in table) for i in range(len(head))]
for j, row in enumerate(table):
    print("  ".join(c.ljust(w[i]) if i < 2 else c.rjust(w[i]) for i, c in enumerate(row)))
    if j == 0:
        print("  ".join("-" * x for x in w))
EOF
echo
echo "results   : $RESULTS"
