//! `zedi synth`: counts, volumes, determinism and labels of synthetic scenes.

use std::path::Path;

use crate::util::*;
use zedi::stream::{for_each_chunk, StreamOptions};

fn synth(dir: &Path, name: &str, extra: &[&str]) -> serde_json::Value {
    let out = dir.join(name);
    let mut args = vec!["synth", "--quiet", "--json", "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let r = zedi(&args);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let truth: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let file: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.with_extension("truth.json")).unwrap()).unwrap();
    assert_eq!(truth, file, "stdout and the truth file agree");
    truth
}

/// Points with their classification, absolute.
fn labelled(path: &Path) -> Vec<([f64; 3], u8)> {
    let src = zedi::io::open(path).unwrap();
    let mut out = Vec::new();
    for_each_chunk(src.as_ref(), &StreamOptions::with_threads(2), |c| {
        out.extend((0..c.len()).map(|i| (c.absolute(i), c.classification[i])));
        Ok(())
    })
    .unwrap();
    out
}

#[test]
fn info_agrees_with_truth_and_volumes_are_analytic() {
    let dir = tempfile::tempdir().unwrap();
    let t = synth(dir.path(), "s.ply", &["--seed", "7", "--points", "300000"]);
    let info = zedi(&["info", "--json", dir.path().join("s.ply").to_str().unwrap()]);
    let info: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    assert_eq!(info["points"], t["points"]);
    assert_eq!(t["points"], 300_000);
    // The built-in profile: 1000 + 640 + 360 (terraces) + octagon + bell + spire, by hand.
    let k_oct = 2.0 * (2f64.sqrt() - 1.0);
    let pi4 = std::f64::consts::PI / 4.0;
    let want = 20.0 * 20.0 * 2.5
        + 16.0 * 16.0 * 2.5
        + 12.0 * 12.0 * 2.5
        + k_oct * 1.5 * (100.0 + 90.0 + 81.0) / 3.0
        + pi4 * 6.0 * (64.0 + 36.0 + 20.25) / 3.0
        + pi4 * 9.0 * 6.25 / 3.0;
    let intact = t["intact_volume_m3"].as_f64().unwrap();
    assert!((intact - want).abs() / want < 1e-9, "{intact} vs {want}");
    assert_eq!(t["damaged_volume_m3"].as_f64().unwrap(), 0.0);
    assert_eq!(t["damage_percent"].as_f64().unwrap(), 0.0);
    let counts = &t["counts"];
    let sum: u64 = [
        "monument",
        "ground",
        "vegetation",
        "building",
        "debris",
        "outlier",
    ]
    .iter()
    .map(|k| counts[k].as_u64().unwrap())
    .sum();
    assert_eq!(sum, 300_000);
}

#[test]
fn damage_percent_is_damaged_over_intact_and_labels_match_counts() {
    let dir = tempfile::tempdir().unwrap();
    let t = synth(
        dir.path(),
        "d.ply",
        &[
            "--seed",
            "3",
            "--points",
            "200000",
            "--damage",
            "spire:50%",
            "--damage",
            "corner:1:1.5",
        ],
    );
    let (intact, damaged, remaining) = (
        t["intact_volume_m3"].as_f64().unwrap(),
        t["damaged_volume_m3"].as_f64().unwrap(),
        t["remaining_volume_m3"].as_f64().unwrap(),
    );
    assert!(damaged > 0.0);
    assert!((remaining + damaged - intact).abs() < 1e-9);
    assert!((t["damage_percent"].as_f64().unwrap() - 100.0 * damaged / intact).abs() < 1e-12);
    let points = labelled(&dir.path().join("d.ply"));
    for (kind, label) in t["labels"].as_object().unwrap() {
        let n = points
            .iter()
            .filter(|p| u64::from(p.1) == label.as_u64().unwrap())
            .count() as u64;
        assert_eq!(n, t["counts"][kind].as_u64().unwrap(), "{kind}");
    }
    assert!(
        t["counts"]["debris"].as_u64().unwrap() > 0,
        "damage leaves debris"
    );
    // Nothing of the monument stands above the break (12 m), beyond the 2 cm noise.
    let base_z = t["base_center"][2].as_f64().unwrap();
    let label = t["labels"]["monument"].as_u64().unwrap() as u8;
    let top = points
        .iter()
        .filter(|p| p.1 == label)
        .map(|p| p.0[2] - base_z)
        .fold(f64::MIN, f64::max);
    assert!(top < 12.0 + 0.12 && top > 11.5, "monument top {top}");
    assert_eq!(t["remaining_height_m"].as_f64().unwrap(), 12.0);
}

#[test]
fn one_seed_gives_identical_bytes_whatever_the_threads() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, threads: &str, seed: &str| {
        let out = dir.path().join(name);
        let r = zedi(&[
            "synth",
            "--quiet",
            "--threads",
            threads,
            "--points",
            "150000",
            "--seed",
            seed,
            "--damage",
            "wedge:5:90",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
        ["ply", "truth.json", "profile.toml", "elevation.png"]
            .map(|ext| std::fs::read(out.with_extension(ext)).unwrap())
    };
    let a = run("a.ply", "1", "5");
    let b = run("b.ply", "2", "5");
    let c = run("c.ply", "2", "6");
    assert_eq!(a, b);
    assert_ne!(a[0], c[0]);
}

#[test]
fn ground_points_lie_on_the_true_tilted_plane() {
    let dir = tempfile::tempdir().unwrap();
    let t = synth(dir.path(), "g.ply", &["--seed", "11", "--points", "200000"]);
    let c = [0, 1, 2].map(|k| t["base_center"][k].as_f64().unwrap());
    let ground = t["labels"]["ground"].as_u64().unwrap() as u8;
    // Least-squares plane z = a x + b y + d on ground points near the monument (where the
    // bumps have not faded in), relative to the base centre.
    let near: Vec<[f64; 3]> = labelled(&dir.path().join("g.ply"))
        .into_iter()
        .filter(|p| p.1 == ground)
        .map(|p| [p.0[0] - c[0], p.0[1] - c[1], p.0[2] - c[2]])
        .filter(|p| p[0].hypot(p[1]) < 16.0)
        .collect();
    assert!(near.len() > 1000);
    let mut m = [[0.0; 3]; 3];
    let mut r = [0.0; 3];
    for p in &near {
        let v = [p[0], p[1], 1.0];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += v[i] * v[j];
            }
            r[i] += v[i] * p[2];
        }
    }
    let sol = solve3(m, r);
    let n = (1.0 + sol[0] * sol[0] + sol[1] * sol[1]).sqrt();
    let normal = [-sol[0] / n, -sol[1] / n, 1.0 / n];
    let want = [0, 1, 2].map(|k| t["ground_normal"][k].as_f64().unwrap());
    let cos = normal
        .iter()
        .zip(&want)
        .map(|(a, b)| a * b)
        .sum::<f64>()
        .min(1.0);
    assert!(
        cos.acos().to_degrees() < 0.05,
        "normal {normal:?} vs {want:?}"
    );
    assert!(
        sol[2].abs() < 0.01,
        "height 0 is the ground at the base centre: {}",
        sol[2]
    );
    let tilt = t["ground_tilt_deg"].as_f64().unwrap();
    assert!((1.0..=3.0).contains(&tilt));
}

fn solve3(m: [[f64; 3]; 3], r: [f64; 3]) -> [f64; 3] {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(m);
    [0, 1, 2].map(|k| {
        let mut mk = m;
        for i in 0..3 {
            mk[i][k] = r[i];
        }
        det(mk) / d
    })
}

#[test]
fn profile_files_in_both_forms() {
    let dir = tempfile::tempdir().unwrap();
    // A first scene gives a tier profile and its elevation drawing.
    let t = synth(dir.path(), "a.ply", &["--points", "20000"]);
    let tiers = dir.path().join("a.profile.toml");
    let t2 = synth(
        dir.path(),
        "b.las",
        &["--points", "20000", "--profile", tiers.to_str().unwrap()],
    );
    assert_eq!(t["intact_volume_m3"], t2["intact_volume_m3"]);
    std::fs::write(
        dir.path().join("drawn.toml"),
        "name = \"drawn\"\n[image]\npath = \"a.elevation.png\"\nheight_m = 24.0\nsections = [ { to_m = 7.5, shape = \"square\" }, { to_m = 9.0, shape = \"octagon\" }, { to_m = 24.0, shape = \"circle\" } ]\n",
    )
    .unwrap();
    let t3 = synth(
        dir.path(),
        "c.xyz",
        &[
            "--points",
            "20000",
            "--profile",
            dir.path().join("drawn.toml").to_str().unwrap(),
        ],
    );
    let (a, c) = (
        t["intact_volume_m3"].as_f64().unwrap(),
        t3["intact_volume_m3"].as_f64().unwrap(),
    );
    assert!((a - c).abs() / a < 0.01, "{a} vs {c}");
    for name in ["b.las", "c.xyz"] {
        let info = zedi(&["info", "--json", dir.path().join(name).to_str().unwrap()]);
        let v: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
        assert_eq!(v["points"], 20000, "{name}");
    }
}

#[test]
fn bad_synth_usage() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.ply");
    let o = out.to_str().unwrap();
    for (args, code, msg) in [
        (
            vec!["synth", "--out", o, "--damage", "spire:99"],
            2,
            "between 0 and the top",
        ),
        (
            vec!["synth", "--out", o, "--damage", "corner:1:5"],
            2,
            "undercut",
        ),
        (
            vec!["synth", "--out", o, "--format", "las"],
            2,
            "does not match",
        ),
        (
            vec!["synth", "--out", dir.path().join("noext").to_str().unwrap()],
            2,
            "extension",
        ),
        (vec!["synth", "--out", o, "--points", "0"], 2, "at least 1"),
        (
            vec!["synth", "--out", o, "--profile", "/nonexistent.toml"],
            1,
            "nonexistent.toml",
        ),
    ] {
        let r = zedi(&args);
        assert_eq!(r.status.code(), Some(code), "{args:?}: {}", stderr(&r));
        assert!(stderr(&r).contains(msg), "{args:?}: {}", stderr(&r));
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            0,
            "{args:?} left files"
        );
    }
    std::fs::write(dir.path().join("s.truth.json"), "{}").unwrap();
    let r = zedi(&["synth", "--out", o, "--points", "10"]);
    assert_eq!(r.status.code(), Some(1));
    assert!(stderr(&r).contains("already exists"));
}
