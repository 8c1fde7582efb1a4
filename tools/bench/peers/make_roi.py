#!/usr/bin/env python3
"""Cut the benchmark ROI out of a `zedi synth` scene.

Usage: make_roi.py SCENE.ply TRUTH.json OUT_DIR [--half 20] [--sub 1000000] [--seed 1]

Reads the binary little-endian PLY (any fixed-size scalar properties; x, y, z
are required), keeps the points within +-HALF m of truth.json's base_center in
x and y (z unbounded), shifts them so base_center is the origin and writes
OUT_DIR/roi.ply (float x, y, z) and OUT_DIR/roi_1m.ply (a random subset of SUB
points). Prints a JSON summary.
"""
import argparse
import json
import os
import sys
import time

import numpy as np

PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "<i2", "int16": "<i2", "ushort": "<u2", "uint16": "<u2",
    "int": "<i4", "int32": "<i4", "uint": "<u4", "uint32": "<u4",
    "float": "<f4", "float32": "<f4", "double": "<f8", "float64": "<f8",
}


def read_header(f):
    first = f.readline()
    if first.strip() != b"ply":
        sys.exit("not a PLY file")
    count, fields, in_vertex = None, [], False
    while True:
        line = f.readline()
        if not line:
            sys.exit("PLY header has no end_header")
        tok = line.decode("ascii").split()
        if not tok:
            continue
        if tok[0] == "format" and tok[1] != "binary_little_endian":
            sys.exit("only binary_little_endian PLY is supported, got " + tok[1])
        elif tok[0] == "element":
            in_vertex = tok[1] == "vertex"
            if in_vertex:
                count = int(tok[2])
            elif count is not None:
                pass  # elements after vertex are ignored
        elif tok[0] == "property" and in_vertex:
            if tok[1] == "list":
                sys.exit("list properties in vertex are not supported")
            fields.append((tok[2], PLY_TYPES[tok[1]]))
        elif tok[0] == "end_header":
            return count, np.dtype(fields), f.tell()


def write_ply(path, xyz):
    xyz = np.ascontiguousarray(xyz, dtype="<f4")
    with open(path, "wb") as f:
        f.write(("ply\nformat binary_little_endian 1.0\n"
                 "comment ROI of a zedi synth scene, relative to base_center\n"
                 f"element vertex {len(xyz)}\n"
                 "property float x\nproperty float y\nproperty float z\n"
                 "end_header\n").encode("ascii"))
        xyz.tofile(f)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("truth")
    ap.add_argument("out_dir")
    ap.add_argument("--half", type=float, default=20.0)
    ap.add_argument("--sub", type=int, default=1_000_000)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()

    t0 = time.perf_counter()
    with open(a.scene, "rb") as f:
        count, dt, off = read_header(f)
    pts = np.memmap(a.scene, dtype=dt, mode="r", offset=off, shape=(count,))
    c = np.asarray(json.load(open(a.truth))["base_center"], dtype=np.float64)

    keep_parts = []
    chunk = 5_000_000
    for s in range(0, count, chunk):
        p = pts[s:s + chunk]
        x = p["x"].astype(np.float64) - c[0]
        y = p["y"].astype(np.float64) - c[1]
        m = (np.abs(x) <= a.half) & (np.abs(y) <= a.half)
        z = p["z"].astype(np.float64)[m] - c[2]
        keep_parts.append(np.stack([x[m], y[m], z], axis=1))
    roi = np.concatenate(keep_parts)
    os.makedirs(a.out_dir, exist_ok=True)
    write_ply(os.path.join(a.out_dir, "roi.ply"), roi)

    rng = np.random.default_rng(a.seed)
    n_sub = min(a.sub, len(roi))
    idx = np.sort(rng.choice(len(roi), size=n_sub, replace=False))
    write_ply(os.path.join(a.out_dir, "roi_1m.ply"), roi[idx])

    print(json.dumps({
        "scene_points": int(count),
        "base_center": c.tolist(),
        "half_width_m": a.half,
        "roi_points": int(len(roi)),
        "roi_1m_points": int(n_sub),
        "roi_bbox_min": roi.min(axis=0).tolist(),
        "roi_bbox_max": roi.max(axis=0).tolist(),
        "seconds": round(time.perf_counter() - t0, 2),
    }, indent=1))


if __name__ == "__main__":
    main()
