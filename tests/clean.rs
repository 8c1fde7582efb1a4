//! `zedi clean` on synthetic scenes with known labels: what is kept, the plane, tile exactness,
//! and bad input.

use std::path::Path;

use crate::util::*;
use zedi::stream::{for_each_chunk, StreamOptions};

use crate::util::synth_scene as scene;

fn clean(input: &Path, out: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![input.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    zedi_json("clean", &args)
}

/// Labels (the synth's classification) of the points in a file.
fn labels(path: &Path) -> Vec<u8> {
    let src = zedi::io::open(path).unwrap();
    let mut out = Vec::new();
    for_each_chunk(src.as_ref(), &StreamOptions::with_threads(2), |c| {
        out.extend_from_slice(&c.classification);
        Ok(())
    })
    .unwrap();
    out
}

#[test]
fn the_monument_is_kept_and_little_else() {
    let dir = tempfile::tempdir().unwrap();
    for (seed, damage) in [("3", "spire:70%"), ("8", "corner:1:1.8:2,wedge:5:90:40")] {
        let t = scene(
            dir.path(),
            "s.ply",
            &[
                "--seed", seed, "--points", "1500000", "--damage", damage, "--force",
            ],
        );
        for extra in [
            &["--params", "published"][..],
            &[][..],
            &["--ground", "local"][..],
        ] {
            let report = clean(&dir.path().join("s.ply"), &dir.path().join("m.ply"), extra);
            let kept = labels(&dir.path().join("m.ply"));
            let seed = format!("{seed} {extra:?}");
            let monument = t["labels"]["monument"].as_u64().unwrap() as u8;
            let mon_kept = kept.iter().filter(|&&l| l == monument).count() as f64;
            let mon_total = t["counts"]["monument"].as_f64().unwrap();
            assert_eq!(report["points_kept"].as_u64().unwrap() as usize, kept.len());
            assert!(
                mon_kept / mon_total >= 0.98,
                "seed {seed}: kept {mon_kept} of {mon_total} monument points"
            );
            assert!(
                1.0 - mon_kept / kept.len() as f64 <= 0.01,
                "seed {seed}: {} of {} kept are not monument",
                kept.len() as f64 - mon_kept,
                kept.len()
            );
            // The plane's normal is within 0.5° of the true ground.
            let n: Vec<f64> = (0..3)
                .map(|k| report["plane"]["normal"][k].as_f64().unwrap())
                .collect();
            let w: Vec<f64> = (0..3)
                .map(|k| t["ground_normal"][k].as_f64().unwrap())
                .collect();
            let angle = n
                .iter()
                .zip(&w)
                .map(|(a, b)| a * b)
                .sum::<f64>()
                .min(1.0)
                .acos()
                .to_degrees();
            assert!(angle < 0.5, "seed {seed}: plane {angle}° from the truth");
            for key in [
                "points_in",
                "points_roi",
                "outliers",
                "ground",
                "clusters",
                "points_kept",
                "stages",
                "peak_rss_bytes",
                "params",
            ] {
                assert!(!report[key].is_null(), "{key}");
            }
            assert_eq!(report["points_in"], t["points"]);
            if extra == ["--params", "published"] {
                assert!(report["auto_params"].is_null());
                for c in report["choices"].as_array().unwrap() {
                    assert_eq!(c["from"], "published", "{c}");
                }
            } else {
                // What it chose, and why, one reason per choice.
                let a = &report["auto_params"];
                for key in [
                    "plane_distance_m",
                    "cluster_distance_m",
                    "sor_std_ratio",
                    "spacing_m",
                ] {
                    assert!(a[key].as_f64().unwrap() > 0.0, "{key}");
                }
                assert_eq!(a["why"].as_array().unwrap().len(), 4);
                assert_eq!(
                    report["params"]["cluster_distance_m"],
                    a["cluster_distance_m"]
                );
                assert_eq!(report["params"]["plane_distance_m"], a["plane_distance_m"]);
            }
        }
    }
}

#[test]
fn tiles_do_not_change_the_result() {
    let dir = tempfile::tempdir().unwrap();
    scene(
        dir.path(),
        "s.ply",
        &["--seed", "5", "--points", "400000", "--damage", "spire:60%"],
    );
    let input = dir.path().join("s.ply");
    let whole = clean(
        &input,
        &dir.path().join("a.las"),
        &["--tile", "10000", "--keep-classes"],
    );
    assert_eq!(whole["tiles"], 1);
    let reference = std::fs::read(dir.path().join("a.las")).unwrap();
    for tile in ["7", "3.3", "1.1"] {
        let r = clean(
            &input,
            &dir.path().join("b.las"),
            &["--tile", tile, "--keep-classes", "--threads", "2"],
        );
        assert!(r["tiles"].as_u64().unwrap() > 1);
        for key in ["outliers", "clusters", "points_kept", "ground"] {
            assert_eq!(r[key], whole[key], "tile {tile}: {key}");
        }
        // Every point's class, byte for byte.
        assert!(
            std::fs::read(dir.path().join("b.las")).unwrap() == reference,
            "tile {tile}: classes differ"
        );
    }
}

#[test]
fn bad_clean_input() {
    let dir = tempfile::tempdir().unwrap();
    let one = dir.path().join("one.xyz");
    std::fs::write(&one, "1 2 3\n").unwrap();
    let out = dir.path().join("o.ply");
    let run = |args: &[&str]| zedi(&[&["clean", "--force"], args].concat());
    // A single point: no plane, so no automatic ROI.
    let r = run(&[one.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(1), "{}", stderr(&r));
    assert!(stderr(&r).contains("ground plane"), "{}", stderr(&r));
    // An explicit ROI that selects nothing.
    scene(dir.path(), "s.ply", &["--points", "20000"]);
    let s = dir.path().join("s.ply");
    let r = run(&[
        s.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--roi",
        "0,1,0,1",
    ]);
    assert_eq!(r.status.code(), Some(1));
    assert!(stderr(&r).contains("selects no point"), "{}", stderr(&r));
    // Too little memory.
    let r = run(&[
        s.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--memory",
        "1M",
    ]);
    assert_eq!(r.status.code(), Some(1));
    assert!(stderr(&r).contains("--memory budget"), "{}", stderr(&r));
    // Usage.
    for bad in [
        vec!["--roi", "1,2,3"],
        vec!["--plane-reference", "0,0"],
        vec!["--memory", "lots"],
        vec!["--keep-classes"],
    ] {
        let mut args = vec![s.to_str().unwrap(), "--out", out.to_str().unwrap()];
        args.extend_from_slice(&bad);
        assert_eq!(run(&args).status.code(), Some(2), "{bad:?}");
    }
    assert!(!out.exists());
}

/// Issue 4: a budget too small for the candidates spills the tiles to disk, with the same class
/// for every point as in memory.
#[test]
fn spilled_tiles_give_the_same_classes() {
    let dir = tempfile::tempdir().unwrap();
    scene(
        dir.path(),
        "s.ply",
        &[
            "--seed",
            "6",
            "--points",
            "400000",
            "--damage",
            "corner:1:2:2",
        ],
    );
    let input = dir.path().join("s.ply");
    let las = |name: &str| dir.path().join(name);
    let big = clean(
        &input,
        &las("a.las"),
        &["--keep-classes", "--threads", "2", "--memory", "4G"],
    );
    assert_eq!(big["memory"]["spilled"], false);
    let reference = std::fs::read(las("a.las")).unwrap();
    for extra in [
        vec!["--memory", "64M"],
        vec!["--spill"],
        vec!["--spill", "--tile", "2.5"],
    ] {
        let mut args = vec!["--keep-classes", "--threads", "2"];
        args.extend_from_slice(&extra);
        let r = clean(&input, &las("b.las"), &args);
        assert_eq!(r["memory"]["spilled"], true, "{extra:?}");
        for key in ["outliers", "clusters", "points_kept", "ground"] {
            assert_eq!(r[key], big[key], "{extra:?}: {key}");
        }
        assert!(
            std::fs::read(las("b.las")).unwrap() == reference,
            "{extra:?}: classes differ"
        );
    }
}

/// Radius outliers on the command line: the same points whatever the tiles, and fewer kept.
#[test]
fn radius_outliers_are_exact_across_tiles() {
    let dir = tempfile::tempdir().unwrap();
    scene(dir.path(), "s.ply", &["--seed", "2", "--points", "300000"]);
    let input = dir.path().join("s.ply");
    let plain = clean(&input, &dir.path().join("p.ply"), &[]);
    assert_eq!(plain["radius_outliers"], 0);
    let whole = clean(
        &input,
        &dir.path().join("a.las"),
        &[
            "--keep-classes",
            "--tile",
            "10000",
            "--radius-outliers",
            "0.08,4",
        ],
    );
    let removed = whole["radius_outliers"].as_u64().unwrap();
    assert!(removed > 0);
    assert_eq!(
        whole["outliers"].as_u64().unwrap(),
        plain["outliers"].as_u64().unwrap() + removed
    );
    let reference = std::fs::read(dir.path().join("a.las")).unwrap();
    for tile in ["3.3", "1.1"] {
        let r = clean(
            &input,
            &dir.path().join("b.las"),
            &[
                "--keep-classes",
                "--tile",
                tile,
                "--radius-outliers",
                "0.08,4",
            ],
        );
        assert_eq!(
            r["radius_outliers"], whole["radius_outliers"],
            "tile {tile}"
        );
        assert!(
            std::fs::read(dir.path().join("b.las")).unwrap() == reference,
            "tile {tile}: classes differ"
        );
    }
    let r = zedi(&[
        "clean",
        input.to_str().unwrap(),
        "--out",
        dir.path().join("c.ply").to_str().unwrap(),
        "--radius-outliers",
        "0.1",
    ]);
    assert_eq!(r.status.code(), Some(2));
}
