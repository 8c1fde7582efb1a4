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
        (
            vec!["synth", "--out", o, "--points", "0"],
            2,
            "--points must be a number from 1",
        ),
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

/// FNV-1a 64 of a file: a fixed fingerprint of its bytes.
fn fingerprint(path: &Path) -> u64 {
    std::fs::read(path)
        .unwrap()
        .iter()
        .fold(0xcbf2_9ce4_8422_2325, |h, &b| {
            (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
        })
}

#[test]
fn the_default_pagoda_cloud_is_unchanged_by_the_families_and_capture_options() {
    // The bytes `zedi synth --points 200000 --seed 7` wrote before families, holes, occlusion,
    // wall share, noise and neighbours existed.
    let dir = tempfile::tempdir().unwrap();
    let t = synth(dir.path(), "a.ply", &["--seed", "7", "--points", "200000"]);
    assert_eq!(
        fingerprint(&dir.path().join("a.ply")),
        0x234f_8df7_390a_5e5b
    );
    assert_eq!(t["family"]["name"], "pagoda");
    assert_eq!(t["wall_share"], 1.0);
    assert_eq!(t["noise_sigma_m"], 0.02);
    for k in ["holes", "occlusion", "neighbour"] {
        assert!(t[k].is_null(), "{k}");
    }
}

/// The monument's points of a scene in its own frame: (u, v) along the faces, z from the base.
fn monument_frame(dir: &Path, name: &str, t: &serde_json::Value) -> Vec<[f64; 3]> {
    own_frame(dir, name, t, "monument")
}

/// Points of label `kind` in the monument's frame.
fn own_frame(dir: &Path, name: &str, t: &serde_json::Value, kind: &str) -> Vec<[f64; 3]> {
    let c = [0, 1, 2].map(|k| t["base_center"][k].as_f64().unwrap());
    let yaw = t["yaw_deg"].as_f64().unwrap().to_radians();
    let label = t["labels"][kind].as_u64().unwrap() as u8;
    labelled(&dir.join(name))
        .into_iter()
        .filter(|p| p.1 == label)
        .map(|(p, _)| {
            let (x, y) = (p[0] - c[0], p[1] - c[1]);
            let (s, co) = yaw.sin_cos();
            [co * x + s * y, -s * x + co * y, p[2] - c[2]]
        })
        .collect()
}

#[test]
fn each_family_draws_its_sizes_and_its_profile_is_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    for (family, w, h) in [
        ("stupa", 20.0..32.0, 22.0..32.0),
        ("temple", 12.0..18.0, 10.0..40.0),
        ("bulbous", 10.0..18.0, 8.0..40.0),
    ] {
        let mut sizes = Vec::new();
        for seed in ["1", "2"] {
            let name = format!("{family}{seed}.ply");
            let t = synth(
                dir.path(),
                &name,
                &["--family", family, "--seed", seed, "--points", "20000"],
            );
            let f = &t["family"];
            assert_eq!(f["name"], family);
            let (width, height) = (
                f["width_m"].as_f64().unwrap(),
                f["height_m"].as_f64().unwrap(),
            );
            assert!(
                w.contains(&width) && h.contains(&height),
                "{family}: {width} × {height}"
            );
            assert_eq!(t["height_m"].as_f64().unwrap(), height);
            let profile = zedi::profile::Profile::load(
                &dir.path().join(format!("{family}{seed}.profile.toml")),
            )
            .unwrap();
            let intact = t["intact_volume_m3"].as_f64().unwrap();
            assert!(
                (profile.volume() - intact).abs() < 1e-9 * intact,
                "{family}"
            );
            let tiers: f64 = t["tiers"]
                .as_array()
                .unwrap()
                .iter()
                .map(|t| t["intact_m3"].as_f64().unwrap())
                .sum();
            assert!((tiers - intact).abs() < 1e-9 * intact);
            sizes.push((width, height));
        }
        assert_ne!(sizes[0], sizes[1], "{family}: sizes follow the seed");
    }
}

/// The scene `base` without and with `extra` (capture options): the truths, after checking that
/// the option left the truth volumes as they were.
fn without_and_with(
    dir: &Path,
    base: &[&str],
    extra: &[&str],
) -> (serde_json::Value, serde_json::Value) {
    let plain = synth(dir, "plain.ply", base);
    let t = synth(dir, "with.ply", &[base, extra].concat());
    for k in [
        "intact_volume_m3",
        "remaining_volume_m3",
        "damage_percent",
        "tiers",
    ] {
        assert_eq!(plain[k], t[k], "{extra:?}: {k}");
    }
    (plain, t)
}

#[test]
fn holes_remove_their_share_of_monument_points_and_leave_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let base = ["--family", "stupa", "--seed", "3", "--points", "300000"];
    let (plain, holed) = without_and_with(dir.path(), &base, &["--holes", "30:1.2"]);
    let h = &holed["holes"];
    assert_eq!(h["patches"], 30);
    assert!(
        h["on_edges"].as_u64().unwrap() >= 1,
        "some holes sit on corners"
    );
    let share = h["monument_points_removed_share"].as_f64().unwrap();
    // 30 disks of 1.2 m on ~1 500 m² of surface: about 9 %, less where they overlap or hang
    // over an edge, more on the sparser walls' neighbours.
    assert!((0.04..0.2).contains(&share), "{share}");
    // The monument loses that share against the ground, whose area did not change.
    let ratio = |t: &serde_json::Value| {
        t["counts"]["monument"].as_f64().unwrap() / t["counts"]["ground"].as_f64().unwrap()
    };
    let kept = ratio(&holed) / ratio(&plain);
    assert!(
        (kept - (1.0 - share)).abs() < 0.02,
        "kept {kept} vs 1 − {share}"
    );
    assert_eq!(
        monument_frame(dir.path(), "with.ply", &holed).len() as u64,
        holed["counts"]["monument"]
    );
}

#[test]
fn occlusion_leaves_no_monument_point_low_in_the_hidden_sector() {
    let dir = tempfile::tempdir().unwrap();
    let base = ["--family", "temple", "--seed", "2", "--points", "300000"];
    let (_, t) = without_and_with(dir.path(), &base, &["--occlude", "2"]);
    let o = &t["occlusion"];
    let (from, to) = (
        o["azimuth_from_deg"].as_f64().unwrap(),
        o["azimuth_to_deg"].as_f64().unwrap(),
    );
    assert!((90.0..=150.0).contains(&(to - from)), "{from} → {to}");
    assert_eq!(o["height_m"], 2.0);
    let share = o["monument_points_removed_share"].as_f64().unwrap();
    assert!(share > 0.01 && share < 0.2, "{share}");
    let c = [0, 1].map(|k| t["base_center"][k].as_f64().unwrap());
    let base_z = t["base_center"][2].as_f64().unwrap();
    let label = t["labels"]["monument"].as_u64().unwrap() as u8;
    let (mut hidden, mut low_elsewhere) = (0, 0);
    for (p, l) in labelled(&dir.path().join("with.ply")) {
        if l != label || p[2] - base_z > 2.0 - 0.1 {
            continue;
        }
        let az = (p[1] - c[1]).atan2(p[0] - c[0]).to_degrees();
        let inside =
            |margin: f64| (az - from - margin).rem_euclid(360.0) <= to - from - 2.0 * margin;
        if inside(2.0) {
            hidden += 1;
        } else if !inside(-2.0) {
            low_elsewhere += 1;
        }
    }
    assert_eq!(hidden, 0, "monument points below 2 m in the hidden sector");
    assert!(
        low_elsewhere > 1000,
        "the base is seen elsewhere: {low_elsewhere}"
    );
}

#[test]
fn wall_share_thins_the_walls_against_the_roofs() {
    let dir = tempfile::tempdir().unwrap();
    // Bottom terrace of the built-in pagoda: walls 20 m wide and 2.5 m high, its roof the ring
    // between the 20 m and 16 m squares at 2.5 m.
    let walls_per_roof = |name: &str, extra: &[&str]| {
        let t = synth(
            dir.path(),
            name,
            &[&["--seed", "5", "--points", "300000"][..], extra].concat(),
        );
        let pts = monument_frame(dir.path(), name, &t);
        let ring = |p: &[f64; 3]| p[0].abs().max(p[1].abs());
        let walls = pts
            .iter()
            .filter(|p| p[2] > 0.4 && p[2] < 2.2 && ring(p) > 9.9)
            .count() as f64;
        let roofs = pts
            .iter()
            .filter(|p| (p[2] - 2.5).abs() < 0.1 && ring(p) > 8.3 && ring(p) < 9.7)
            .count() as f64;
        assert!(walls > 500.0 && roofs > 500.0, "{walls} {roofs}");
        (walls / roofs, t)
    };
    let (even, _) = walls_per_roof("e.ply", &[]);
    let (nadir, t) = walls_per_roof("n.ply", &["--wall-share", "0.25"]);
    assert_eq!(t["wall_share"], 0.25);
    let got = nadir / even;
    assert!(
        (got - 0.25).abs() < 0.03,
        "walls/roofs fell to {got} of even, not 0.25"
    );
}

#[test]
fn the_neighbour_stands_apart_and_is_not_the_monument() {
    let dir = tempfile::tempdir().unwrap();
    let base = [
        "--family", "bulbous", "--seed", "4", "--points", "300000", "--damage", "random",
    ];
    let (_, t) = without_and_with(dir.path(), &base, &["--neighbour"]);
    let nb = &t["neighbour"];
    let (gap, height) = (
        nb["gap_m"].as_f64().unwrap(),
        nb["height_m"].as_f64().unwrap(),
    );
    assert!(
        (1.0..=3.0).contains(&gap) && (3.0..=6.0).contains(&height),
        "{nb}"
    );
    assert_eq!(nb["label"], t["labels"]["neighbour"]);
    let pts = own_frame(dir.path(), "with.ply", &t, "neighbour");
    assert_eq!(pts.len() as u64, t["counts"]["neighbour"].as_u64().unwrap());
    assert!(pts.len() > 200);
    // Its nearest point to the footprint (a square of the plinth's width) is `gap` away.
    let half = t["family"]["base_width_m"].as_f64().unwrap() / 2.0;
    let nearest = pts
        .iter()
        .map(|p| p[0].abs().max(p[1].abs()) - half)
        .fold(f64::MAX, f64::min);
    assert!(
        (nearest - gap).abs() < 0.15,
        "nearest {nearest} vs gap {gap}"
    );
    let top = pts.iter().map(|p| p[2]).fold(f64::MIN, f64::max);
    assert!(top < height + 1.0, "{top}");
}

#[test]
fn random_damage_suits_every_family_and_mosaics_mix_families() {
    let dir = tempfile::tempdir().unwrap();
    let mut damaged = 0;
    for family in ["pagoda", "stupa", "temple", "bulbous"] {
        for seed in 1..=4 {
            let s = seed.to_string();
            let name = format!("{family}{seed}.ply");
            let t = synth(
                dir.path(),
                &name,
                &[
                    "--family", family, "--seed", &s, "--points", "5000", "--damage", "random",
                ],
            );
            let d = t["damage_percent"].as_f64().unwrap();
            assert!((0.0..=30.5).contains(&d), "{family} {seed}: {d} %");
            damaged += usize::from(d > 0.0);
        }
    }
    assert!(damaged >= 10, "{damaged} of 16 damaged");
    let out = dir.path().join("m.ply");
    let r = zedi(&[
        "synth",
        "--quiet",
        "--sites",
        "4",
        "--family",
        "mixed",
        "--points",
        "20000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let truth: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("m.truth.json")).unwrap()).unwrap();
    let names: Vec<&str> = truth["sites"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["family"]["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["pagoda", "stupa", "temple", "bulbous"]);
}

#[test]
fn bad_capture_options_are_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.ply");
    let o = out.to_str().unwrap();
    for (extra, msg) in [
        (vec!["--holes", "0:1"], "--holes"),
        (vec!["--holes", "1001:1"], "--holes"),
        (vec!["--holes", "5:10.5"], "--holes"),
        (vec!["--occlude", "6"], "--occlude"),
        (vec!["--wall-share", "0.01"], "--wall-share"),
        (vec!["--noise", "0.2"], "--noise"),
        (vec!["--family", "mixed"], "--sites"),
        (
            vec!["--family", "temple", "--damage", "wedge:1:90"],
            "circle tiers",
        ),
        (
            vec!["--family", "stupa", "--damage", "corner:4:1"],
            "square tiers",
        ),
    ] {
        let mut args = vec!["synth", "--out", o, "--points", "1000"];
        args.extend(&extra);
        let r = zedi(&args);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {}", stderr(&r));
        assert!(stderr(&r).contains(msg), "{args:?}: {}", stderr(&r));
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            0,
            "{args:?}"
        );
    }
    let t = synth(dir.path(), "z.ply", &["--points", "20000", "--noise", "0"]);
    assert_eq!(t["noise_sigma_m"], 0.0);
}
