#!/usr/bin/env python3
"""Writes a COPC file with an outside writer, copc-lib (RockRobotic's C++ library, through its
Python bindings), for testing zedi's COPC reads on a file zedi's own tools/copc_writer.rs did not
make:

    pip install copclib laspy lazrs
    python3 tools/copclib_copc.py IN.las|IN.laz OUT.copc.laz [MAX_NODE_POINTS]

copc-lib writes the file: the LAS 1.4 header, the COPC info VLR, the WKT VLR, each node's LAZ
chunk and the hierarchy pages. This script only reads IN with laspy and decides which points go
into which octree node: a node keeps an even subsample of at most MAX_NODE_POINTS (default
20 000) of the points in its cube and hands the rest to its eight children, down to level 12.
Every point keeps its coordinates (IN's scale and offset), intensity, returns, classification,
scan angle, user data, point source, GPS time and colour; the order becomes the nodes'.

Prints the nodes written and checks the file with laspy's CopcReader (its point count).
Exit status 0 on success.
"""
import sys

import copclib
import laspy
import numpy as np

MAX_LEVEL = 12


def wkt_of(las):
    for v in list(las.header.vlrs) + list(getattr(las, "evlrs", None) or []):
        if v.user_id == "LASF_Projection" and v.record_id == 2112:
            data = getattr(v, "string", None)
            if data is None:
                raw = getattr(v, "record_data", b"") or b""
                data = bytes(raw).split(b"\0")[0].decode("utf-8", "replace")
            return data
    return ""


def assign(xyz, lo, side, max_points):
    """(level, x, y, z) -> indices of the points of that node."""
    nodes = {}
    stack = [((0, 0, 0, 0), np.arange(len(xyz)))]
    while stack:
        key, idx = stack.pop()
        level = key[0]
        if len(idx) <= max_points or level == MAX_LEVEL:
            nodes[key] = idx
            continue
        step = int(np.ceil(len(idx) / max_points))
        keep = np.zeros(len(idx), dtype=bool)
        keep[::step] = True
        nodes[key] = idx[keep]
        rest = idx[~keep]
        child_side = side / 2 ** (level + 1)
        cell = np.floor((xyz[rest] - lo) / child_side).astype(np.int64)
        cell = np.clip(cell, 0, 2 ** (level + 1) - 1)
        for c in np.unique(cell, axis=0):
            mask = np.all(cell == c, axis=1)
            stack.append(((level + 1, int(c[0]), int(c[1]), int(c[2])), rest[mask]))
    return nodes


def main(argv):
    if len(argv) not in (2, 3):
        print(__doc__)
        return 2
    src, dst = argv[0], argv[1]
    max_points = int(argv[2]) if len(argv) == 3 else 20000
    las = laspy.read(src)
    h = las.header
    xyz = np.vstack([las.x, las.y, las.z]).T
    mins, maxs = xyz.min(axis=0), xyz.max(axis=0)
    half = float((maxs - mins).max()) / 2 * 1.0001 + float(max(h.scales))
    center = (mins + maxs) / 2
    lo = center - half
    has_rgb = "red" in las.point_format.dimension_names
    fmt = 7 if has_rgb else 6
    cfg = copclib.CopcConfigWriter(
        fmt,
        copclib.Vector3(*[float(s) for s in h.scales]),
        copclib.Vector3(*[float(o) for o in h.offsets]),
        wkt_of(las),
    )
    header = cfg.las_header
    header.min = copclib.Vector3(*[float(v) for v in mins])
    header.max = copclib.Vector3(*[float(v) for v in maxs])
    info = cfg.copc_info
    info.center_x, info.center_y, info.center_z = (float(v) for v in center)
    info.halfsize = half
    info.spacing = 2 * half / 128
    writer = copclib.FileWriter(dst, cfg)
    nodes = assign(xyz, lo, 2 * half, max_points)
    dims = set(las.point_format.dimension_names)
    col = lambda name: np.asarray(las[name]) if name in dims else None
    cols = {
        n: col(n)
        for n in [
            "intensity", "return_number", "number_of_returns", "classification",
            "user_data", "point_source_id", "gps_time", "red", "green", "blue",
        ]
    }
    angle = col("scan_angle") if "scan_angle" in dims else col("scan_angle_rank")
    written = 0
    for key in sorted(nodes):
        idx = nodes[key]
        if len(idx) == 0:
            continue
        pts = copclib.Points(writer.copc_config.las_header)
        for i in idx:
            p = pts.CreatePoint()
            p.x, p.y, p.z = float(xyz[i, 0]), float(xyz[i, 1]), float(xyz[i, 2])
            if cols["intensity"] is not None:
                p.intensity = int(cols["intensity"][i])
            if cols["return_number"] is not None:
                p.return_number = max(1, int(cols["return_number"][i]))
                p.number_of_returns = max(p.return_number, int(cols["number_of_returns"][i]))
            if cols["classification"] is not None:
                p.classification = int(cols["classification"][i])
            if cols["user_data"] is not None:
                p.user_data = int(cols["user_data"][i])
            if cols["point_source_id"] is not None:
                p.point_source_id = int(cols["point_source_id"][i])
            if cols["gps_time"] is not None:
                p.gps_time = float(cols["gps_time"][i])
            if angle is not None:
                p.scan_angle_degrees = float(angle[i])
            if has_rgb:
                p.rgb = [int(cols["red"][i]), int(cols["green"][i]), int(cols["blue"][i])]
            pts.AddPoint(p)
        writer.AddNode(copclib.VoxelKey(*key), pts)
        written += len(idx)
    writer.Close()
    with laspy.CopcReader.open(dst) as r:
        n = r.header.point_count
    depth = max(k[0] for k in nodes) + 1
    print(f"{dst}: {written} points in {len(nodes)} nodes, {depth} levels (laspy reads {n})")
    return 0 if n == written == len(xyz) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
