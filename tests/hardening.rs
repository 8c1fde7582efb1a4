//! Issue 13, hardening: inputs never overwritten, coordinates never degraded by one stray point,
//! nothing left behind or written outside --out, clear messages. One test per item, through the
//! binary.

use std::path::Path;

use crate::util::*;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The `x y z` numbers of an XYZ text file written by zedi.
fn xyz_points(path: &Path) -> Vec<[f64; 3]> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with("//") && !l.trim().is_empty())
        .map(|l| {
            let v: Vec<f64> = l
                .split(|c: char| c == ',' || c.is_whitespace())
                .filter(|t| !t.is_empty())
                .take(3)
                .map(|t| t.parse().unwrap())
                .collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}

/// The scales and offsets, and the raw X, Y, Z integers of every record, of a LAS 1.2 file.
fn las_points(path: &Path) -> (Vec<u8>, Vec<[i32; 3]>) {
    let b = std::fs::read(path).unwrap();
    let u32_at = |o: usize| u32::from_le_bytes(b[o..o + 4].try_into().unwrap()) as usize;
    let (start, len, n) = (
        u32_at(96),
        usize::from(u16::from_le_bytes([b[105], b[106]])),
        u32_at(107),
    );
    let i32_at = |o: usize| i32::from_le_bytes(b[o..o + 4].try_into().unwrap());
    let recs = (0..n)
        .map(|k| start + k * len)
        .map(|o| [i32_at(o), i32_at(o + 4), i32_at(o + 8)])
        .collect();
    (b[131..179].to_vec(), recs)
}

/// Item 2: the origin of the relative coordinates is chosen so that no single point spoils it, a
/// leading (0, 0, 0) or a far outlier alike: XYZ text, PLY doubles and LAS → LAS (exact) keep
/// every other point.
#[test]
fn stray_point_does_not_degrade_coordinates() {
    let d = tempfile::tempdir().unwrap();
    // The reproduction: a leading (0, 0, 0) before a georeferenced point.
    let z = d.path().join("z.xyz");
    std::fs::write(&z, "0 0 0\n690123.457 2340456.789 50.123\n").unwrap();
    let o = d.path().join("o.xyz");
    let r = zedi(&["convert", s(&z), s(&o)]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    assert_eq!(
        xyz_points(&o),
        vec![[0.0, 0.0, 0.0], [690123.457, 2340456.789, 50.123]]
    );

    let base = cloud(300, 690_123.0, 1_340_456.0);
    for (what, stray) in [
        ("origin", [0.0; 3]),
        ("far", [2_000_000.0, 2_000_000.0, 1e5]),
    ] {
        let mut c = base.clone();
        c.pts[0] = stray;
        // XYZ text and PLY doubles, converted to XYZ with their own precision.
        for (name, bytes) in [
            (format!("{what}.xyz"), xyz_bytes(&c)),
            (
                format!("{what}.ply"),
                ply_bytes(&c, "binary_little_endian", "double"),
            ),
        ] {
            let input = d.path().join(&name);
            std::fs::write(&input, bytes).unwrap();
            let out = d.path().join(format!("{name}.out.xyz"));
            let r = zedi(&["convert", s(&input), s(&out)]);
            assert_eq!(r.status.code(), Some(0), "{name}: {}", stderr(&r));
            let got = xyz_points(&out);
            assert_eq!(got.len(), c.pts.len(), "{name}");
            for (i, (g, w)) in got.iter().zip(&c.pts).enumerate().skip(1) {
                for a in 0..3 {
                    assert!(
                        (g[a] - w[a]).abs() < 1e-4,
                        "{name}: point {i}: {g:?} instead of {w:?}"
                    );
                }
            }
        }
        // LAS → LAS with the same scale: exact.
        let input = d.path().join(format!("{what}.las"));
        std::fs::write(&input, las_bytes(&c, false)).unwrap();
        let out = d.path().join(format!("{what}.out.las"));
        let r = zedi(&["convert", s(&input), s(&out)]);
        assert_eq!(r.status.code(), Some(0), "{what}.las: {}", stderr(&r));
        let ((want_t, want), (got_t, got)) = (las_points(&input), las_points(&out));
        assert_eq!(want_t, got_t, "{what}.las: scale and offset");
        assert_eq!(want.len(), got.len());
        for (i, (g, w)) in got.iter().zip(&want).enumerate().skip(1) {
            assert_eq!(g, w, "{what}.las: point {i}");
        }
    }
}
