#!/usr/bin/env bash
# Time the CloudCompare command line on zedi's cleaning stages.
#
# Usage: cc_clean.sh ROI.ply PRECLUST.ply OUT_DIR
#   ROI.ply       the ROI cloud (float x,y,z)
#   PRECLUST.ply  the cloud that enters clustering (written by `pcl_clean ... --save` or
#                 `open3d_clean.py --save`), so CloudCompare clusters the very same points;
#                 "" for none: the cluster stage is then not run
#
# CloudCompare 2.11 prints no per-command timings, so each stage is timed as the difference
# of two invocations (its own "Processed finished in X s" figure, which excludes start-up):
#   read     -O ROI
#   sor      (-O ROI -SOR 8 1.0 -SAVE_CLOUDS) - (-O ROI -SAVE_CLOUDS); the save gives the count
#   plane    not run: the 2.11 command line has no -RANSAC (qRANSAC_SD registers no command)
#   cluster  (-O PRECLUST -EXTRACT_CC L 1) - (-O PRECLUST); L is the octree level whose cell
#            is nearest 0.17 m. -EXTRACT_CC joins points in face/edge/corner-adjacent octree
#            cells, which is not a 0.17 m distance criterion (see README).
# Peak RSS of each invocation goes to OUT_DIR/cc_*.time (/usr/bin/time -v). Each invocation is
# bounded by CC_TIMEOUT seconds (default 1200); a stage that timed out shows "seconds": null and
# "timed_out": the bound.
set -euo pipefail
roi=$1 pre=$2 out=$3
mkdir -p "$out"
export QT_QPA_PLATFORM=offscreen
cc=${CLOUDCOMPARE:-CloudCompare}
limit=${CC_TIMEOUT:-1200}

run() { # name, args...
  local name=$1; shift
  # CC_REUSE=1: keep the result of an invocation that already ran (its .time file exists)
  [[ ${CC_REUSE:-0} == 1 && -s "$out/cc_$name.time" ]] && return 0
  rm -f "$out/cc_$name.timeout"
  local rc=0
  /usr/bin/time -v -o "$out/cc_$name.time" timeout "$limit" \
    "$cc" -SILENT -NO_TIMESTAMP -AUTO_SAVE OFF -C_EXPORT_FMT PLY -PLY_EXPORT_FMT BINARY_LE "$@" \
    > "$out/cc_$name.log" 2>&1 || rc=$?
  if (( rc == 124 )); then
    echo "$limit" > "$out/cc_$name.timeout"
    echo "cc_$name: timed out after $limit s" >&2
  elif (( rc != 0 )); then
    echo "cc_$name failed (rc=$rc)" >&2
  fi
  return 0
}
timed_out() { cat "$out/cc_$1.timeout" 2>/dev/null || true; }
secs() { sed -n 's/.*Processed finished in \([0-9.]*\) s.*/\1/p' "$out/cc_$1.log" 2>/dev/null | tail -n1 || true; }
rss() { sed -n 's/.*Maximum resident set size (kbytes): //p' "$out/cc_$1.time" 2>/dev/null || true; }
count() { sed -n 's/^element vertex //p' "$1" 2>/dev/null | head -n1 || true; }

# octree level whose cell (cube side / 2^L) is nearest 0.17 m; CC's octree cube spans the
# largest bbox dimension of the cloud
level="0 0"
[[ -n $pre ]] && level=$(python3 - "$pre" <<'PY'
import sys, math, numpy as np
f = open(sys.argv[1], "rb"); n = None; props = []; elems = []
while True:
    t = f.readline().split()
    if t[:1] == [b"element"]: elems.append(t[1]); n = int(t[2]) if t[1] == b"vertex" else n
    elif t[:1] == [b"property"] and elems[-1] == b"vertex": props.append(t[1])
    elif t[:1] == [b"end_header"]: break
# vertex first, all float (make_roi.py, PCL's savePLYFileBinary) or all double (Open3D)
assert elems[0] == b"vertex" and len(set(props)) == 1 and props[0] in (b"float", b"double"), (elems, props)
dt = "<f4" if props[0] == b"float" else "<f8"
a = np.fromfile(f, dtype=dt, count=n * len(props)).reshape(n, len(props))[:, :3]
side = float((a.max(0) - a.min(0)).max())
print(max(1, min(21, round(math.log2(side / 0.17)))), side, file=sys.stdout)
PY
)
side=${level#* }; level=${level%% *}

run read_roi -O "$roi"
run save_roi -O "$roi" -SAVE_CLOUDS FILE "$out/cc_roi_copy.ply"
run sor -O "$roi" -SOR 8 1.0 -SAVE_CLOUDS FILE "$out/cc_sor.ply"
if [[ -n $pre ]]; then
  run read_pre -O "$pre"
  run cluster -O "$pre" -EXTRACT_CC "$level" 1
fi

sor_out=$(count "$out/cc_sor.ply")
rm -f "$out/cc_roi_copy.ply" "$out/cc_sor.ply"
comps=$(grep -oiE '[0-9]+ component' "$out/cc_cluster.log" 2>/dev/null | tail -n1 | grep -oE '[0-9]+' || true)

python3 - "$roi" "$pre" "$level" "$side" "$(secs read_roi)" "$(secs save_roi)" "$(secs sor)" \
  "$(secs read_pre)" "$(secs cluster)" "$sor_out" "${comps:-}" \
  "$(rss read_roi)" "$(rss sor)" "$(rss cluster)" "$(count "$roi")" "$(count "$pre")" \
  "$(timed_out sor)" "$(timed_out cluster)" <<'PY'
import json, sys
(roi, pre, level, side, t_read, t_save, t_sor, t_rpre, t_cl, sor_out, comps,
 r_read, r_sor, r_cl, n_roi, n_pre, to_sor, to_cl) = sys.argv[1:]
f = lambda s: float(s) if s else None
i = lambda s: int(s) if s else None
d = lambda a, b: round(f(a) - f(b), 3) if a and b else None
print(json.dumps({"peer": "cloudcompare", "input": roi, "stages": [
  {"stage": "read", "seconds": f(t_read), "points_out": i(n_roi), "peak_rss_kb": i(r_read)},
  {"stage": "sor", "seconds": d(t_sor, t_save), "points_in": i(n_roi), "points_out": i(sor_out),
   "peak_rss_kb": i(r_sor), "timed_out": f(to_sor)},
  {"stage": "plane", "seconds": None, "note": "no -RANSAC command in CloudCompare 2.11"},
  {"stage": "cluster", "input": pre, "seconds": d(t_cl, t_rpre), "points_in": i(n_pre),
   "octree_level": int(level), "octree_cell_m": round(float(side) / 2 ** int(level), 4),
   "clusters": i(comps), "peak_rss_kb": i(r_cl), "timed_out": f(to_cl)},
]}, indent=1))
PY
