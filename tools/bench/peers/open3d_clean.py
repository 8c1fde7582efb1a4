#!/usr/bin/env python3
"""Time Open3D on zedi's cleaning stages.

Usage: open3d_clean.py ROI.ply [--stages read,sor,plane,cluster] [--iters 1000] [--save F]

Stages, each on the output of the one before:
  read     o3d.io.read_point_cloud
  sor      remove_statistical_outlier(nb_neighbors=9, std_ratio=1.0)
           (Open3D counts the query point among its neighbours, so 9 ~ PCL's 8)
  plane    segment_plane(distance_threshold=0.2, ransac_n=3, num_iterations=1000),
           then select_by_index(inliers, invert=True) to drop the plane.
           Open3D has no constraint on the normal; the found normal is reported.
  cluster  cluster_dbscan(eps=0.17, min_points=1)  (min_points=1 == Euclidean clustering)
Prints one JSON object: seconds and points in/out per stage (and, as each stage starts and
ends, a JSON line on stderr: {"start": NAME}, then {"stage": NAME, "seconds": S}). --save F writes the cloud that
enters clustering (after the stages run) to F, float x, y, z, so that a later invocation (or
another peer) can cluster the same points.
"""
import argparse
import json
import sys
import time

import numpy as np
import open3d as o3d


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("ply")
    ap.add_argument("--stages", default="read,sor,plane,cluster")
    ap.add_argument("--iters", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--save", help="write the cloud entering clustering here (PLY)")
    a = ap.parse_args()
    stages = a.stages.split(",")
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    o3d.utility.random.seed(a.seed)

    out = {"peer": "open3d", "version": o3d.__version__, "input": a.ply, "stages": []}

    def stage(name, n_in, fn):
        # Each stage's start and time also go to stderr at once, so that a run ended by a
        # timeout still tells which stages finished and which one it was in.
        print(json.dumps({"start": name}), file=sys.stderr, flush=True)
        t = time.perf_counter()
        res = fn()
        dt = time.perf_counter() - t
        print(json.dumps({"stage": name, "seconds": round(dt, 3)}), file=sys.stderr, flush=True)
        rec = {"stage": name, "seconds": round(dt, 3), "points_in": n_in}
        out["stages"].append(rec)
        return res, rec

    pcd, rec = stage("read", None, lambda: o3d.io.read_point_cloud(a.ply))
    rec["points_out"] = len(pcd.points)
    if len(pcd.points) == 0:
        sys.exit("no points read from " + a.ply)

    if "sor" in stages:
        n = len(pcd.points)
        (pcd, _), rec = stage("sor", n, lambda: pcd.remove_statistical_outlier(
            nb_neighbors=9, std_ratio=1.0))
        rec["points_out"] = len(pcd.points)

    if "plane" in stages:
        n = len(pcd.points)

        def plane():
            model, inl = pcd.segment_plane(distance_threshold=0.2, ransac_n=3,
                                           num_iterations=a.iters)
            return model, inl, pcd.select_by_index(inl, invert=True)

        (model, inl, pcd), rec = stage("plane", n, plane)
        nz = np.asarray(model[:3], dtype=float)
        nz = nz / np.linalg.norm(nz)
        rec["plane_inliers"] = len(inl)
        rec["plane_model"] = [round(float(v), 5) for v in model]
        rec["normal_tilt_deg"] = round(float(np.degrees(np.arccos(abs(nz[2])))), 3)
        rec["points_out"] = len(pcd.points)

    if a.save:
        o3d.io.write_point_cloud(a.save, pcd, write_ascii=False)

    if "cluster" in stages:
        n = len(pcd.points)
        labels, rec = stage("cluster", n, lambda: np.asarray(
            pcd.cluster_dbscan(eps=0.17, min_points=1, print_progress=False)))
        lab = labels[labels >= 0]
        sizes = np.bincount(lab) if len(lab) else np.zeros(0, dtype=int)
        rec["clusters"] = int(len(sizes))
        rec["largest_cluster"] = int(sizes.max()) if len(sizes) else 0
        rec["noise_points"] = int((labels < 0).sum())
        rec["points_out"] = int(len(lab))

    out["total_seconds"] = round(sum(s["seconds"] for s in out["stages"]), 3)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
