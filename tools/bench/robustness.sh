#!/usr/bin/env bash
# Robustness sweep of `zedi run` (issue 12, part 5): scenes zedi was not tuned on, with exact truth
# from `zedi synth`, over monument families × densities × damage (intact / random) × scan holes
# (off / `--holes 30:1.2 --occlude 1.5`) × seeds. For each scene it synthesises the cloud into a
# temporary folder, runs `zedi -q run` against the scene's own profile, records truth, estimate,
# interval, error, whether the truth is inside the interval, exit code, status and reason codes
# (`-` when report.json has no such field), the run's wall seconds, and deletes the cloud. One markdown row per
# scene is printed as it goes, the same row goes to the TSV file OUT, and a summary ends the run.
# A failed synth or run is recorded (status `failed`) and the sweep goes on.
#
# It builds nothing: point ZEDI at a binary (default target/release/zedi of this checkout).
#
#   FAMILIES="pagoda stupa temple bulbous"   monument families
#   POINTS="150000 600000 2500000 10000000"  cloud sizes
#   SEEDS="1 2"                              seeds
#   DAMAGE="intact random"                   intact and/or --damage random
#   HOLES="off on"                           on = --holes 30:1.2 --occlude 1.5
#   OUT=/tmp/sweep/robustness.tsv            TSV of all rows (overwritten)
#   WORK=/tmp/sweep                          where the temporary scene folders go (local disk)
#   TIMEOUT=3600                             seconds a synth or a run may take before it counts as failed
#   KEEP=1                                   keep each scene's truth.json and report.json under WORK/kept
#
#   ZEDI=target/release/zedi POINTS="150000 600000" bash tools/bench/robustness.sh
#   bash tools/bench/robustness.sh --summary A.tsv [B.tsv …]   # only the summary of existing TSVs, together
set -uo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
ZEDI=${ZEDI:-$ROOT/target/release/zedi}
FAMILIES=${FAMILIES:-pagoda stupa temple bulbous}
POINTS=${POINTS:-150000 600000 2500000 10000000}
SEEDS=${SEEDS:-1 2}
DAMAGE=${DAMAGE:-intact random}
HOLES=${HOLES:-off on}
WORK=${WORK:-/tmp/sweep}
OUT=${OUT:-$WORK/robustness.tsv}
TIMEOUT=${TIMEOUT:-3600}
KEEP=${KEEP:-0}
HOLE_ARGS=(--holes 30:1.2 --occlude 1.5)

command -v python3 >/dev/null || { echo "robustness.sh: python3 is needed" >&2; exit 2; }

COLS="family points seed damage holes truth estimate lo hi error inside exit status reasons secs detail"

summary() { # the summary of TSVs written by this script, together, as markdown
  python3 - "$@" <<'PY'
import csv, statistics, sys
rows = [r for p in sys.argv[1:] for r in csv.DictReader(open(p), delimiter="\t")]
def num(s):
    try: return float(s)
    except ValueError: return None
def is_ok(r):  # a verdict when the report gives one; without it, exit 0 with a figure counts as ok
    return r["status"] == "ok" or (r["status"] == "-" and r["exit"] == "0" and num(r["error"]) is not None)
def name(r):
    return f'{r["family"]} {r["points"]} s{r["seed"]} {r["damage"]} holes {r["holes"]}'
n = len(rows)
ok = [r for r in rows if is_ok(r)]
errs = sorted(abs(num(r["error"])) for r in ok)
inside = [r for r in rows if r["inside"] in ("yes", "no")]
nin = sum(r["inside"] == "yes" for r in inside)
statuses = {}
for r in rows:
    statuses[r["status"]] = statuses.get(r["status"], 0) + 1
print("\n## Summary\n")
print(f"- scenes: {n}")
print(f"- statuses: " + ", ".join(f"{k}: {v}" for k, v in sorted(statuses.items()))
      + ("  (`-` = report.json has no `status`; counted as ok when the exit code is 0)" if "-" in statuses else ""))
if errs:
    print(f"- ok results: {len(ok)}; |error| max {errs[-1]:.3f}, median {statistics.median(errs):.3f} points")
else:
    print("- ok results: 0")
if n:
    print(f"- truth inside the interval: {nin}/{n} = {100 * nin / n:.1f} % of all runs"
          + (f" ({len(inside)} with an interval)" if len(inside) != n else ""))
off1 = [r for r in ok if abs(num(r["error"])) > 1.0]
off03 = [r for r in ok if r["damage"].startswith("intact") and abs(num(r["error"])) > 0.3]
print(f"- ok results more than 1 point off: {len(off1)}")
for r in sorted(off1, key=lambda r: -abs(num(r["error"]))):
    print(f"  - {name(r)}: truth {num(r['truth']):.2f}, estimate {num(r['estimate']):.2f}, error {num(r['error']):+.2f}")
print(f"- intact ok results more than 0.3 off: {len(off03)}")
for r in sorted(off03, key=lambda r: -abs(num(r["error"]))):
    print(f"  - {name(r)}: estimate {num(r['estimate']):.2f}, error {num(r['error']):+.2f}")
bad = [r for r in rows if r["status"] not in ("ok", "-")]
if bad:
    print("- not ok:")
    for r in bad:
        print(f"  - {name(r)}: {r['status']} ({r['reasons']}) exit {r['exit']}" + (f"; {r['detail']}" if r["detail"] != "-" else ""))
PY
}

if [ "${1:-}" = --summary ]; then shift; summary "${@:?a TSV file}"; exit; fi
[ -x "$ZEDI" ] || { echo "robustness.sh: no zedi binary at $ZEDI (build it, or set ZEDI)" >&2; exit 2; }

mkdir -p "$WORK" "$(dirname "$OUT")"
tr ' ' '\t' <<<"$COLS" >"$OUT"
echo "zedi: $ZEDI ($("$ZEDI" --version 2>/dev/null))"
echo "grid: families [$FAMILIES] × points [$POINTS] × seeds [$SEEDS] × damage [$DAMAGE] × holes [$HOLES]"
echo
echo "| family | points | seed | damage | holes | truth % | estimate % | interval | error | inside | exit | status | reasons | s |"
echo "|---|---:|---:|---|---|---:|---:|---|---:|---|---:|---|---|---:|"

for points in $POINTS; do
  for family in $FAMILIES; do
    for seed in $SEEDS; do
      for damage in $DAMAGE; do
        for holes in $HOLES; do
          tmp=$(mktemp -d "$WORK/scene.XXXXXX")
          args=(--family "$family" --points "$points" --seed "$seed")
          [ "$damage" = random ] && args+=(--damage random)
          [ "$holes" = on ] && args+=("${HOLE_ARGS[@]}")
          synth_rc=0 run_rc=-
          timeout "$TIMEOUT" "$ZEDI" -q synth --out "$tmp/s.ply" "${args[@]}" --force \
            >/dev/null 2>"$tmp/synth.err" || synth_rc=$?
          secs=-
          if [ "$synth_rc" = 0 ]; then
            t0=$(date +%s.%N)
            run_rc=0
            timeout "$TIMEOUT" "$ZEDI" -q run "$tmp/s.ply" --reference "$tmp/s.profile.toml" \
              --out "$tmp/r" --force >/dev/null 2>"$tmp/run.err" || run_rc=$?
            t1=$(date +%s.%N)
            secs=$(python3 -c "print(f'{$t1 - $t0:.1f}')")
          fi
          rm -f "$tmp/s.ply"
          row=$(python3 - "$tmp" "$family" "$points" "$seed" "$damage" "$holes" "$synth_rc" "$run_rc" "$secs" <<'PY'
import json, os, sys
tmp, family, points, seed, damage, holes, synth_rc, run_rc, secs = sys.argv[1:]
def load(p):
    try: return json.load(open(os.path.join(tmp, p)))
    except Exception: return None
def first_line(p):  # the error line of a stderr file
    try:
        lines = [l.strip() for l in open(os.path.join(tmp, p)) if l.strip()]
        errs = [l for l in lines if "error" in l.lower()]
        return (errs or lines or [""])[0][:160].replace("\t", " ")
    except Exception: return ""
t = load("s.truth.json"); r = load("r/report.json")
truth = t["damage_percent"] if t else None
spec = damage
if t and damage == "random":  # what the seed drew
    kinds = [d.get("kind", "?") for d in t.get("damage", [])]
    spec = "random:" + ("+".join(kinds) if kinds else "intact")
est = lo = hi = err = None; inside = "-"
status = "-"; reasons = "-"; detail = "-"
if r:
    est = r.get("damage_percent")
    iv = r.get("damage_percent_interval") or [None, None]
    lo, hi = iv[0], iv[1]
    if "status" in r: status = str(r["status"])
    if "reasons" in r:
        reasons = ",".join(str(x.get("code", x)) if isinstance(x, dict) else str(x) for x in r["reasons"]) or "none"
if est is not None and truth is not None:
    err = est - truth
    if lo is not None and hi is not None:
        inside = "yes" if lo <= truth <= hi else "no"
ok_run = synth_rc == "0" and run_rc in ("0", "5") and r is not None and est is not None
if not ok_run:
    status = "failed"
    if synth_rc != "0": detail = f"synth exit {synth_rc}: {first_line('synth.err')}"
    else: detail = f"run exit {run_rc}: {first_line('run.err')}" if r is None or est is None else f"run exit {run_rc}"
f = lambda x, d=3: "-" if x is None else f"{x:.{d}f}"
exit_code = run_rc if synth_rc == "0" else f"synth:{synth_rc}"
print("\t".join([family, points, seed, spec, holes, f(truth), f(est), f(lo), f(hi),
                 "-" if err is None else f"{err:+.3f}", inside, exit_code, status, reasons, secs, detail or "-"]))
PY
)
          if [ -z "$row" ]; then  # the python step itself failed: still one row
            row=$(printf '%s\t' "$family" "$points" "$seed" "$damage" "$holes" - - - - - - "$run_rc" failed - "$secs")"parse error"
          fi
          printf '%s\n' "$row" >>"$OUT"
          IFS=$'\t' read -r f p s d h tr es lo hi er in ex st re se de <<<"$row"
          echo "| $f | $p | $s | $d | $h | $tr | $es | [$lo, $hi] | $er | $in | $ex | $st | $re | $se |"
          if [ "$KEEP" = 1 ]; then
            k="$WORK/kept/$f-$p-s$s-$damage-$h"; mkdir -p "$k"
            cp -f "$tmp/s.truth.json" "$tmp/r/report.json" "$tmp"/*.err "$k/" 2>/dev/null
          fi
          rm -rf "$tmp"
        done
      done
    done
  done
done

summary "$OUT"
echo
echo "rows: $OUT"
