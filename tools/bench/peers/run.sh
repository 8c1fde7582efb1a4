#!/usr/bin/env bash
# Run every peer on zedi's cleaning stages and leave JSON + /usr/bin/time output in OUT_DIR.
#
# Usage: tools/bench/peers/run.sh ROI.ply [OUT_DIR]     (OUT_DIR defaults to ROI's folder)
#   ROI_1M=path   the 1M-point subset (default: ROI's folder/roi_1m.ply), used for Open3D's
#                 clustering, whose DBSCAN keeps every neighbour list and cannot hold the full ROI
#   FULL_O3D_CLUSTER=1   try Open3D's clustering on the full pre-cluster cloud anyway
#                 (bounded by a 16 GiB address-space limit and timeout 1200)
#   SKIP=open3d,pcl,cc   peers to leave out
# Needs: python3 + numpy + open3d, cmake, g++, libpcl-dev, cloudcompare, time (see README.md).
# Make ROI.ply with make_roi.py. Runs are sequential so peers do not share the 2 cores.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
roi=$(realpath "$1")
out=$(realpath -m "${2:-$(dirname "$roi")}")
roi1m=${ROI_1M:-$(dirname "$roi")/roi_1m.ply}
skip=",${SKIP:-},"
mkdir -p "$out"
T="/usr/bin/time -v"

if [[ $skip != *,pcl,* || $skip != *,cc,* ]]; then
  mkdir -p "$out/pcl-build"
  cmake -S "$here" -B "$out/pcl-build" -DCMAKE_BUILD_TYPE=Release > "$out/pcl-build/cmake.log"
  cmake --build "$out/pcl-build" > "$out/pcl-build/make.log"
fi

if [[ $skip != *,open3d,* ]]; then
  echo "== open3d: read, sor, plane on $roi"
  timeout 1200 $T -o "$out/o3d_full.time" python3 "$here/open3d_clean.py" "$roi" \
    --stages read,sor,plane > "$out/o3d_full.json"
  echo "== open3d: all stages on $roi1m"
  timeout 1200 $T -o "$out/o3d_1m.time" python3 "$here/open3d_clean.py" "$roi1m" > "$out/o3d_1m.json"
fi

if [[ $skip != *,pcl,* || $skip != *,cc,* ]]; then
  echo "== pcl: read, sor, plane on $roi (writes the pre-cluster cloud)"
  timeout 1200 $T -o "$out/pcl_full.time" "$out/pcl-build/pcl_clean" "$roi" read,sor,plane \
    --save "$out/preclust.ply" > "$out/pcl_full.json"
fi

if [[ $skip != *,pcl,* ]]; then
  echo "== pcl: cluster on $out/preclust.ply"
  timeout 1200 $T -o "$out/pcl_cluster_full.time" "$out/pcl-build/pcl_clean" "$out/preclust.ply" \
    cluster > "$out/pcl_cluster_full.json" || echo "pcl cluster: failed or timed out (rc=$?)"
  echo "== pcl: all stages on $roi1m"
  timeout 1200 $T -o "$out/pcl_1m.time" "$out/pcl-build/pcl_clean" "$roi1m" > "$out/pcl_1m.json"
fi

if [[ ${FULL_O3D_CLUSTER:-0} == 1 && $skip != *,open3d,* ]]; then
  echo "== open3d: cluster on $out/preclust.ply (16 GiB cap)"
  ( ulimit -v $((16 * 1024 * 1024)); timeout 1200 $T -o "$out/o3d_cluster_full.time" \
      python3 "$here/open3d_clean.py" "$out/preclust.ply" --stages cluster \
      > "$out/o3d_cluster_full.json" ) || echo "open3d full cluster: failed (rc=$?)"
fi

if [[ $skip != *,cc,* ]]; then
  echo "== cloudcompare on $roi and $out/preclust.ply"
  "$here/cc_clean.sh" "$roi" "$out/preclust.ply" "$out" > "$out/cc.json"
  echo "== cloudcompare on $roi1m (pre-cluster cloud from pcl)"
  "$out/pcl-build/pcl_clean" "$roi1m" read,sor,plane --save "$out/preclust_1m.ply" > /dev/null
  mkdir -p "$out/cc_1m"
  "$here/cc_clean.sh" "$roi1m" "$out/preclust_1m.ply" "$out/cc_1m" > "$out/cc_1m.json"
fi

echo "== peak RSS (kB)"
grep -H 'Maximum resident' "$out"/*.time "$out"/cc_1m/*.time 2>/dev/null | sed 's/:.*: / /'
echo "results: $out/*.json"
