"""Helpers of tools/bench/hough.sh (numpy).

  hough_clouds.py M1.ply M10.ply       write M10.ply (M1 ×10, N(0, 2 cm) jitter, seed 1) and
                                       M1.xyz / M10.xyz (comma-separated text, the reference's
                                       input)
  hough_clouds.py --summary A.out ...  one line per `zedi hough --json` output
  hough_clouds.py --compare Z.out R.out  match zedi's lines with the reference's
"""
import json
import re
import sys

import numpy as np


def read_ply(path):
    data = open(path, "rb").read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode()
    types = {"double": "<f8", "float": "<f4", "uchar": "u1", "ushort": "<u2", "int": "<i4"}
    props = [l.split() for l in header.splitlines() if l.startswith("property")]
    dt = np.dtype([(p[2], types[p[1]]) for p in props])
    n = int(next(l for l in header.splitlines() if l.startswith("element vertex")).split()[2])
    assert "binary_little_endian" in header
    a = np.frombuffer(data[end : end + n * dt.itemsize], dtype=dt)
    return np.stack([a["x"], a["y"], a["z"]], axis=1)


def write_ply(path, xyz):
    head = (
        "ply\nformat binary_little_endian 1.0\nelement vertex %d\n"
        "property double x\nproperty double y\nproperty double z\nend_header\n" % len(xyz)
    )
    with open(path, "wb") as f:
        f.write(head.encode())
        f.write(np.ascontiguousarray(xyz, dtype="<f8").tobytes())


def write_xyz(path, xyz):
    np.savetxt(path, xyz, fmt="%.4f", delimiter=",")


def make(m1, m10):
    p = read_ply(m1)
    rng = np.random.default_rng(1)
    big = np.concatenate([p + rng.normal(0.0, 0.02, p.shape) for _ in range(10)])
    write_ply(m10, big)
    write_xyz(m1.replace(".ply", ".xyz"), p)
    write_xyz(m10.replace(".ply", ".xyz"), big)
    print(f"{m1}: {len(p)} points; {m10}: {len(big)} points")


def summary(paths):
    for p in paths:
        r = json.load(open(p))
        apex = r["apex"]
        print(
            f"{p:<22} input {r['input_points']:>9} used {r['points']:>8}  lines {len(r['lines']):>3}"
            f"  dx {r['dx_m']:.3f}  apex z {apex[2] if apex else float('nan'):.3f}"
            f"  intact {r['intact_height_m'] or float('nan'):.3f} m  hough {r['seconds']:.2f} s"
        )


def reference_lines(path):
    pat = re.compile(r"npoints=(\d+), a=\(([^)]*)\), b=\(([^)]*)\)")
    out = []
    for line in open(path):
        m = pat.search(line)
        if m:
            out.append((int(m.group(1)), np.array(m.group(2).split(","), float),
                        np.array(m.group(3).split(","), float)))
    return out


def compare(zpath, rpath):
    z = json.load(open(zpath))
    zl = [(l["npoints"], np.array(l["a"]), np.array(l["b"])) for l in z["lines"]]
    rl = reference_lines(rpath)
    dx = z["dx_m"]
    matched, angles, offsets = 0, [], []
    for n, a, b in rl:
        best = None
        for zn, za, zb in zl:
            ang = np.degrees(np.arccos(min(1.0, abs(float(np.dot(b, zb))))))
            d = za - a
            off = np.linalg.norm(d - np.dot(d, zb) * zb)
            if best is None or ang + 10 * off < best[0] + 10 * best[1]:
                best = (ang, off)
        if best and best[0] < 2.0 and best[1] < dx:
            matched += 1
            angles.append(best[0])
            offsets.append(best[1])
    print(f"{rpath}: {len(rl)} reference lines, {len(zl)} zedi lines; {matched} reference lines "
          f"have a zedi line within 2° and dx = {dx:.3f} m", end="")
    if angles:
        print(f" (median {np.median(angles):.2f}°, {np.median(offsets) * 100:.1f} cm)")
    else:
        print()
    # Line sets that tile the same faces differently match poorly one by one: compare what they
    # explain and how they are oriented too.
    for name, ls in (("zedi", zl), ("reference", rl)):
        bz = np.array([abs(b[2]) for _, _, b in ls])
        print(f"  {name:<9} points on lines {sum(n for n, _, _ in ls):>8}; lines horizontal "
              f"(|b_z| < 0.2) {int((bz < 0.2).sum())}, steep (|b_z| > 0.8) {int((bz > 0.8).sum())}, "
              f"other {int(((bz >= 0.2) & (bz <= 0.8)).sum())}")


if __name__ == "__main__":
    if sys.argv[1] == "--summary":
        summary(sys.argv[2:])
    elif sys.argv[1] == "--compare":
        compare(sys.argv[2], sys.argv[3])
    else:
        make(sys.argv[1], sys.argv[2])
