//! Issue 12: right on clouds zedi was not tuned on, or says it is not — other monument families
//! and densities with the defaults, holes in the scan, a verdict that catches a wrong reference,
//! the published mode reproduced exactly, and report.json's parameters as used.

use std::path::Path;

use crate::util::*;

/// `zedi run` on `scene` against `reference`: its exit code and report.json.
fn run(
    scene: &Path,
    reference: &Path,
    out: &Path,
    extra: &[&str],
) -> (Option<i32>, serde_json::Value) {
    let mut args = vec!["--quiet", "--force"];
    args.extend_from_slice(extra);
    let r = zedi_run(scene, reference, out, &args);
    let json = std::fs::read(out.join("report.json"))
        .map(|b| serde_json::from_slice(&b).unwrap())
        .unwrap_or_else(|_| panic!("no report: {}", stderr(&r)));
    (r.status.code(), json)
}

fn damage(r: &serde_json::Value) -> f64 {
    r["damage_percent"].as_f64().unwrap()
}

/// The codes of report.json's reasons.
fn codes(r: &serde_json::Value) -> Vec<&str> {
    r["reasons"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["code"].as_str().unwrap())
        .collect()
}

/// Intact monuments of the other families at 0.2 M points, with the defaults: `ok` and within
/// half a point (measured −0.23, +0.10, −0.02; −0.50, −0.69, −0.05 before sections narrower
/// than the lattice resolves were capped at their reference; the published distances read
/// 12–53 % missing on such scenes).
#[test]
fn other_families_at_0_2_m_points_within_half_a_point() {
    let d = tempfile::tempdir().unwrap();
    for (family, seed) in [("temple", "1"), ("stupa", "1"), ("bulbous", "1")] {
        let name = format!("{family}.ply");
        synth_scene(
            d.path(),
            &name,
            &["--family", family, "--seed", seed, "--points", "200000"],
        );
        let reference = d.path().join(format!("{family}.profile.toml"));
        let out = d.path().join(format!("r-{family}"));
        let (code, r) = run(&d.path().join(&name), &reference, &out, &[]);
        assert_eq!(code, Some(0), "{family}: {}", r["reasons"]);
        assert_eq!(r["status"], "ok");
        assert!(damage(&r).abs() <= 0.5, "{family}: {} %", damage(&r));
    }
}

/// Holes in the scan (30 patches of 1.2 m, the base hidden 1.5 m on one side) move the figure
/// by at most a point: missing evidence is not missing material.
#[test]
fn holes_in_the_scan_are_not_damage() {
    let d = tempfile::tempdir().unwrap();
    let base = ["--seed", "3", "--points", "600000", "--damage", "spire:70%"];
    let truth = synth_scene(d.path(), "s.ply", &base);
    let mut holed = base.to_vec();
    holed.extend(["--holes", "30:1.2", "--occlude", "1.5"]);
    synth_scene(d.path(), "h.ply", &holed);
    let want = truth["damage_percent"].as_f64().unwrap();
    let reference = d.path().join("s.profile.toml");
    let (_, whole) = run(
        &d.path().join("s.ply"),
        &reference,
        &d.path().join("rs"),
        &[],
    );
    // The figure is right; its interval is still too wide (the coarser lattice of the
    // uncertainty bridges worse: ±12 points here), so the run says `unreliable`, not `ok`.
    let (_, holes) = run(
        &d.path().join("h.ply"),
        &reference,
        &d.path().join("rh"),
        &[],
    );
    assert!(
        (damage(&holes) - want).abs() <= 1.0,
        "{} vs truth {want}",
        damage(&holes)
    );
    assert!((damage(&holes) - damage(&whole)).abs() <= 1.0);
    // Without the bridge, the open rings read as missing material.
    let (_, open) = run(
        &d.path().join("h.ply"),
        &reference,
        &d.path().join("ro"),
        &["--bridge", "0"],
    );
    assert!(damage(&open) > want + 5.0, "{}", damage(&open));
    // ... and the run says so: the open outlines are a reason, and the interval reaches down
    // towards the figure with their damage taken as holes (not all the way: slabs closed
    // into pockets without the bridge still read low).
    assert_eq!(open["status"], "unreliable");
    assert!(
        codes(&open).contains(&"open_outlines"),
        "{:?}",
        codes(&open)
    );
    let lo = open["damage_percent_interval"][0].as_f64().unwrap();
    assert!(lo < damage(&open) - 5.0, "interval from {lo}, truth {want}");
}

/// A temple measured against the pagoda's profile is not a figure to act on: exit 5, with the
/// misfit named.
#[test]
fn another_monument_against_the_pagoda_profile_is_unreliable() {
    let d = tempfile::tempdir().unwrap();
    synth_scene(d.path(), "p.ply", &["--points", "100000"]);
    synth_scene(
        d.path(),
        "t.ply",
        &["--family", "temple", "--seed", "4", "--points", "200000"],
    );
    let (code, r) = run(
        &d.path().join("t.ply"),
        &d.path().join("p.profile.toml"),
        &d.path().join("r"),
        &[],
    );
    assert_eq!(code, Some(5));
    assert_eq!(r["status"], "unreliable");
    assert!(codes(&r).contains(&"profile_misfit"), "{:?}", codes(&r));
    let [lo, hi] = [0, 1].map(|i| r["damage_percent_interval"][i].as_f64().unwrap());
    assert!((0.0..=100.0).contains(&lo) && (0.0..=100.0).contains(&hi));
}

/// `--params published` is the study's method: its values, no bridge, and the same figure as
/// those values given one by one.
#[test]
fn published_params_are_the_study_values() {
    let d = tempfile::tempdir().unwrap();
    synth_scene(d.path(), "s.ply", &["--seed", "5", "--points", "400000"]);
    let (scene, reference) = (d.path().join("s.ply"), d.path().join("s.profile.toml"));
    let (_, a) = run(
        &scene,
        &reference,
        &d.path().join("a"),
        &["--params", "published"],
    );
    let (_, b) = run(
        &scene,
        &reference,
        &d.path().join("b"),
        &[
            "--plane-distance",
            "0.2",
            "--cluster-distance",
            "0.17",
            "--sor-std-ratio",
            "1",
            "--bridge",
            "0",
        ],
    );
    assert_eq!(a["damage_percent"], b["damage_percent"]);
    assert_eq!(a["volume_m3"], b["volume_m3"]);
    let clean = &a["parameters"]["clean"];
    assert_eq!(clean["cluster_distance_m"], 0.17);
    assert_eq!(clean["plane"]["max_distance"], 0.2);
    assert_eq!(clean["sor_std_ratio"], 1.0);
    assert_eq!(a["lattice"]["bridge_m"], 0.0);
    for c in a["parameters_used"].as_array().unwrap().iter().take(3) {
        assert_eq!(c["from"], "published", "{c}");
    }
}

/// report.json's parameters are the ones the cleaning used, each with where it came from.
#[test]
fn report_parameters_are_the_ones_used() {
    let d = tempfile::tempdir().unwrap();
    synth_scene(d.path(), "s.ply", &["--seed", "5", "--points", "400000"]);
    let (_, r) = run(
        &d.path().join("s.ply"),
        &d.path().join("s.profile.toml"),
        &d.path().join("r"),
        &["--sor-std-ratio", "0.8"],
    );
    let used = r["parameters_used"].as_array().unwrap();
    let get = |name: &str| {
        used.iter()
            .find(|c| c["name"] == name)
            .unwrap_or_else(|| panic!("{name}"))
    };
    let clean = &r["parameters"]["clean"];
    assert_eq!(get("cluster_distance_m")["from"], "measured");
    assert_eq!(
        get("cluster_distance_m")["value"],
        clean["cluster_distance_m"]
    );
    assert_ne!(clean["cluster_distance_m"], 0.17);
    assert_eq!(
        get("plane_distance_m")["value"],
        clean["plane"]["max_distance"]
    );
    assert_eq!(get("sor_std_ratio")["from"], "given");
    assert_eq!(clean["sor_std_ratio"], 0.8);
    assert_eq!(r["parameters"]["requested_clean"]["sor_std_ratio"], 0.8);
    assert_eq!(get("cell_m")["value"], r["lattice"]["cell_m"]);
    assert_eq!(get("bridge_m")["value"], 3.0);
}
