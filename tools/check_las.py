#!/usr/bin/env python3
"""An outside opinion on zedi's LAS/LAZ output: does OUT hold every point of IN, field for field?

    pip install laspy lazrs      # lazrs for LAZ; pyproj (optional) for parse_crs()
    python3 tools/check_las.py IN.las OUT.laz [--same-format]

Compares, with laspy: the point count; every dimension of the point format (standard fields and
extra bytes, by name) point by point, as stored integers where the scale and offset are the
same, else as scaled coordinates to half a scale step; the CRS records (WKT and GeoTIFF VLRs,
byte for byte) and, if pyproj is installed, laspy's parse_crs(). With --same-format, the
version and point format must match too (without it, dimensions the output's format lacks
are only noted). Exit status 0 when everything matches; each mismatch
is printed.
"""
import sys

import laspy
import numpy as np


def crs_records(f):
    out = {}
    for v in list(f.header.vlrs) + list(getattr(f, "evlrs", None) or []):
        if v.user_id == "LASF_Projection":
            data = getattr(v, "record_data", None)
            if data is None:
                data = v.record_data_bytes() if hasattr(v, "record_data_bytes") else b""
            out[v.record_id] = bytes(data)
    return out


def main(argv):
    args = [a for a in argv if not a.startswith("--")]
    same_format = "--same-format" in argv
    if len(args) != 2:
        print(__doc__)
        return 2
    a, b = laspy.read(args[0]), laspy.read(args[1])
    bad = []
    ha, hb = a.header, b.header
    if same_format:
        if (ha.version.major, ha.version.minor) != (hb.version.major, hb.version.minor):
            bad.append(f"version {ha.version} vs {hb.version}")
        if ha.point_format.id != hb.point_format.id:
            bad.append(f"point format {ha.point_format.id} vs {hb.point_format.id}")
    if len(a.points) != len(b.points):
        bad.append(f"point count {len(a.points)} vs {len(b.points)}")
        print("\n".join(bad))
        return 1
    same_grid = np.allclose(ha.scales, hb.scales, rtol=0, atol=0) and np.allclose(
        ha.offsets, hb.offsets, rtol=0, atol=0
    )
    names_b = set(b.point_format.dimension_names)
    for name in a.point_format.dimension_names:
        if name not in names_b:
            if same_format:
                bad.append(f"{name}: missing from the output")
            else:
                print(f"note: {name} is not in the output's point format")
            continue
        if name in ("X", "Y", "Z") and not same_grid:
            axis = "XYZ".index(name)
            va, vb = np.asarray(a[name.lower()]), np.asarray(b[name.lower()])
            tol = max(ha.scales[axis], hb.scales[axis]) / 2 + 1e-9
            n = int(np.count_nonzero(np.abs(va - vb) > tol))
        else:
            va, vb = np.asarray(a[name]), np.asarray(b[name])
            n = int(np.count_nonzero(va != vb))
        if n:
            bad.append(f"{name}: {n} points differ")
    ca, cb = crs_records(a), crs_records(b)
    for rid, data in ca.items():
        if cb.get(rid) != data:
            bad.append(f"CRS record LASF_Projection {rid}: not kept byte for byte")
    try:
        import pyproj  # noqa: F401

        pa, pb = ha.parse_crs(), hb.parse_crs()
        if (pa is None) != (pb is None) or (pa is not None and pa != pb):
            bad.append(f"parse_crs: {pa} vs {pb}")
    except ImportError:
        pass
    for line in bad:
        print(line)
    if not bad:
        print(
            f"ok: {len(a.points)} points, {len(list(a.point_format.dimension_names))} dimensions, "
            f"{len(ca)} CRS records; output LAS {hb.version} format {hb.point_format.id}"
        )
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
