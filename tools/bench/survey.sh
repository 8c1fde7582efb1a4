#!/usr/bin/env bash
# `zedi survey` over a synthetic mosaic of SITES monuments (the mosaic read once), against two
# ways of measuring the same sites one at a time over the same mosaic (the mosaic read SITES
# times): SITES × `zedi run --roi BOX` (BOX: the bounding box of the site's circle, ±RUN_ROI_HALF
# m), and SITES × `zedi survey` on a one-site catalog. Prints wall times, peak resident memory
# and every site's damage beside its truth.
#
# `zedi run --roi BOX` takes the box as the ROI as it is, with no automatic ROI inside it, so on
# these scenes its cleaning keeps trees or the building with the monument, or fits the ground on
# a terrace: its damage figures are shown but are not the survey's (docs/performance.md). The
# one-site surveys do exactly the survey's per-site work, so they isolate the cost of reading the
# mosaic once per site.
#
# Environment (all optional):
#   SITES=12               monuments in the mosaic
#   POINTS=1200000         points per monument's scene (1.2 M is the least the pipeline handles)
#   SEED=3                 synth seed (site k gets seed SEED × 1000 + k)
#   ZEDI_BENCH_DIR=DIR     work directory [${TMPDIR:-/tmp}/zedi-bench-survey]
#   RUN_ROI_HALF=40        half side of the single-site runs' --roi box, m (40: the circle's box)
#   SKIP_BUILD=1           use target/release/zedi as it is
#
# Needs python3 (3.11+, for tomllib) and GNU time (/usr/bin/time) for the peak RSS.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
SITES=${SITES:-12}
POINTS=${POINTS:-1200000}
SEED=${SEED:-3}
RUN_ROI_HALF=${RUN_ROI_HALF:-40}
WORK=${ZEDI_BENCH_DIR:-${TMPDIR:-/tmp}/zedi-bench-survey}
TARGET=${CARGO_TARGET_DIR:-$ROOT/target}
ZEDI=$TARGET/release/zedi

say() { printf '%s\n' "$*" >&2; }
die() { say "survey.sh: $*"; exit 1; }
command -v python3 >/dev/null || die "python3 is needed"
[[ -x /usr/bin/time ]] || die "GNU time (/usr/bin/time) is needed for the peak RSS"

if [[ ${SKIP_BUILD:-0} != 1 ]]; then
    say "== building (release)"
    (cd "$ROOT" && cargo build --release --bin zedi)
fi
[[ -x $ZEDI ]] || die "$ZEDI is missing: build with cargo build --release"

mkdir -p "$WORK"
cd "$WORK"
echo "machine   : $(nproc) cores, $(grep -m1 '^model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//'), $(uname -sr)"
echo "zedi      : $(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null || echo unknown)"

# Runs a command under GNU time; prints "seconds peak_rss_kib" on fd 3; returns its exit code.
timed() {
    local rc=0
    /usr/bin/time -f '%e %M' -o "$WORK/time.txt" "$@" || rc=$?
    # On failure GNU time writes "Command exited with non-zero status N" first.
    tail -n 1 "$WORK/time.txt" >&3
    return $rc
}

say "== synth: $SITES monuments × $POINTS points"
exec 3>"$WORK/synth.time"
timed "$ZEDI" --quiet synth --force --sites "$SITES" --points "$POINTS" --seed "$SEED" --out mosaic.ply
echo "mosaic    : $(stat -c %s mosaic.ply) bytes, $((SITES * POINTS)) points; synth $(cut -d' ' -f1 synth.time) s"

# Warm the page cache so both sides read from memory.
cat mosaic.ply >/dev/null

say "== zedi survey"
rm -rf survey
exec 3>"$WORK/survey.time"
rc=0
timed "$ZEDI" --quiet survey mosaic.sites.toml mosaic.ply --out survey || rc=$?
[[ $rc == 0 || $rc == 3 ]] || die "zedi survey failed with exit code $rc"

say "== $SITES × zedi run"
rm -rf runs runs.tsv
mkdir runs
python3 - "$WORK" "$RUN_ROI_HALF" <<'PY' > sites.tsv
import sys, tomllib
c = tomllib.load(open(sys.argv[1] + "/mosaic.sites.toml", "rb"))
r = float(sys.argv[2])
for s in c["site"]:
    x, y = s["center"]
    print(s["id"], s["reference"], f"{x - r},{x + r},{y - r},{y + r}", sep="\t")
PY
python3 - "$WORK" <<'PY'
# One catalog per site, for the one-site surveys.
import sys, re
w = sys.argv[1]
text = open(w + "/mosaic.sites.toml").read()
for block in re.split(r"^\[\[site\]\]$", text, flags=re.M)[1:]:
    sid = re.search(r'id = "([^"]+)"', block).group(1)
    open(f"{w}/one-{sid}.toml", "w").write("[[site]]" + block)
PY
while IFS=$'\t' read -r id ref roi; do
    exec 3>"$WORK/runs/$id.time"
    if ! timed "$ZEDI" --quiet run mosaic.ply --reference "$ref" --roi "$roi" --out "runs/$id" \
            --force >/dev/null; then
        say "zedi run failed on $id"
    fi
done < sites.tsv

say "== $SITES × one-site zedi survey"
rm -rf single
while IFS=$'\t' read -r id ref roi; do
    exec 3>"$WORK/runs/$id.single.time"
    timed "$ZEDI" --quiet survey "one-$id.toml" mosaic.ply --out "single/$id" \
        || say "one-site survey failed on $id"
done < sites.tsv
exec 3>&-

python3 - "$WORK" <<'PY'
import json, sys, os
w = sys.argv[1]
truth = {t["id"]: t for t in json.load(open(f"{w}/mosaic.truth.json"))["sites"]}
summary = {s["id"]: s for s in json.load(open(f"{w}/survey/summary.json"))["sites"]}
sv_s, sv_rss = map(float, open(f"{w}/survey.time").read().split())
print(f"\n{'site':8} {'truth %':>8} {'survey %':>9} {'run %':>7} {'run s':>6} {'run MiB':>8} {'1-site %':>8} {'1-site s':>8}")
tot_s, max_rss, worst = 0.0, 0.0, 0.0
one_s, one_rss = 0.0, 0.0
for sid, t in truth.items():
    s = summary[sid]
    rs, rrss = map(float, open(f"{w}/runs/{sid}.time").read().split())
    try:
        rd = json.load(open(f"{w}/runs/{sid}/report.json"))["damage_percent"]
    except OSError:
        rd = float("nan")
    tot_s += rs
    max_rss = max(max_rss, rrss)
    os_, orss = map(float, open(f"{w}/runs/{sid}.single.time").read().split())
    one_s += os_
    one_rss = max(one_rss, orss)
    od = json.load(open(f"{w}/single/{sid}/summary.json"))["sites"][0]["damage_percent"]
    od = float("nan") if od is None else od
    d = s["damage_percent"]
    if d is not None:
        worst = max(worst, abs(d - t["damage_percent"]))
    print(f"{sid:8} {t['damage_percent']:8.2f} {d if d is not None else float('nan'):9.2f} "
          f"{rd:7.2f} {rs:6.1f} {rrss / 1024:8.1f} {od:8.2f} {os_:8.1f}")
ok = sum(1 for s in summary.values() if s["status"] == "ok")
print(f"\nzedi survey      : {sv_s:7.1f} s wall, peak RSS {sv_rss / 1024:7.1f} MiB, {ok}/{len(truth)} sites ok, "
      f"largest |survey − truth| {worst:.2f} points")
print(f"{len(truth)} × zedi run     : {tot_s:7.1f} s wall in total, peak RSS {max_rss / 1024:7.1f} MiB (largest run)")
print(f"{len(truth)} × 1-site survey: {one_s:7.1f} s wall in total, peak RSS {one_rss / 1024:7.1f} MiB (largest)")
print(f"survey / runs    : {sv_s / tot_s:.2f}; survey / 1-site surveys: {sv_s / one_s:.2f}")
PY
