//! `zedi hough`: planted lines recovered, the direction set, the apex's closed forms, the apex of
//! synthetic spires (intact and broken), and bad input.

use std::path::Path;

use crate::util::*;
use zedi::hough::{
    closest_point_lines, closest_point_two_lines, directions, hough, HoughParams, HoughResult,
};
use zedi::stream::{for_each_chunk, StreamOptions};

/// A seeded generator for test data (xorshift64*), uniform and normal.
struct Gen(u64);

impl Gen {
    fn f(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (1.0 - self.f(), self.f());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
    fn unit(&mut self) -> [f64; 3] {
        loop {
            let v = [0; 3].map(|_| 2.0 * self.f() - 1.0);
            let n = dot(v, v).sqrt();
            if n > 0.1 && n <= 1.0 {
                return v.map(|c| c / n);
            }
        }
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Distance of `p` from the line (a, b).
fn off_line(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = [p[0] - a[0], p[1] - a[1], p[2] - a[2]];
    let t = dot(d, b);
    (dot(d, d) - t * t).max(0.0).sqrt()
}

/// A planted segment: its midpoint and unit direction.
type Segment = ([f64; 3], [f64; 3]);

/// Five segments of 200 points with 1 cm noise in a 10 m box, plus 30 % uniform clutter (300
/// points, 30 % of the line points), all shuffled together by generation order. Returns the
/// cloud and the segments as (midpoint, direction).
fn planted(seed: u64) -> (Vec<[f64; 3]>, Vec<Segment>) {
    let mut g = Gen(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let (mut pts, mut segs) = (Vec::new(), Vec::new());
    for _ in 0..5 {
        let mid = [0; 3].map(|_| 2.0 + 6.0 * g.f());
        let b = g.unit();
        let len = 4.0 + 4.0 * g.f();
        for _ in 0..200 {
            let t = (g.f() - 0.5) * len;
            pts.push([0, 1, 2].map(|k| mid[k] + t * b[k] + 0.01 * g.normal()));
        }
        segs.push((mid, b));
    }
    for _ in 0..300 {
        pts.push([0; 3].map(|_| 10.0 * g.f()));
    }
    // Absolute coordinates at UTM magnitudes: the transform must centre them.
    let shift = [690_000.0, 2_340_000.0, 40.0];
    let pts = pts
        .into_iter()
        .map(|p| [0, 1, 2].map(|k| p[k] + shift[k]))
        .collect();
    let segs = segs
        .into_iter()
        .map(|(m, b)| ([0, 1, 2].map(|k| m[k] + shift[k]), b))
        .collect();
    (pts, segs)
}

#[test]
fn planted_lines_are_all_recovered_within_a_degree_and_two_centimetres() {
    for seed in 1..=6 {
        let (pts, segs) = planted(seed);
        let r = hough(&pts, &HoughParams::default()).unwrap();
        for (k, (mid, b)) in segs.iter().enumerate() {
            // The found line nearest in direction and position to segment k.
            let best = r
                .lines
                .iter()
                .map(|l| {
                    let angle = dot(l.b, *b).abs().min(1.0).acos().to_degrees();
                    (angle, off_line(*mid, l.a, l.b), l.npoints)
                })
                .min_by(|x, y| (x.0 + 100.0 * x.1).total_cmp(&(y.0 + 100.0 * y.1)))
                .unwrap_or_else(|| panic!("seed {seed}: no line"));
            assert!(
                best.0 < 1.0 && best.1 < 0.02,
                "seed {seed}, segment {k}: direction off by {:.3}°, anchor by {:.4} m ({} points); lines {:?}",
                best.0,
                best.1,
                best.2,
                r.lines
            );
        }
        assert!(r.lines.len() >= 5, "seed {seed}: {} lines", r.lines.len());
    }
}

#[test]
fn direction_set_has_1281_directions_at_granularity_4_and_no_antiparallel_pairs() {
    let d = directions(4);
    assert_eq!(d.len(), 1281);
    assert_eq!(zedi::hough::direction_count(4), 1281);
    for (i, a) in d.iter().enumerate() {
        assert!((dot(*a, *a) - 1.0).abs() < 1e-12);
        for b in &d[i + 1..] {
            assert!(
                dot(*a, *b) > -1.0 + 1e-9,
                "{a:?} and {b:?} are antiparallel"
            );
        }
    }
}

#[test]
fn closest_point_of_two_and_of_many_lines_in_closed_form() {
    // Two skew lines: z = 0 along (1, 1, 0) through the origin, and z = 4 along (1, −1, 0)
    // through (2, 0, 4): the common perpendicular joins (1, 1, 0) and (1, 1, 4).
    let s = 0.5f64.sqrt();
    let (m, gap) = closest_point_two_lines([0.0; 3], [s, s, 0.0], [2.0, 0.0, 4.0], [s, -s, 0.0]);
    assert!((gap - 4.0).abs() < 1e-12, "{gap}");
    for (k, want) in [1.0, 1.0, 2.0].into_iter().enumerate() {
        assert!((m[k] - want).abs() < 1e-12, "{m:?}");
    }
    // Six lines through (3, −2, 7) in assorted directions meet there exactly…
    let apex = [3.0, -2.0, 7.0];
    let mut g = Gen(42);
    let lines: Vec<_> = (0..6)
        .map(|i| {
            let d = g.unit();
            let a = [0, 1, 2].map(|k| apex[k] + (i as f64 - 2.5) * d[k]);
            (a, d, 1.0 + i as f64)
        })
        .collect();
    let x = closest_point_lines(&lines).unwrap();
    for k in 0..3 {
        assert!((x[k] - apex[k]).abs() < 1e-9, "{x:?}");
    }
    // …and the three coordinate axes shifted to pass through (1, 0, 0), (0, 2, 0), (0, 0, 3)
    // have the least-squares point (x, y, z) minimising Σ of squared distances: each axis
    // constrains the other two coordinates, so x = (0 + 0)/2 … = (1/2, 1, 3/2).
    let x = closest_point_lines(&[
        ([0.0, 2.0, 3.0], [1.0, 0.0, 0.0], 1.0),
        ([1.0, 0.0, 3.0], [0.0, 1.0, 0.0], 1.0),
        ([1.0, 2.0, 0.0], [0.0, 0.0, 1.0], 1.0),
    ])
    .unwrap();
    for (k, want) in [1.0, 2.0, 3.0].into_iter().enumerate() {
        assert!((x[k] - want).abs() < 1e-12, "{x:?}");
    }
}

use crate::util::synth_scene as scene;

/// The monument's points of a synthetic scene, by their classification.
fn monument(path: &Path, label: u8) -> Vec<[f64; 3]> {
    let src = zedi::io::open(path).unwrap();
    let mut out = Vec::new();
    for_each_chunk(src.as_ref(), &StreamOptions::with_threads(2), |c| {
        for i in 0..c.len() {
            if c.classification[i] == label {
                out.push(c.absolute(i));
            }
        }
        Ok(())
    })
    .unwrap();
    out
}

fn true_apex(t: &serde_json::Value) -> [f64; 3] {
    let c = &t["base_center"];
    let h = t["height_m"].as_f64().unwrap();
    [0, 1, 2].map(|k| c[k].as_f64().unwrap() + if k == 2 { h } else { 0.0 })
}

/// `zedi clean SCENE --out MONUMENT --force`, required to succeed.
fn clean_to(scene: &Path, monument: &Path) {
    let c = zedi(&[
        "clean",
        "--quiet",
        "--force",
        scene.to_str().unwrap(),
        "--out",
        monument.to_str().unwrap(),
    ]);
    assert_eq!(c.status.code(), Some(0), "{}", stderr(&c));
}

/// `zedi hough --quiet --json ARGS…`, required to succeed, parsed.
fn hough_json(args: &[&str]) -> serde_json::Value {
    let all = [&["hough", "--quiet", "--json"][..], args].concat();
    let r = zedi(&all);
    assert_eq!(r.status.code(), Some(0), "{all:?}: {}", stderr(&r));
    serde_json::from_slice(&r.stdout).unwrap()
}

/// The apex's distance from `want`, m.
fn apex_error(j: &serde_json::Value, want: [f64; 3]) -> f64 {
    (0..3)
        .map(|k| (j["apex"][k].as_f64().expect("an apex") - want[k]).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn apex_of_an_intact_spire_within_5_cm_through_clean_and_the_cli() {
    let dir = tempfile::tempdir().unwrap();
    for seed in ["1", "2", "3"] {
        // `zedi synth`'s default density: 2 M points, ≈ 175 000 on the monument (docs/hough.md
        // §5: 0.2–1.7 cm over sixteen seeds).
        let t = scene(dir.path(), "s.ply", &["--seed", seed, "--force"]);
        let (s, m) = (dir.path().join("s.ply"), dir.path().join("m.ply"));
        clean_to(&s, &m);
        let j = hough_json(&[m.to_str().unwrap()]);
        for key in [
            "lines",
            "apex",
            "apex_residual_m",
            "base_z",
            "intact_height_m",
            "seconds",
        ] {
            assert!(!j[key].is_null(), "seed {seed}: {key} missing: {j}");
        }
        let l = &j["lines"][0];
        assert!(l["npoints"].as_u64().unwrap() > 0 && l["a"][2].is_f64() && l["b"][2].is_f64());
        let err = apex_error(&j, true_apex(&t));
        assert!(
            err < 0.05,
            "seed {seed}: apex {} vs {:?}: {err:.3} m",
            j["apex"],
            true_apex(&t)
        );
        // Nothing is missing from an intact monument but the last few centimetres of a tip too
        // thin to hold a sample (its highest point lies ≈ 0.1 m below the mathematical apex).
        assert!(
            j["missing_height_m"].as_f64().unwrap() < 0.15,
            "{}",
            j["missing_height_m"]
        );
        assert!(
            j["damage_percent"].as_f64().unwrap() < 0.5,
            "{}",
            j["damage_percent"]
        );
    }
}

/// The baseline on a scene's monument points with the truth's base height.
fn run_on_monument(dir: &Path, seed: &str, damage: &str) -> (serde_json::Value, HoughResult) {
    let t = scene(
        dir,
        "b.ply",
        &["--seed", seed, "--damage", damage, "--force"],
    );
    let label = t["labels"]["monument"].as_u64().unwrap() as u8;
    let pts = monument(&dir.join("b.ply"), label);
    let params = HoughParams {
        base_z: Some(t["base_center"][2].as_f64().unwrap()),
        ..HoughParams::default()
    };
    (t, hough(&pts, &params).unwrap())
}

#[test]
fn apex_of_a_spire_broken_at_70_percent_within_3_percent_of_the_intact_height() {
    let dir = tempfile::tempdir().unwrap();
    for seed in ["1", "3"] {
        let (t, r) = run_on_monument(dir.path(), seed, "spire:70%");
        let height = t["height_m"].as_f64().unwrap();
        let intact = r.intact_height_m.expect("an apex");
        assert!(
            (intact - height).abs() < 0.03 * height,
            "seed {seed}: intact height {intact:.3} vs {height}; notes {:?}",
            r.notes
        );
        // 30 % of 24 m is missing, and the measured top is the break.
        let missing = r.missing_height_m.unwrap();
        assert!(
            (missing - 0.3 * height).abs() < 0.03 * height,
            "missing {missing}"
        );
        // The rebuilt tip is a triangle of 2.0 m × 7.2 m = 7.2 m² against about 233 m² of
        // silhouette at this yaw: ≈ 3 % of the pixels.
        let d = r.damage_percent.unwrap();
        assert!(d > 2.0 && d < 4.5, "seed {seed}: damage {d} %");
    }
}

/// Runs `zedi hough` expecting failure; returns stderr after checking it is one line naming
/// `name`.
fn hough_fails(path: &Path, name: &str, extra: &[&str], code: i32) -> String {
    let mut args = vec!["hough", path.to_str().unwrap()];
    args.extend_from_slice(extra);
    let out = zedi(&args);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(code), "{name}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains(name), "names the file: {err}");
    assert!(!err.contains("panicked"), "{err}");
    err
}

#[test]
fn bad_inputs_fail_with_one_clear_line() {
    let ply = |pts: &[[f64; 3]]| {
        ply_bytes(
            &Cloud {
                pts: pts.to_vec(),
                rgb: None,
            },
            "binary_little_endian",
            "double",
        )
    };
    // No point at all.
    let (_d, empty) = file("none.ply", &ply(&[]));
    let err = hough_fails(&empty, "none.ply", &[], 1);
    assert!(err.contains("no point"), "{err}");
    // Every point the same: no line is defined.
    let (_d, same) = file("same.ply", &ply(&[[1.5, 2.5, 3.5]; 50]));
    let err = hough_fails(&same, "same.ply", &[], 1);
    assert!(err.contains("identical"), "{err}");
    // A budget the accumulator cannot fit.
    let (pts, _) = planted(1);
    let (_d, cloud) = file("lines.ply", &ply(&pts));
    let err = hough_fails(&cloud, "lines.ply", &["--memory", "1M"], 1);
    assert!(
        err.contains("accumulator needs") && err.contains("--memory"),
        "{err}"
    );
    // A file that is not a cloud.
    let (_d, junk) = file("junk.ply", b"ply\nformat what 1.0\n");
    hough_fails(&junk, "junk.ply", &[], 1);
    // Usage errors exit 2.
    let out = zedi(&["hough", cloud.to_str().unwrap(), "--dx", "-1"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
}

#[test]
fn library_reports_the_failure_cases_as_errors() {
    let err = |pts: &[[f64; 3]], p: &HoughParams| hough(pts, p).unwrap_err().to_string();
    assert!(err(&[], &HoughParams::default()).contains("no point"));
    assert!(err(&[[1.0; 3]; 10], &HoughParams::default()).contains("identical"));
    let (pts, _) = planted(2);
    let tiny = HoughParams {
        memory_bytes: 1 << 20,
        ..HoughParams::default()
    };
    assert!(err(&pts, &tiny).contains("memory budget"));
    // A dx so fine that the accumulator size overflows integers is refused, not attempted.
    let fine = HoughParams {
        dx: 1e-9,
        ..HoughParams::default()
    };
    assert!(err(&pts, &fine).contains("too fine"));
    // Many identical points beside a line: the line is found, the pile is not reported as one.
    let mut pts: Vec<[f64; 3]> = (0..300).map(|i| [i as f64 * 0.02, 0.0, 0.0]).collect();
    pts.extend(std::iter::repeat_n([3.0, 4.0, 1.0], 500));
    let r = hough(&pts, &HoughParams::default()).unwrap();
    assert_eq!(r.lines.len(), 1, "{:?}", r.lines);
    assert!(r.lines[0].b[0].abs() > 0.9999);
    assert_eq!(r.blobs, 1);
}

#[test]
fn large_clouds_are_subsampled_and_say_so() {
    let (pts, _) = planted(3);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("l.ply");
    std::fs::write(
        &path,
        ply_bytes(&Cloud { pts, rgb: None }, "binary_little_endian", "double"),
    )
    .unwrap();
    let run = || {
        zedi(&[
            "hough",
            "--json",
            "--max-points",
            "1000",
            path.to_str().unwrap(),
        ])
    };
    let (a, b) = (run(), run());
    assert_eq!(a.status.code(), Some(0), "{}", stderr(&a));
    assert!(
        stderr(&a).contains("uniform sample of 1000"),
        "{}",
        stderr(&a)
    );
    let ja: serde_json::Value = serde_json::from_slice(&a.stdout).unwrap();
    let jb: serde_json::Value = serde_json::from_slice(&b.stdout).unwrap();
    assert_eq!(ja["points"], 1000);
    assert_eq!(ja["input_points"], 1300);
    // The sample is seeded: the same lines every run.
    assert_eq!(ja["lines"], jb["lines"]);
}

#[test]
fn hough_clean_on_a_raw_scene_finds_apex_and_base_and_matches_clean_then_hough() {
    let dir = tempfile::tempdir().unwrap();
    let t = scene(dir.path(), "raw.ply", &["--seed", "1", "--force"]);
    let (s, m) = (dir.path().join("raw.ply"), dir.path().join("m.ply"));
    let raw = hough_json(&["--clean", s.to_str().unwrap()]);
    // The apex against the truth; the base on the ground plane under the monument (the lowest
    // point lies ≈ 0.3 m lower, on the downhill edge of the 2.4° slope).
    let err = apex_error(&raw, true_apex(&t));
    assert!(err < 0.05, "apex {} off by {err:.3} m", raw["apex"]);
    assert_eq!(raw["base_from"], "plane");
    let base = raw["base_z"].as_f64().unwrap();
    let true_base = t["base_center"][2].as_f64().unwrap();
    assert!(
        (base - true_base).abs() < 0.05,
        "base {base} vs {true_base}"
    );
    let height = t["height_m"].as_f64().unwrap();
    let intact = raw["intact_height_m"].as_f64().unwrap();
    assert!(
        (intact - height).abs() < 0.01 * height,
        "intact height {intact} vs {height}"
    );
    // The clean report, as `zedi clean --json` has it.
    let c = &raw["clean"];
    assert_eq!(c["points_in"], 2_000_000);
    assert_eq!(c["points_kept"], raw["input_points"]);
    assert!(c["plane"]["normal"][2].as_f64().unwrap() > 0.99, "{c}");

    // `zedi clean` then `zedi hough` at the same base: the same monument points in the same
    // order, so the same sample and the same answer.
    clean_to(&s, &m);
    let cleaned = hough_json(&[m.to_str().unwrap(), "--base-z", &base.to_string()]);
    assert_eq!(cleaned["base_from"], "--base-z");
    assert!(cleaned.get("clean").is_none());
    assert_eq!(cleaned["input_points"], raw["input_points"]);
    let apex = |j: &serde_json::Value| [0, 1, 2].map(|k| j["apex"][k].as_f64().unwrap());
    assert!(
        apex_error(&cleaned, apex(&raw)) < 1e-9,
        "apex {} (clean, then hough) vs {} (hough --clean)",
        cleaned["apex"],
        raw["apex"]
    );
}

#[test]
fn cleaning_options_need_clean_and_a_raw_cloud_that_cannot_be_cleaned_names_the_file() {
    let (pts, _) = planted(1);
    let (_d, cloud) = file(
        "lines.ply",
        &ply_bytes(&Cloud { pts, rgb: None }, "binary_little_endian", "double"),
    );
    // Without --clean the input is taken as cleaned: a cleaning option would do nothing.
    for extra in [&["--roi", "0,1,0,1"][..], &["--sor-k", "4"], &["--spill"]] {
        let err = hough_fails(&cloud, extra[0], extra, 2);
        assert!(
            err.contains("cleaning option") && err.contains("--clean"),
            "{err}"
        );
    }
    // --memory is the transform's budget too: allowed without --clean (the text says where the
    // base came from).
    let out = zedi(&["hough", "--memory", "512M", cloud.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("(lowest point)"), "{text}");
    // An ROI (absolute) far from every point: cleaning fails, naming the file.
    let err = hough_fails(&cloud, "lines.ply", &["--clean", "--roi", "0,1,0,1"], 1);
    assert!(err.contains("selects no point"), "{err}");
    // No ground plane (none within 0.001° of vertical): the lowest point, with a warning.
    let roi = "689990,690020,2339990,2340020";
    let args = [
        "hough",
        "--json",
        "--clean",
        "--roi",
        roi,
        "--plane-max-angle",
        "0.001",
    ];
    let out = zedi(&[&args[..], &[cloud.to_str().unwrap()]].concat());
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("no ground plane was found"),
        "{}",
        stderr(&out)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["base_from"], "lowest point");
    assert!(j["clean"]["plane"].is_null());
}

/// A drum (r = 3 m, 15 m high, its top ring out to the spire) under a cone spire (r = 1.25 m at
/// 15 m, apex at 24 m) leaning `lean_deg` in x, `density` points per m² of spire, 2 cm noise
/// across the surface; `cone` false makes the "spire" a vertical cylinder of r = 1.25 m. Returns
/// the points and the true apex.
fn drum_and_spire(seed: u64, density: f64, lean_deg: f64, cone: bool) -> (Vec<[f64; 3]>, [f64; 3]) {
    use std::f64::consts::{PI, TAU};
    let mut g = Gen(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let mut pts = Vec::new();
    let mut push = |g: &mut Gen, p: [f64; 3], n: [f64; 3]| {
        let e = 0.02 * g.normal();
        pts.push([0, 1, 2].map(|k| p[k] + e * n[k]));
    };
    for _ in 0..(TAU * 3.0 * 15.0 * density * 0.3) as usize {
        let (t, z) = (g.f() * TAU, g.f() * 15.0);
        push(
            &mut g,
            [3.0 * t.cos(), 3.0 * t.sin(), z],
            [t.cos(), t.sin(), 0.0],
        );
    }
    for _ in 0..(PI * (9.0 - 1.25 * 1.25) * density) as usize {
        let t = g.f() * TAU;
        let r = (1.25f64.powi(2) + g.f() * (9.0 - 1.25f64.powi(2))).sqrt();
        push(&mut g, [r * t.cos(), r * t.sin(), 15.0], [0.0, 0.0, 1.0]);
    }
    let (k, lean) = (1.25 / 9.0, lean_deg.to_radians().tan());
    for _ in 0..(PI * 1.25 * 9.1 * density) as usize {
        let z = if cone {
            24.0 - g.f().sqrt() * 9.0
        } else {
            15.0 + 9.0 * g.f()
        };
        let t = g.f() * TAU;
        let r = if cone { k * (24.0 - z) } else { 1.25 };
        let n = if cone {
            [t.cos(), t.sin(), k]
        } else {
            [t.cos(), t.sin(), 0.0]
        };
        let len = dot(n, n).sqrt();
        let off = (z - 15.0) * lean;
        push(
            &mut g,
            [off + r * t.cos(), r * t.sin(), z],
            n.map(|c| c / len),
        );
    }
    (pts, [9.0 * lean, 0.0, 24.0])
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt()
}

#[test]
fn a_spire_leaning_3_degrees_has_its_apex_within_5_cm_and_its_lean_measured() {
    let base = HoughParams {
        base_z: Some(0.0),
        ..HoughParams::default()
    };
    for seed in [1, 2] {
        let (pts, want) = drum_and_spire(seed, 166.0, 3.0, true);
        let r = hough(&pts, &base).unwrap();
        let got = r.apex.expect("an apex");
        assert!(
            distance(got, want) < 0.05,
            "seed {seed}: {got:?} vs {want:?}"
        );
        let lean = r.axis_lean_deg.unwrap();
        assert!((lean - 3.0).abs() < 0.3, "seed {seed}: lean {lean}°");
    }
    // Upright, the lean measured is nil.
    let (pts, want) = drum_and_spire(3, 166.0, 0.0, true);
    let r = hough(&pts, &base).unwrap();
    assert!(distance(r.apex.unwrap(), want) < 0.05);
    assert!(r.axis_lean_deg.unwrap() < 0.3, "{:?}", r.axis_lean_deg);
}

#[test]
fn a_vertical_tower_has_no_apex_rather_than_one_far_above() {
    // Walls parallel to the axis meet nowhere: "no apex", not a point kilometres up.
    let (pts, _) = drum_and_spire(1, 166.0, 0.0, false);
    let r = hough(&pts, &HoughParams::default()).unwrap();
    assert!(r.apex.is_none(), "apex {:?}", r.apex);
    assert!(r.intact_height_m.is_none() && r.damage_percent.is_none());
    assert!(
        r.notes.iter().any(|n| n.starts_with("no apex")),
        "{:?}",
        r.notes
    );
}

#[test]
fn a_sparse_spire_widens_the_apex_band_and_says_so() {
    // A quarter of the default density: the top tenth holds too few points for flank lines.
    let (pts, want) = drum_and_spire(2, 40.0, 0.0, true);
    let r = hough(
        &pts,
        &HoughParams {
            base_z: Some(0.0),
            ..HoughParams::default()
        },
    )
    .unwrap();
    assert!(
        r.notes
            .iter()
            .any(|n| n.contains("widened to the top 20 %")),
        "{:?}",
        r.notes
    );
    assert!((r.apex_band_z - (r.top_z - 0.2 * r.measured_height_m)).abs() < 1e-9);
    let got = r.apex.expect("an apex");
    assert!(distance(got, want) < 0.1, "{got:?} vs {want:?}");
}
