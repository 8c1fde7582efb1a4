#!/usr/bin/env bash
# zedi clean beside its peers on one synthetic scene, in one run: wall time per stage and peak
# RSS, side by side, and the ratios zedi / peer per stage.
#
# Usage: bash tools/bench/clean_vs_peers.sh
#   ZEDI_BENCH_DIR  work folder (default ${TMPDIR:-/tmp}/zedi-clean-bench); the scene is kept
#   POINTS          scene size (default 25000000); SEED (7), DAMAGE (spire:70%)
#   RUNS            zedi runs per setting (default 3; the machine is shared, times are noisy)
#   PEERS           peers to try if installed: open3d,pcl,cc (default all); PEERS= for none
#   PEER_TIMEOUT    seconds per peer invocation (default 600); an invocation that reaches it is
#                   ended and its stage reported as a timeout
#   O3D_VMEM_GB     address-space cap of Open3D's clustering (DBSCAN keeps every neighbour
#                   list), GiB (default 16)
#
# Two parts:
# 1. zedi on the whole scene (auto ROI, its own parameters) with the default budget (1G) and
#    with --memory 256M: what a user runs.
# 2. The same file and the same box for everyone: the ±20 m box around the monument's base
#    centre is cut once (tools/bench/peers/make_roi.py → roi.ply, x, y relative to the base
#    centre), then zedi (`--roi=-20,20,-20,20 --params published`: SOR k = 8, ratio 1, plane
#    0.2 m, clusters 0.17 m, the peers' settings) and each installed peer read roi.ply and run
#    read, plane, SOR and clusters on it. Open3D and PCL run read + SOR + plane in one
#    invocation, which writes the cloud entering clustering; clustering is a second one.
#    CloudCompare clusters that same cloud (PCL's, else Open3D's). The table prints each
#    stage's seconds and zedi / peer (below 1: zedi is faster).
# A peer that is not installed is reported as such. Peak RSS is /usr/bin/time's "Maximum
# resident set size" (of each invocation; the largest is shown).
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
vmem=${O3D_VMEM_GB:-16}
mkdir -p "$dir"
T=/usr/bin/time
[[ -x $T ]] || { echo "needs GNU time at /usr/bin/time (apt-get install time)" >&2; exit 1; }

(cd "$root" && cargo build --release --quiet)
zedi="$root/target/release/zedi"
scene="$dir/scene.ply"
if [[ ! -s $scene ]] || ! "$zedi" --quiet info --json "$scene" | grep -q "\"points\": $points"; then
  echo "== synth: $points points, seed $seed, damage $damage"
  "$zedi" synth --quiet --force --out "$scene" --points "$points" --seed "$seed" --damage "$damage"
  rm -f "$dir/roi.ply" "$dir"/*.timeout
fi

# 1. zedi on the whole scene: RUNS runs per budget, JSON + time output kept.
for mem in 1G 256M; do
  for r in $(seq 1 "$runs"); do
    echo "== zedi clean --memory $mem (run $r of $runs)"
    $T -v -o "$dir/zedi_${mem}_$r.time" "$zedi" --quiet clean "$scene" --out "$dir/monument.ply" \
      --force --json --memory "$mem" > "$dir/zedi_${mem}_$r.json"
  done
done

# 2. The same file and box for zedi and the peers.
[[ -s $dir/roi.ply ]] || python3 "$here/peers/make_roi.py" "$scene" "${scene%.ply}.truth.json" "$dir" \
  > "$dir/roi.json"
for r in $(seq 1 "$runs"); do
  echo "== zedi clean roi.ply --roi=-20,20,-20,20 --params published (run $r of $runs)"
  $T -v -o "$dir/zedi_roi_$r.time" "$zedi" --quiet clean "$dir/roi.ply" --roi=-20,20,-20,20 \
    --params published --out "$dir/roi_monument.ply" --force --json > "$dir/zedi_roi_$r.json"
done

# Runs a peer's invocation NAME bounded by PEER_TIMEOUT, its JSON on stdout to NAME.json and
# /usr/bin/time's to NAME.time; a timeout leaves NAME.timeout.
peer_run() { # name, command...
  local name=$1 rc=0; shift
  rm -f "$dir/$name.timeout" "$dir/$name.json" "$dir/$name.err"
  $T -v -o "$dir/$name.time" timeout "$ptime" "$@" > "$dir/$name.json" 2> "$dir/$name.err" || rc=$?
  if (( rc == 124 )); then
    echo "$ptime" > "$dir/$name.timeout"
    echo "$name: timed out after $ptime s" >&2
  elif (( rc != 0 )); then
    echo "$name: failed (rc=$rc)" >&2
  fi
}

have_o3d=0; have_pcl=0; have_cc=0
if [[ $peers == *,open3d,* ]] && python3 -c "import open3d" 2>/dev/null; then have_o3d=1; fi
if [[ $peers == *,pcl,* ]] && [[ -n $(ls -d /usr/include/pcl-* 2>/dev/null) ]] \
  && command -v cmake > /dev/null; then have_pcl=1; fi
if [[ $peers == *,cc,* ]] && command -v CloudCompare > /dev/null; then have_cc=1; fi
pre=
# What an earlier run left must not stand in for what this run did not write.
rm -rf "$dir/preclust_o3d.ply" "$dir/preclust_pcl.ply" "$dir/cc" "$dir/cc.json"
for name in o3d o3d_cluster pcl pcl_cluster; do
  rm -f "$dir/$name".{json,err,time,timeout}
done
if (( have_o3d )); then
  echo "== open3d: read, sor, plane (writes the cloud entering clustering), then clusters"
  peer_run o3d python3 "$here/peers/open3d_clean.py" "$dir/roi.ply" --stages read,sor,plane \
    --save "$dir/preclust_o3d.ply"
  if [[ -s $dir/preclust_o3d.ply ]]; then
    pre=$dir/preclust_o3d.ply
    ( ulimit -v $((vmem * 1024 * 1024)); peer_run o3d_cluster python3 "$here/peers/open3d_clean.py" \
        "$pre" --stages cluster ) || true
  fi
fi
if (( have_pcl )); then
  mkdir -p "$dir/pcl-build"
  cmake -S "$here/peers" -B "$dir/pcl-build" -DCMAKE_BUILD_TYPE=Release > "$dir/pcl-build/cmake.log"
  cmake --build "$dir/pcl-build" > "$dir/pcl-build/make.log"
  echo "== pcl: read, sor, plane (writes the cloud entering clustering), then clusters"
  peer_run pcl "$dir/pcl-build/pcl_clean" "$dir/roi.ply" read,sor,plane --save "$dir/preclust_pcl.ply"
  if [[ -s $dir/preclust_pcl.ply ]]; then
    pre=$dir/preclust_pcl.ply
    peer_run pcl_cluster "$dir/pcl-build/pcl_clean" "$pre" cluster
  fi
fi
if (( have_cc )); then
  echo "== cloudcompare: read, sor; clusters on ${pre:-(none: no other peer wrote the cloud entering clustering)} (each invocation ≤ $ptime s)"
  mkdir -p "$dir/cc"
  CC_TIMEOUT=$ptime "$here/peers/cc_clean.sh" "$dir/roi.ply" "$pre" "$dir/cc" > "$dir/cc.json" \
    || echo "cloudcompare: failed" >&2
fi

python3 - "$dir" "$runs" "$ptime" "$have_o3d" "$have_pcl" "$have_cc" "$pre" <<'EOF'
import json, os, re, sys
d, runs, ptime = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
have = dict(zip(["Open3D", "PCL", "CloudCompare"], map(int, sys.argv[4:7])))
pre = sys.argv[7]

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
    if not m:
        return None
    parts = [float(x) for x in m.group(1).split(":")]
    return sum(p * 60 ** i for i, p in enumerate(reversed(parts)))

def load(path):
    try:
        return json.load(open(path))
    except (OSError, ValueError):
        return None

def zedi_runs(tag):
    reps = []
    for r in range(1, runs + 1):
        j = load(f"{d}/zedi_{tag}_{r}.json")
        if j:
            reps.append((j, f"{d}/zedi_{tag}_{r}.time"))
    return reps

print(f"\n1. zedi clean on {d}/scene.ply, {runs} runs each (seconds per stage: min / max over runs)")
for mem in ["1G", "256M"]:
    reps = zedi_runs(mem)
    if not reps:
        print(f"  --memory {mem}: no run")
        continue
    j0 = reps[0][0]
    print(f"  --memory {mem}: ROI {j0['points_roi']} points, {j0['tiles']} tiles, "
          f"spilled {j0['memory']['spilled']}, kept {j0['points_kept']}")
    for i, st in enumerate(j0["stages"]):
        ts = [j["stages"][i]["seconds"] for j, _ in reps]
        print(f"    {st['name']:<13} {min(ts):8.2f} / {max(ts):8.2f} s   "
              f"{st['points_in']:>10} -> {st['points_out']:>10}")
    ws = [wall(t) for _, t in reps]
    rs = [rss(t) for _, t in reps]
    print(f"    wall          {min(ws):8.2f} / {max(ws):8.2f} s   peak RSS {max(rs):.0f} MiB (limit "
          f"{'256' if mem == '256M' else '1024'} MiB)")

# 2. One row per stage: (seconds or None, points in -> out, note); a timeout is ("timeout", ...).
reps = zedi_runs("roi")
roi = load(f"{d}/roi.json") or {}
n_roi = roi.get("roi_points") or (reps[0][0]["points_in"] if reps else None)
print(f"\n2. the same file and box: {d}/roi.ply ({n_roi} points, ±20 m around the base centre), "
      f"zedi with --roi=-20,20,-20,20 --params published (min over {len(reps)} runs), "
      f"each peer invocation bounded by {ptime:.0f} s")
cols = {}
if reps:
    def zst(name):
        i = [s["name"] for s in reps[0][0]["stages"]].index(name)
        s0 = reps[0][0]["stages"][i]
        return min(j["stages"][i]["seconds"] for j, _ in reps), f"{s0['points_in']} -> {s0['points_out']}"
    rd, plane, rg, sor, cl = (zst(n) for n in ["bounds+sample", "plane", "roi+ground", "outliers", "clusters"])
    cl = (cl[0], f"{cl[1]} kept, of {reps[0][0].get('clusters')} clusters")
    cols["zedi"] = {
        "read": rd, "plane": plane, "roi+ground": rg, "SOR": sor, "clusters": cl,
        "wall": (min(wall(t) for _, t in reps), ""),
        "peak RSS MiB": (max(rss(t) for _, t in reps), ""),
    }

def timed_out(name):
    return os.path.exists(f"{d}/{name}.timeout")

def stages_of(name):
    j = load(f"{d}/{name}.json")
    return {s["stage"]: s for s in j["stages"]} if j else {}

def cell(s, key="seconds"):
    if s is None:
        return (None, "")
    n_in = s.get("points_in")
    out = f"{s['clusters']} clusters" if "clusters" in s else s.get("points_out", "")
    return (s.get(key), f"{'' if n_in is None else n_in} -> {out}".strip())

def progress(name):
    """The stages an invocation finished ({stage: record}) and the one it was in, from the JSON
    lines open3d_clean.py writes on stderr as it goes (PCL's driver writes none)."""
    done, current = {}, None
    try:
        for line in open(f"{d}/{name}.err"):
            try:
                j = json.loads(line)
            except ValueError:
                continue
            if "start" in j:
                current = j["start"]
            elif "stage" in j:
                done[j["stage"]] = j
                current = None
    except OSError:
        pass
    return done, current

def invocation(name, keys):
    """{key: cell} for the stages `keys` of one invocation; a timeout marks the stage it was
    in ("timeout": that stage alone ran past the bound, less what finished before it), or every
    stage not known to have finished ("timeout" too, when its driver tells no progress)."""
    s = stages_of(name)
    if not timed_out(name):
        return {k: cell(s.get(k)) for k in keys}
    done, current = progress(name)
    out = {}
    for k in keys:
        if k in done:
            out[k] = (done[k]["seconds"], "")
        elif k == current or current is None:
            out[k] = ("timeout", "" if k == current else "its invocation timed out")
        else:
            out[k] = (None, "not reached before the timeout")
    return out

def two_invocations(first, second):
    a = invocation(first, ["read", "plane", "sor"])
    col = {"read": a["read"], "plane": a["plane"], "SOR": a["sor"]}
    ran = os.path.exists(f"{d}/{second}.time")
    col["clusters"] = invocation(second, ["cluster"])["cluster"] if ran else (None, "not run")
    ws = [wall(f"{d}/{n}.time") for n in (first, second)]
    col["wall"] = (sum(w for w in ws if w is not None), "both invocations" +
                   (", one timed out" if timed_out(first) or timed_out(second) else ""))
    col["peak RSS MiB"] = (max((r for r in (rss(f"{d}/{n}.time") for n in (first, second)) if r),
                               default=None), "")
    return col

if have["Open3D"]:
    cols["Open3D"] = two_invocations("o3d", "o3d_cluster")
if have["PCL"]:
    cols["PCL"] = two_invocations("pcl", "pcl_cluster")
if have["CloudCompare"]:
    s = stages_of("cc")
    col = {"read": cell(s.get("read")), "plane": (None, "no RANSAC in 2.11")}
    for st, key in [("SOR", "sor"), ("clusters", "cluster")]:
        col[st] = ("timeout", "") if s.get(key, {}).get("timed_out") else cell(s.get(key))
    c = s.get("cluster", {})
    col["clusters"] = (col["clusters"][0], f"{c.get('points_in')} -> {c.get('clusters')} components "
                       f"(octree level {c.get('octree_level')}, cells of {c.get('octree_cell_m')} m)")
    if not pre:
        col["clusters"] = (None, "not run (no cloud entering clustering)")
    invs = ["read_roi", "save_roi", "sor", "read_pre", "cluster"]
    ws = [wall(f"{d}/cc/cc_{n}.time") for n in ("sor", "cluster")]
    col["wall"] = (sum(w for w in ws if w is not None), "the SOR and cluster invocations")
    col["peak RSS MiB"] = (max((r for r in (rss(f"{d}/cc/cc_{n}.time") for n in invs) if r),
                               default=None), "")
    cols["CloudCompare"] = col
for name, h in have.items():
    if not h:
        print(f"  {name}: not installed here (or left out by PEERS)")

rows = ["read", "plane", "roi+ground", "SOR", "clusters", "wall", "peak RSS MiB"]
def fmt(v, r=""):
    if v == "timeout":
        return f"> {ptime:.0f} (timeout)"
    return "–" if v is None else f"{v:.0f}" if r.startswith("peak") else f"{v:.2f}"
z = cols.get("zedi", {})
peers = [p for p in cols if p != "zedi"]
head = "| stage | zedi |" + "".join(f" {p} | zedi / {p} |" for p in peers)
print(head)
print("|---|---:|" + "---:|---:|" * len(peers))
for r in rows:
    zv = z.get(r, (None, ""))[0]
    line = f"| {r} | {fmt(zv, r)} |"
    for p in peers:
        v = cols[p].get(r, (None, ""))[0]
        if v == "timeout" and zv is not None:
            ratio = f"< {zv / ptime:.3f}"
        elif isinstance(v, (int, float)) and isinstance(zv, (int, float)) and v > 0:
            ratio = f"{zv / v:.3f}"
        else:
            ratio = "–"
        line += f" {fmt(v, r)} | {ratio} |"
    print(line)
print("\npoints in -> out per stage:")
for p, col in cols.items():
    print(f"  {p}: " + "; ".join(f"{r} {col[r][1]}" for r in rows if r in col and col[r][1]))
if pre:
    print(f"  clusters of the peers ran on {pre}")
EOF
