#!/usr/bin/env bash
# zedi clean beside its peers on one 25M-point synthetic scene: wall time per stage and peak RSS,
# side by side.
#
# Usage: bash tools/bench/clean_vs_peers.sh
#   ZEDI_BENCH_DIR  work folder (default ${TMPDIR:-/tmp}/zedi-clean-bench); the scene is kept
#   POINTS          scene size (default 25000000); SEED (7), DAMAGE (spire:70%)
#   RUNS            zedi runs per setting (default 3; the machine is shared, times are noisy)
#   PEERS           peers to try if installed: open3d,pcl,cc (default all); PEERS= for none
#   PEER_TIMEOUT    seconds per peer invocation (default 600: keep the peers near 20 min in all)
#
# zedi runs the whole pipeline (auto ROI, ground, SOR k = 8, clusters 0.17 m) with the default
# budget (1G) and with --memory 256M. The peers (tools/bench/peers/) get the ±20 m ROI already
# cut (make_roi.py) and run read, SOR, plane and (PCL only) clusters on it; a peer that is not
# installed is reported as such. Peak RSS is /usr/bin/time's "Maximum resident set size".
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
dir=${ZEDI_BENCH_DIR:-${TMPDIR:-/tmp}/zedi-clean-bench}
points=${POINTS:-25000000}
seed=${SEED:-7}
damage=${DAMAGE:-spire:70%}
runs=${RUNS:-3}
peers=",${PEERS-open3d,pcl,cc},"
ptime=${PEER_TIMEOUT:-600}
mkdir -p "$dir"
T=/usr/bin/time
[[ -x $T ]] || { echo "needs GNU time at /usr/bin/time (apt-get install time)" >&2; exit 1; }

(cd "$root" && cargo build --release --quiet)
zedi="$root/target/release/zedi"
scene="$dir/scene.ply"
if [[ ! -s $scene ]] || ! "$zedi" --quiet info --json "$scene" | grep -q "\"points\": $points"; then
  echo "== synth: $points points, seed $seed, damage $damage"
  "$zedi" synth --quiet --force --out "$scene" --points "$points" --seed "$seed" --damage "$damage"
fi

# zedi: RUNS runs per budget, JSON + time output kept.
for mem in 1G 256M; do
  for r in $(seq 1 "$runs"); do
    echo "== zedi clean --memory $mem (run $r of $runs)"
    $T -v -o "$dir/zedi_${mem}_$r.time" "$zedi" --quiet clean "$scene" --out "$dir/monument.ply" \
      --force --json --memory "$mem" > "$dir/zedi_${mem}_$r.json"
  done
done

# Peers, when installed, on the ±20 m ROI.
have_o3d=0; have_pcl=0; have_cc=0
if [[ $peers == *,open3d,* ]] && python3 -c "import open3d" 2>/dev/null; then have_o3d=1; fi
if [[ $peers == *,pcl,* ]] && [[ -d /usr/include/pcl-1.13 || -n $(ls -d /usr/include/pcl-* 2>/dev/null) ]] \
  && command -v cmake > /dev/null; then have_pcl=1; fi
if [[ $peers == *,cc,* ]] && command -v CloudCompare > /dev/null; then have_cc=1; fi
if (( have_o3d || have_pcl || have_cc )); then
  [[ -s $dir/roi.ply ]] || python3 "$here/peers/make_roi.py" "$scene" "${scene%.ply}.truth.json" "$dir"
fi
if (( have_o3d )); then
  echo "== open3d: read, sor, plane"
  timeout "$ptime" $T -v -o "$dir/o3d.time" python3 "$here/peers/open3d_clean.py" "$dir/roi.ply" \
    --stages read,sor,plane > "$dir/o3d.json" || echo "open3d: failed or timed out" >&2
fi
if (( have_pcl || have_cc )); then
  mkdir -p "$dir/pcl-build"
  cmake -S "$here/peers" -B "$dir/pcl-build" -DCMAKE_BUILD_TYPE=Release > "$dir/pcl-build/cmake.log"
  cmake --build "$dir/pcl-build" > "$dir/pcl-build/make.log"
fi
if (( have_pcl )); then
  echo "== pcl: read, sor, plane, then clusters (each bounded by ${ptime} s)"
  timeout "$ptime" $T -v -o "$dir/pcl.time" "$dir/pcl-build/pcl_clean" "$dir/roi.ply" read,sor,plane \
    --save "$dir/preclust.ply" > "$dir/pcl.json" || echo "pcl: failed or timed out" >&2
  timeout "$ptime" $T -v -o "$dir/pcl_cluster.time" "$dir/pcl-build/pcl_clean" "$dir/preclust.ply" \
    cluster > "$dir/pcl_cluster.json" || echo "pcl clusters: failed or timed out" >&2
fi
if (( have_cc )) && [[ -s $dir/preclust.ply ]]; then
  echo "== cloudcompare"
  "$here/peers/cc_clean.sh" "$dir/roi.ply" "$dir/preclust.ply" "$dir" > "$dir/cc.json" \
    || echo "cloudcompare: failed" >&2
fi

python3 - "$dir" "$runs" "$have_o3d" "$have_pcl" "$have_cc" <<'EOF'
import json, os, re, sys
d, runs = sys.argv[1], int(sys.argv[2])
have = dict(zip(["Open3D", "PCL", "CloudCompare"], map(int, sys.argv[3:6])))

def rss(path):
    try:
        m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", open(path).read())
        return int(m.group(1)) / 1024 if m else None
    except OSError:
        return None

def wall(path):
    try:
        m = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): ([\d:.]+)", open(path).read())
    except OSError:
        return None
    parts = [float(x) for x in m.group(1).split(":")]
    return sum(p * 60 ** i for i, p in enumerate(reversed(parts)))

print(f"\nzedi clean on {d}/scene.ply, {runs} runs each (seconds per stage: min / max over runs)")
for mem in ["1G", "256M"]:
    reps = []
    for r in range(1, runs + 1):
        try:
            reps.append((json.load(open(f"{d}/zedi_{mem}_{r}.json")), f"{d}/zedi_{mem}_{r}.time"))
        except (OSError, ValueError):
            pass
    if not reps:
        print(f"  --memory {mem}: no run")
        continue
    j0 = reps[0][0]
    print(f"  --memory {mem}: ROI {j0['points_roi']} points, {j0['tiles']} tiles, "
          f"spilled {j0['memory']['spilled']}, kept {j0['points_kept']}")
    for i, st in enumerate(j0["stages"]):
        ts = [j["stages"][i]["seconds"] for j, _ in reps]
        print(f"    {st['name']:<11} {min(ts):8.2f} / {max(ts):8.2f} s   "
              f"{st['points_in']:>10} -> {st['points_out']:>10}")
    ws = [wall(t) for _, t in reps]
    rs = [rss(t) for _, t in reps]
    print(f"    wall        {min(ws):8.2f} / {max(ws):8.2f} s   peak RSS {max(rs):.0f} MiB (limit "
          f"{'256' if mem == '256M' else '1024'} MiB)")

def peer(name, files):
    if not have[name]:
        print(f"  {name}: not installed here (see docs/performance.md for its earlier figures)")
        return
    for js, tm in files:
        try:
            stages = json.load(open(f"{d}/{js}"))["stages"]
        except (OSError, ValueError, KeyError):
            print(f"  {name} ({js}): no result (failed or timed out)")
            continue
        line = ", ".join(f"{s['stage']} {s['seconds']}" for s in stages)
        print(f"  {name}: {line}; peak RSS {rss(f'{d}/{tm}') or 0:.0f} MiB")

print("\npeers on the ±20 m ROI (seconds per stage)")
peer("Open3D", [("o3d.json", "o3d.time")])
peer("PCL", [("pcl.json", "pcl.time"), ("pcl_cluster.json", "pcl_cluster.time")])
peer("CloudCompare", [("cc.json", "cc.time")])
EOF
