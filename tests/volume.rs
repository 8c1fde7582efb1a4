//! The slice integrator against known volumes: sampled analytic solids (with noise, any units,
//! any orientation), and the closed meshes of ../shared/data sampled on their faces.

use std::f64::consts::PI;
use std::path::Path;

use proptest::prelude::*;

use crate::util::*;
use zedi::stream::StreamOptions;
use zedi::volume::{measure, report, AreaMethod, VolumeParams};

/// SplitMix64: deterministic, well-mixed samples without a dependency.
struct Rng(u64);

impl Rng {
    fn f(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (1.0 - self.f(), self.f());
        (-2.0 * u.ln()).sqrt() * (2.0 * PI * v).cos()
    }
}

/// Faces of a solid: (area, sampler of a point on it from two uniforms).
type Face = (f64, Box<dyn Fn(f64, f64) -> [f64; 3]>);

/// `n` points on `faces`, uniform by area, with Gaussian noise `sigma` per axis.
fn sample(faces: &[Face], n: usize, sigma: f64, seed: u64) -> Vec<[f64; 3]> {
    let cumulative: Vec<f64> = faces
        .iter()
        .scan(0.0, |acc, f| {
            *acc += f.0;
            Some(*acc)
        })
        .collect();
    let total = cumulative[cumulative.len() - 1];
    let mut rng = Rng(seed);
    (0..n)
        .map(|_| {
            let t = rng.f() * total;
            let i = cumulative.partition_point(|c| *c < t).min(faces.len() - 1);
            let p = (faces[i].1)(rng.f(), rng.f());
            [0, 1, 2].map(|a| p[a] + sigma * rng.normal())
        })
        .collect()
}

fn disc(r: f64, z: f64) -> Face {
    (
        PI * r * r,
        Box::new(move |u, v| {
            let (rr, a) = (r * u.sqrt(), 2.0 * PI * v);
            [rr * a.cos(), rr * a.sin(), z]
        }),
    )
}

/// A frustum's side between radii r0 (at z0) and r1 (at z1), uniform by area.
fn frustum_side(r0: f64, r1: f64, z0: f64, z1: f64) -> Face {
    let slant = (r0 - r1).hypot(z1 - z0);
    (
        PI * (r0 + r1) * slant,
        Box::new(move |u, v| {
            // Radius grows linearly; area density ∝ radius.
            let t = if (r0 - r1).abs() < 1e-12 {
                u
            } else {
                ((r0 * r0 + u * (r1 * r1 - r0 * r0)).sqrt() - r0) / (r1 - r0)
            };
            let (r, a) = (r0 + t * (r1 - r0), 2.0 * PI * v);
            [r * a.cos(), r * a.sin(), z0 + t * (z1 - z0)]
        }),
    )
}

/// The six faces of an axis-aligned box from the origin.
fn box_faces(l: [f64; 3]) -> Vec<Face> {
    let mut faces: Vec<Face> = Vec::new();
    for a in 0..3 {
        let (b, c) = ((a + 1) % 3, (a + 2) % 3);
        for side in [0.0, l[a]] {
            faces.push((
                l[b] * l[c],
                Box::new(move |u, v| {
                    let mut p = [0.0; 3];
                    p[a] = side;
                    p[b] = u * l[b];
                    p[c] = v * l[c];
                    p
                }),
            ));
        }
    }
    faces
}

/// A horizontal rectangle [x0, x1] × [y0, y1] at height z.
fn rect(x0: f64, x1: f64, y0: f64, y1: f64, z: f64) -> Face {
    (
        (x1 - x0) * (y1 - y0),
        Box::new(move |u, v| [x0 + u * (x1 - x0), y0 + v * (y1 - y0), z]),
    )
}

/// A stepped pyramid: square tiers of widths `w`, each `h` high, stacked on the origin; its
/// faces are the tiers' sides, the exposed rings of their tops and the bottom.
fn stepped_pyramid(w: &[f64], h: f64) -> Vec<Face> {
    let mut faces: Vec<Face> = Vec::new();
    for (i, &wi) in w.iter().enumerate() {
        let (z0, half) = (i as f64 * h, wi / 2.0);
        for side in 0..4 {
            faces.push((
                wi * h,
                Box::new(move |u, v| {
                    let s = (u - 0.5) * wi;
                    let (x, y) = match side {
                        0 => (s, -half),
                        1 => (s, half),
                        2 => (-half, s),
                        _ => (half, s),
                    };
                    [x, y, z0 + v * h]
                }),
            ));
        }
        let inner = w.get(i + 1).copied().unwrap_or(0.0) / 2.0;
        let top = z0 + h;
        faces.push(rect(-half, half, -half, -inner, top));
        faces.push(rect(-half, half, inner, half, top));
        if inner > 0.0 {
            faces.push(rect(-half, -inner, -inner, inner, top));
            faces.push(rect(inner, half, -inner, inner, top));
        }
    }
    faces.push(rect(-w[0] / 2.0, w[0] / 2.0, -w[0] / 2.0, w[0] / 2.0, 0.0));
    faces
}

/// Writes `pts` as a float PLY (offset by `origin`, as a survey's coordinates are) and returns
/// its measured volume.
fn volume_of(pts: &[[f64; 3]], dir: &Path, p: &VolumeParams) -> f64 {
    let cloud = Cloud {
        pts: pts.to_vec(),
        rgb: None,
    };
    let path = dir.join("shape.ply");
    std::fs::write(&path, ply_bytes(&cloud, "binary_little_endian", "double")).unwrap();
    let src = zedi::io::open(&path).unwrap();
    let opts = StreamOptions::with_threads(2);
    let points = zedi::stream::Streamed {
        source: src.as_ref(),
        opts: &opts,
    };
    let m = measure(&points, p, None).unwrap();
    report(&m, AreaMethod::Raster).volume_m3
}

fn shifted(pts: Vec<[f64; 3]>, by: [f64; 3]) -> Vec<[f64; 3]> {
    pts.into_iter()
        .map(|p| [0, 1, 2].map(|a| p[a] + by[a]))
        .collect()
}

#[test]
fn analytic_solids_within_half_a_percent() {
    let dir = tempfile::tempdir().unwrap();
    let cases: Vec<(&str, Vec<Face>, f64)> = vec![
        ("cube 10 m", box_faces([10.0; 3]), 1000.0),
        (
            "cylinder r 4 h 8",
            vec![
                frustum_side(4.0, 4.0, 0.0, 8.0),
                disc(4.0, 0.0),
                disc(4.0, 8.0),
            ],
            PI * 16.0 * 8.0,
        ),
        (
            "cone r 5 h 10",
            vec![frustum_side(5.0, 0.0, 0.0, 10.0), disc(5.0, 0.0)],
            PI * 25.0 * 10.0 / 3.0,
        ),
    ];
    for (name, faces, want) in cases {
        let pts = shifted(
            sample(&faces, 600_000, 0.01, 7),
            [691_000.0, 2_341_000.0, 40.0],
        );
        let v = volume_of(&pts, dir.path(), &VolumeParams::default());
        let err = (v - want) / want;
        assert!(
            err.abs() < 0.005,
            "{name}: {v} vs {want} ({:+.3} %)",
            err * 100.0
        );
    }
}

#[test]
fn a_stepped_pyramid_within_half_a_percent() {
    let dir = tempfile::tempdir().unwrap();
    let w = [12.0, 9.0, 6.0, 3.0];
    let h = 2.0;
    let faces = stepped_pyramid(&w, h);
    let want: f64 = w.iter().map(|x| x * x * h).sum();
    let pts = sample(&faces, 800_000, 0.01, 11);
    let v = volume_of(&pts, dir.path(), &VolumeParams::default());
    assert!((v - want).abs() / want < 0.005, "{v} vs {want}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(5), ..ProptestConfig::default() })]

    /// Any box, rotated about any axis (so z is not the box's axis), in millimetres, metres or
    /// kilometres: the volume within 0.5 %.
    #[test]
    fn rotated_boxes_in_any_units(
        l in proptest::array::uniform3(2.0f64..12.0),
        yaw in 0.0f64..90.0,
        tilt in 0.0f64..60.0,
        unit in prop_oneof![Just(0.001), Just(1.0), Just(1000.0)],
    ) {
        let dir = tempfile::tempdir().unwrap();
        let (sy, cy) = yaw.to_radians().sin_cos();
        let (st, ct) = tilt.to_radians().sin_cos();
        let pts: Vec<[f64; 3]> = sample(&box_faces(l), 300_000, 0.01, 3)
            .into_iter()
            .map(|p| {
                // Tilt about x, then yaw about z; then scale to the unit.
                let (y1, z1) = (ct * p[1] - st * p[2], st * p[1] + ct * p[2]);
                let (x2, y2) = (cy * p[0] - sy * y1, sy * p[0] + cy * y1);
                [x2 * unit, y2 * unit, z1 * unit]
            })
            .collect();
        let want = l[0] * l[1] * l[2] * unit.powi(3);
        let v = volume_of(&pts, dir.path(), &VolumeParams::default());
        prop_assert!((v - want).abs() / want < 0.005, "{} vs {}", v, want);
    }
}

/// Points sampled on the triangles of a binary little-endian PLY mesh (vertex x y z floats,
/// then `list uchar int` faces), as the data's README suggests.
fn sample_mesh(path: &Path, n: usize) -> Vec<[f64; 3]> {
    let bytes = std::fs::read(path).unwrap();
    let end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .unwrap()
        + 11;
    let header = String::from_utf8_lossy(&bytes[..end]).into_owned();
    let count = |what: &str| -> usize {
        header
            .lines()
            .find_map(|l| l.strip_prefix(&format!("element {what} ")))
            .unwrap()
            .trim()
            .parse()
            .unwrap()
    };
    let (nv, nf) = (count("vertex"), count("face"));
    let f32_at = |o: usize| f64::from(f32::from_le_bytes(bytes[o..o + 4].try_into().unwrap()));
    let v: Vec<[f64; 3]> = (0..nv)
        .map(|i| [0, 1, 2].map(|a| f32_at(end + 12 * i + 4 * a)))
        .collect();
    let mut at = end + 12 * nv;
    let mut tris = Vec::with_capacity(nf);
    for _ in 0..nf {
        let k = bytes[at] as usize;
        let idx: Vec<usize> = (0..k)
            .map(|j| {
                i32::from_le_bytes(bytes[at + 1 + 4 * j..at + 5 + 4 * j].try_into().unwrap())
                    as usize
            })
            .collect();
        at += 1 + 4 * k;
        for j in 1..k.saturating_sub(1) {
            tris.push([v[idx[0]], v[idx[j]], v[idx[j + 1]]]);
        }
    }
    let faces: Vec<Face> = tris
        .into_iter()
        .map(|[a, b, c]| {
            let (e1, e2) = (
                [0, 1, 2].map(|i| b[i] - a[i]),
                [0, 1, 2].map(|i| c[i] - a[i]),
            );
            let cr = [
                e1[1] * e2[2] - e1[2] * e2[1],
                e1[2] * e2[0] - e1[0] * e2[2],
                e1[0] * e2[1] - e1[1] * e2[0],
            ];
            let area = 0.5 * (cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]).sqrt();
            let f: Box<dyn Fn(f64, f64) -> [f64; 3]> = Box::new(move |u, w| {
                let (u, w) = if u + w > 1.0 {
                    (1.0 - u, 1.0 - w)
                } else {
                    (u, w)
                };
                [0, 1, 2].map(|i| a[i] + u * e1[i] + w * e2[i])
            });
            (area, f)
        })
        .collect();
    sample(&faces, n, 0.0, 19)
}

#[test]
fn closed_meshes_of_the_shared_data() {
    let Some(data) = shared_data() else { return };
    let dir = tempfile::tempdir().unwrap();
    // Volumes from the manifest (signed tetrahedra of the exact files).
    for (name, want) in [
        ("igea.ply", 0.000_278_524_46),
        ("fertility.ply", 0.276_041_42),
    ] {
        let pts = sample_mesh(&data.join(name), 600_000);
        let v = volume_of(&pts, dir.path(), &VolumeParams::default());
        assert!((v - want).abs() / want < 0.005, "{name}: {v} vs {want}");
    }
}

#[test]
fn volume_json_has_the_documented_keys() {
    let dir = tempfile::tempdir().unwrap();
    let pts = sample(&box_faces([4.0, 5.0, 6.0]), 200_000, 0.005, 2);
    let cloud = Cloud { pts, rgb: None };
    let path = dir.path().join("box.ply");
    std::fs::write(&path, ply_bytes(&cloud, "binary_little_endian", "float")).unwrap();
    let out = zedi(&["volume", "--json", "--quiet", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "volume_m3",
        "height_m",
        "slices",
        "slice_m",
        "area_method",
        "cell_m",
        "spacing_m",
        "stages",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert!((v["volume_m3"].as_f64().unwrap() - 120.0).abs() < 0.6);
    assert_eq!(v["area_method"], "raster");
    // The convex hull of a box is the box.
    let out = zedi(&[
        "volume",
        "--json",
        "--quiet",
        "--area",
        "convex",
        path.to_str().unwrap(),
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(
        (v["volume_m3"].as_f64().unwrap() - 120.0).abs() < 3.0,
        "{v}"
    );
}

#[test]
fn volume_of_bad_input_is_a_clear_error() {
    let (_d, empty) = file("empty.ply", b"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n");
    let out = zedi(&["volume", empty.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let e = stderr(&out);
    assert!(e.contains("empty.ply") && e.lines().count() == 1, "{e}");
    let (_d, one) = file(
        "one.ply",
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 1 1\n1 1 1\n1 1 1\n",
    );
    let out = zedi(&["volume", one.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let e = stderr(&out);
    assert!(e.contains("one.ply") && e.contains("no volume"), "{e}");
    let out = zedi(&["volume", "--slice", "-1", empty.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
}
