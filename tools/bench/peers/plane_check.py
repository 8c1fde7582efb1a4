#!/usr/bin/env python3
"""Which kinds of points does a peer's plane take?  (Sanity check, not timed.)

Usage: plane_check.py SCENE.ply TRUTH.json A B C D [--half 20] [--dist 0.2]

The plane a*x + b*y + c*z + d = 0 is in ROI coordinates (relative to base_center, as written
by make_roi.py). Prints, per classification label, the ROI points within DIST of that plane,
and the same for the true ground plane (truth.json ground_normal through the ground points'
median height), so one can see whether a peer's RANSAC found the ground or something else.
"""
import argparse
import json

import numpy as np

from make_roi import read_header


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("truth")
    ap.add_argument("plane", nargs=4, type=float)
    ap.add_argument("--half", type=float, default=20.0)
    ap.add_argument("--dist", type=float, default=0.2)
    a = ap.parse_args()
    truth = json.load(open(a.truth))
    names = {v: k for k, v in truth["labels"].items()}
    c = np.asarray(truth["base_center"])
    with open(a.scene, "rb") as f:
        count, dt, off = read_header(f)
    pts = np.memmap(a.scene, dtype=dt, mode="r", offset=off, shape=(count,))
    xs, cls = [], []
    for s in range(0, count, 5_000_000):
        p = pts[s:s + 5_000_000]
        x = np.stack([p["x"] - c[0], p["y"] - c[1], p["z"] - c[2]], axis=1)
        m = (np.abs(x[:, 0]) <= a.half) & (np.abs(x[:, 1]) <= a.half)
        xs.append(x[m]); cls.append(np.asarray(p["classification"])[m])
    x = np.concatenate(xs); k = np.concatenate(cls)

    def tally(n, d):
        n = np.asarray(n, dtype=float); s = np.linalg.norm(n)
        near = np.abs(x @ (n / s) + d / s) <= a.dist
        return {names.get(int(v), str(int(v))): int((near & (k == v)).sum()) for v in np.unique(k)}

    g = np.asarray(truth["ground_normal"])
    ground = x[k == truth["labels"]["ground"]]
    d_true = -float(np.median(ground @ g))
    print(json.dumps({
        "roi_points_by_kind": {names.get(int(v), str(int(v))): int((k == v).sum()) for v in np.unique(k)},
        "peer_plane": a.plane, "peer_plane_inliers_by_kind": tally(a.plane[:3], a.plane[3]),
        "true_ground_plane": g.tolist() + [d_true], "true_ground_inliers_by_kind": tally(g, d_true),
    }, indent=1))


if __name__ == "__main__":
    main()
