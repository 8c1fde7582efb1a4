//! `zedi run` and `zedi demo` on synthetic scenes with known damage: the accuracy the issue asks
//! for, the report files, overrides and bad input.

use std::path::Path;

use crate::util::*;

fn synth(
    dir: &Path,
    name: &str,
    seed: &str,
    damage: Option<&str>,
    points: &str,
) -> serde_json::Value {
    let out = dir.join(name);
    let mut args = vec![
        "--seed",
        seed,
        "--points",
        points,
        "--out",
        out.to_str().unwrap(),
    ];
    if let Some(d) = damage {
        args.extend(["--damage", d]);
    }
    zedi_json("synth", &args)
}

fn run(scene: &Path, reference: &Path, out: &Path, extra: &[&str]) -> serde_json::Value {
    let mut all = vec!["--quiet", "--json", "--force"];
    all.extend_from_slice(extra);
    let r = zedi_run(scene, reference, out, &all);
    assert_eq!(r.status.code(), Some(0), "{all:?}: {}", stderr(&r));
    serde_json::from_slice(&r.stdout).unwrap()
}

/// 0 %, ~5 %, ~15 % and ~35 % damage of different kinds: the estimate within 1 point of the
/// truth (0.5 on the intact one) and the truth inside the interval.
#[test]
fn damage_within_a_point_of_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("21", None),
        ("22", Some("spire:45%,corner:1:2:1")),
        ("23", Some("spire:31%,corner:2:1.8:4")),
        ("24", Some("spire:19%,corner:1:2:2")),
    ];
    for (seed, damage) in cases {
        let truth = synth(dir.path(), "s.ply", seed, damage, "1500000");
        let r = run(
            &dir.path().join("s.ply"),
            &dir.path().join("s.profile.toml"),
            &dir.path().join("r"),
            &[],
        );
        let (t, d) = (
            truth["damage_percent"].as_f64().unwrap(),
            r["damage_percent"].as_f64().unwrap(),
        );
        let limit = if damage.is_none() { 0.5 } else { 1.0 };
        assert!(
            (d - t).abs() <= limit,
            "{damage:?}: estimate {d} vs truth {t}"
        );
        let lo = r["damage_percent_interval"][0].as_f64().unwrap();
        let hi = r["damage_percent_interval"][1].as_f64().unwrap();
        assert!(
            lo <= t && t <= hi,
            "{damage:?}: truth {t} outside [{lo}, {hi}]"
        );
        let vref = r["reference_volume_m3"].as_f64().unwrap();
        let want = truth["intact_volume_m3"].as_f64().unwrap();
        assert!(
            (vref - want).abs() < 1e-6 * want,
            "reference {vref} vs {want}"
        );
        // The placement found the monument where synth put it.
        let c = &truth["base_center"];
        let pl = &r["placement"];
        for a in 0..2 {
            let e = pl["center"][a].as_f64().unwrap() - c[a].as_f64().unwrap();
            assert!(e.abs() < 0.05, "{damage:?}: centre off by {e}");
        }
        let yaw = truth["yaw_deg"].as_f64().unwrap().rem_euclid(90.0);
        let got = pl["yaw_deg"].as_f64().unwrap();
        let dyaw = ((got - yaw + 45.0).rem_euclid(90.0) - 45.0).abs();
        assert!(dyaw < 0.5, "{damage:?}: yaw {got} vs {yaw}");
    }
}

#[test]
fn the_report_has_its_files_and_keys() {
    let dir = tempfile::tempdir().unwrap();
    synth(dir.path(), "s.ply", "5", Some("spire:50%"), "1200000");
    let out = dir.path().join("report");
    let r = run(
        &dir.path().join("s.ply"),
        &dir.path().join("s.profile.toml"),
        &out,
        &["--keep-cloud"],
    );
    for key in [
        "damage_percent",
        "damage_percent_interval",
        "volume_m3",
        "reference_volume_m3",
        "damaged_volume_m3",
        "height_m",
        "points",
        "plane",
        "stages",
        "peak_rss_bytes",
        "tiers",
        "zedi_version",
        "parameters",
    ] {
        assert!(r.get(key).is_some(), "report.json lacks {key}");
    }
    for key in ["input", "roi", "denoised", "ground", "structure"] {
        assert!(r["points"][key].as_u64().is_some(), "points.{key}");
    }
    for key in ["normal", "offset", "inliers"] {
        assert!(r["plane"].get(key).is_some(), "plane.{key}");
    }
    let v = r["volume_m3"].as_f64().unwrap() + r["damaged_volume_m3"].as_f64().unwrap();
    assert!((v - r["reference_volume_m3"].as_f64().unwrap()).abs() < 1e-6);
    assert_eq!(r["tiers"].as_array().unwrap().len(), 6);
    let on_disk: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(on_disk["damage_percent"], r["damage_percent"]);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("data:image/png;base64,"));
    crate::report::assert_no_network(&html);
    let csv = std::fs::read_to_string(out.join("slices.csv")).unwrap();
    let mut lines = csv.lines();
    assert!(lines
        .next()
        .unwrap()
        .starts_with("from_m,to_m,reference_area_m2"));
    assert!(lines.count() > 50);
    // The kept cloud reads back with the monument's points.
    let kept = zedi(&[
        "info",
        "--json",
        "--quiet",
        out.join("monument.ply").to_str().unwrap(),
    ]);
    let info: serde_json::Value = serde_json::from_slice(&kept.stdout).unwrap();
    assert_eq!(info["points"], r["points"]["structure"]);
    // Without --force the report is not replaced.
    let again = zedi(&[
        "run",
        dir.path().join("s.ply").to_str().unwrap(),
        "--reference",
        dir.path().join("s.profile.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(again.status.code(), Some(1));
    assert!(stderr(&again).contains("--force"), "{}", stderr(&again));
}

#[test]
fn overrides_are_used_and_reported() {
    let dir = tempfile::tempdir().unwrap();
    let t = synth(dir.path(), "s.ply", "6", None, "1200000");
    let c = &t["base_center"];
    let center = format!("{},{}", c[0], c[1]);
    let yaw = t["yaw_deg"].as_f64().unwrap().to_string();
    let base = c[2].as_f64().unwrap().to_string();
    let r = run(
        &dir.path().join("s.ply"),
        &dir.path().join("s.profile.toml"),
        &dir.path().join("r"),
        &[
            "--center", &center, "--yaw", &yaw, "--base-z", &base, "--hough",
        ],
    );
    let pl = &r["placement"];
    assert_eq!(pl["how"]["center"], "given");
    assert_eq!(pl["how"]["yaw_deg"], "given");
    assert_eq!(pl["how"]["base_z"], "given");
    assert!((pl["base_z"].as_f64().unwrap() - c[2].as_f64().unwrap()).abs() < 1e-9);
    assert!(r["damage_percent"].as_f64().unwrap().abs() < 1.0);
    // The Hough baseline beside it: the intact spire's height within 3 %, both timed.
    let h = r["hough"]["intact_height_m"].as_f64().expect("an apex");
    assert!((h - 24.0).abs() < 0.72, "intact height {h}");
    let methods: Vec<&str> = r["methods"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["method"].as_str().unwrap())
        .collect();
    assert_eq!(methods, ["slices", "pixel_fill", "rectangle", "hough"]);
    assert!(r["methods"][3]["seconds"].as_f64().unwrap() > 0.0);
}

#[test]
fn demo_prints_the_estimate_and_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let out = zedi(&[
        "demo",
        "--quiet",
        "--points",
        "1200000",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    let number = |label: &str| -> f64 {
        let at = text
            .find(label)
            .unwrap_or_else(|| panic!("no '{label}' in {text}"))
            + label.len();
        text[at..]
            .split_whitespace()
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    let (est, truth) = (number("estimated damage "), number("true damage "));
    assert!((est - truth).abs() < 1.0, "{text}");
    assert!(dir.path().join("report/report.html").exists());
}

#[test]
fn bad_runs_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    synth(dir.path(), "s.ply", "2", None, "200000");
    let scene = dir.path().join("s.ply");
    let s = scene.to_str().unwrap();
    let out = dir.path().join("r");
    let o = out.to_str().unwrap();
    // A missing reference.
    let r = zedi(&["run", s, "--reference", "/nonexistent/p.toml", "--out", o]);
    assert_eq!(r.status.code(), Some(1));
    assert!(stderr(&r).contains("/nonexistent/p.toml"), "{}", stderr(&r));
    // A reference that is not a profile.
    let (_d, bad) = file("bad.toml", b"name = 3\n");
    let r = zedi(&["run", s, "--reference", bad.to_str().unwrap(), "--out", o]);
    assert_eq!(r.status.code(), Some(1));
    assert!(stderr(&r).contains("bad.toml"), "{}", stderr(&r));
    // Bad option values are usage errors.
    let reference = dir.path().join("s.profile.toml");
    let p = reference.to_str().unwrap();
    for extra in [
        ["--center", "1,2,3"],
        ["--tolerance", "-1"],
        ["--slice", "0"],
    ] {
        let mut args = vec!["run", s, "--reference", p, "--out", o];
        args.extend(extra);
        let r = zedi(&args);
        assert_eq!(r.status.code(), Some(2), "{extra:?}: {}", stderr(&r));
    }
    // An ROI that selects nothing.
    let r = zedi(&["run", s, "--reference", p, "--out", o, "--roi", "0,1,0,1"]);
    assert_eq!(r.status.code(), Some(1), "{}", stderr(&r));
    assert!(stderr(&r).lines().count() == 1, "{}", stderr(&r));
    // Nothing half-written.
    assert!(!out.join("report.json").exists());
}

/// The reference given as an elevation drawing (the published method's input) gives the same
/// damage as the tier profile it was drawn from.
#[test]
fn an_elevation_drawing_is_a_reference() {
    let dir = tempfile::tempdir().unwrap();
    let truth = synth(dir.path(), "s.ply", "9", Some("spire:40%"), "1200000");
    std::fs::write(
        dir.path().join("drawing.toml"),
        "name = \"from the drawing\"\n[image]\npath = \"s.elevation.png\"\nheight_m = 24.0\n\
         sections = [ { to_m = 7.5, shape = \"square\" }, { to_m = 9.0, shape = \"octagon\" }, \
         { to_m = 24.0, shape = \"circle\" } ]\n",
    )
    .unwrap();
    let r = run(
        &dir.path().join("s.ply"),
        &dir.path().join("drawing.toml"),
        &dir.path().join("r"),
        &[],
    );
    let (t, d) = (
        truth["damage_percent"].as_f64().unwrap(),
        r["damage_percent"].as_f64().unwrap(),
    );
    assert!((d - t).abs() <= 1.0, "estimate {d} vs truth {t}");
}

/// A site of a mosaic measured through an explicit ROI box: its ground is fitted inside the box
/// (each synthetic site has its own ground height and tilt), not the whole mosaic's.
#[test]
fn an_roi_box_on_a_mosaic_fits_its_own_ground() {
    let dir = tempfile::tempdir().unwrap();
    let mosaic = dir.path().join("m.ply");
    let r = zedi(&[
        "synth",
        "--quiet",
        "--sites",
        "2",
        "--points",
        "2400000",
        "--out",
        mosaic.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let truth: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("m.truth.json")).unwrap()).unwrap();
    let catalog = std::fs::read_to_string(dir.path().join("m.sites.toml")).unwrap();
    let sites: toml::Value = toml::from_str(&catalog).unwrap();
    for (i, site) in sites["site"].as_array().unwrap().iter().enumerate() {
        let c = site["center"].as_array().unwrap();
        let (x, y) = (c[0].as_float().unwrap(), c[1].as_float().unwrap());
        let roi = format!("{},{},{},{}", x - 40.0, x + 40.0, y - 40.0, y + 40.0);
        let reference = dir.path().join(site["reference"].as_str().unwrap());
        let r = run(&mosaic, &reference, &dir.path().join("r"), &["--roi", &roi]);
        let want = truth["sites"][i]["damage_percent"].as_f64().unwrap();
        let got = r["damage_percent"].as_f64().unwrap();
        assert!((got - want).abs() <= 1.0, "site {i}: {got} vs {want}");
    }
}

/// The input is decoded twice whatever the options (issue 14): the cleaning's two passes; the
/// volume, the Hough baseline and the monument's cloud read what the cleaning kept, in memory
/// or spilled beside the report, and give the same figures either way.
#[test]
fn the_input_is_decoded_twice() {
    let dir = tempfile::tempdir().unwrap();
    synth(dir.path(), "s.ply", "8", Some("spire:40%"), "300000");
    let scene = dir.path().join("s.ply");
    let reference = dir.path().join("s.profile.toml");
    let mut figures = Vec::new();
    for extra in [
        &[][..],
        &["--hough", "--keep-cloud"][..],
        &["--hough", "--keep-cloud", "--spill"][..],
    ] {
        let out = dir.path().join(format!("r{}", figures.len()));
        let r = run(&scene, &reference, &out, extra);
        let input = r["points"]["input"].as_u64().unwrap();
        assert_eq!(input, 300_000);
        let stages = r["stages"].as_array().unwrap();
        let decoded: Vec<(&str, u64)> = stages
            .iter()
            .map(|s| {
                (
                    s["name"].as_str().unwrap(),
                    s["points_decoded"].as_u64().unwrap(),
                )
            })
            .filter(|(_, n)| *n > 0)
            .collect();
        assert_eq!(
            decoded,
            [("bounds+sample", input), ("roi+ground", input)],
            "{extra:?}"
        );
        if extra.contains(&"--keep-cloud") {
            let names: Vec<&str> = stages.iter().map(|s| s["name"].as_str().unwrap()).collect();
            assert!(names.contains(&"hough") && names.contains(&"write cloud"));
            let o = zedi(&[
                "info",
                "--json",
                "--quiet",
                out.join("monument.ply").to_str().unwrap(),
            ]);
            let info: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            assert_eq!(info["points"], r["points"]["structure"], "{extra:?}");
        }
        // Nothing spilled is left beside the report.
        let mut files: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        files.sort();
        files.retain(|f| f != "monument.ply");
        assert_eq!(files, ["report.html", "report.json", "slices.csv"]);
        figures.push((
            r["damage_percent"].as_f64().unwrap(),
            r["volume_m3"].as_f64().unwrap(),
            r["hough"]["damage_percent"].as_f64(),
        ));
    }
    assert_eq!(figures[0].0, figures[1].0);
    assert_eq!(figures[0].1, figures[1].1);
    assert_eq!(figures[1], figures[2], "spilled and in memory");
}

/// The names in `dir`, sorted.
fn names_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The stages that decoded points of the input, and those that read points from a spill.
fn reads(r: &serde_json::Value) -> [Vec<(String, u64)>; 2] {
    ["points_decoded", "points_from_spill"].map(|k| {
        r["stages"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| {
                (
                    s["name"].as_str().unwrap().to_string(),
                    s[k].as_u64().unwrap(),
                )
            })
            .filter(|(_, n)| *n > 0)
            .collect()
    })
}

/// A 300 000-point scene as LAS and as LAZ (the same coordinates), with its reference.
fn las_and_laz(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf, std::path::PathBuf) {
    synth(dir, "s.ply", "8", Some("spire:40%"), "300000");
    let [las, laz] = ["s.las", "s.laz"].map(|n| dir.join(n));
    for to in [&las, &laz] {
        let r = zedi(&[
            "--quiet",
            "convert",
            dir.join("s.ply").to_str().unwrap(),
            to.to_str().unwrap(),
        ]);
        assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    }
    (las, laz, dir.join("s.profile.toml"))
}

/// Issue 14: a LAZ input is decoded once. Pass 1 spills the points it decoded into the output
/// folder and pass 2 reads them back; the figure, its interval and slices.csv are those of the
/// same cloud as LAS (decoded twice), byte for byte, with the monument's cloud, the Hough
/// baseline and spilled tiles too; and no spill is left beside the report.
#[test]
fn a_laz_input_is_decoded_once() {
    let dir = tempfile::tempdir().unwrap();
    let (las, laz, reference) = las_and_laz(dir.path());
    for extra in [&[][..], &["--hough", "--keep-cloud", "--spill"][..]] {
        let mut seen = Vec::new();
        for input in [&las, &laz] {
            let out = dir.path().join(format!("r{}-{}", extra.len(), seen.len()));
            let r = run(input, &reference, &out, extra);
            let n = r["points"]["input"].as_u64().unwrap();
            let pass = |s: &str| vec![(s.to_string(), n)];
            let want = if input == &laz {
                [pass("bounds+sample"), pass("roi+ground")]
            } else {
                [[pass("bounds+sample"), pass("roi+ground")].concat(), vec![]]
            };
            assert_eq!(reads(&r), want, "{input:?} {extra:?}");
            let mut files = names_in(&out);
            files.retain(|f| f != "monument.ply");
            assert_eq!(
                files,
                ["report.html", "report.json", "slices.csv"],
                "{extra:?}"
            );
            let csv = std::fs::read(out.join("slices.csv")).unwrap();
            seen.push((
                r["damage_percent"].clone(),
                r["damage_percent_interval"].clone(),
                csv,
            ));
            seen.push((r["points"].clone(), r["hough"].clone(), vec![]));
        }
        assert!(seen[0] == seen[2], "LAS and LAZ: {extra:?}");
        assert_eq!(seen[1].0, seen[3].0, "{extra:?}");
        assert_eq!(seen[1].1["damage_percent"], seen[3].1["damage_percent"]);
    }
}

/// Issue 14: a run that fails after its spill was written (an ROI box holding no point) leaves
/// nothing in the output folder; and one whose spill cannot be written (here a file size limit,
/// as a full disk) warns naming the folder, decodes the input again and gives the same figure.
#[test]
fn a_spill_leaves_nothing_behind_and_a_full_disk_decodes_again() {
    let dir = tempfile::tempdir().unwrap();
    let (_, laz, reference) = las_and_laz(dir.path());
    let out = dir.path().join("failed");
    std::fs::create_dir(&out).unwrap();
    let r = zedi_run(
        &laz,
        &reference,
        &out,
        &["--quiet", "--roi", "1e6,1.1e6,1e6,1.1e6"],
    );
    assert_eq!(r.status.code(), Some(1), "{}", stderr(&r));
    assert_eq!(names_in(&out), Vec::<String>::new(), "{}", stderr(&r));

    let whole = run(
        &laz,
        &reference,
        &dir.path().join("whole"),
        &["--view-points", "0"],
    );
    let out = dir.path().join("full");
    // 2 MB of file at most: the spill (12 bytes a point) is cut off, the report fits.
    let script = format!(
        "trap '' XFSZ; ulimit -f 2000; exec \"$0\" run {} --reference {} --out {} --view-points 0 --json",
        laz.display(),
        reference.display(),
        out.display()
    );
    let r = std::process::Command::new("bash")
        .args(["-c", &script, zedi_bin().to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let e = stderr(&r);
    assert!(
        e.contains(&format!(
            "{}: cannot spill the decoded points",
            out.display()
        )),
        "{e}"
    );
    let again: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let n = again["points"]["input"].as_u64().unwrap();
    let pass = |s: &str| (s.to_string(), n);
    assert_eq!(
        reads(&again),
        [vec![pass("bounds+sample"), pass("roi+ground")], vec![]]
    );
    assert_eq!(again["damage_percent"], whole["damage_percent"]);
    assert_eq!(names_in(&out), ["report.html", "report.json", "slices.csv"]);
}

/// Issue 14: SIGTERM while a LAZ run spills removes the spill; and while the candidates' tiles
/// and log spill (`--spill`), those too.
#[test]
fn a_stopped_run_leaves_no_spill() {
    let dir = tempfile::tempdir().unwrap();
    synth(dir.path(), "s.ply", "3", None, "1500000");
    let laz = dir.path().join("s.laz");
    let ply = dir.path().join("s.ply");
    let r = zedi(&[
        "--quiet",
        "convert",
        ply.to_str().unwrap(),
        laz.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    for (extra, wait_for) in [(None, ".zedi-spill-"), (Some("--spill"), ".zedi-tiles-")] {
        let out = dir.path().join("out");
        std::fs::create_dir(&out).unwrap();
        let mut child = std::process::Command::new(zedi_bin())
            .args(["--quiet", "run", laz.to_str().unwrap(), "--reference"])
            .arg(dir.path().join("s.profile.toml"))
            .arg("--out")
            .arg(&out)
            .args(extra)
            .spawn()
            .unwrap();
        let spilling = || names_in(&out).iter().any(|n| n.starts_with(wait_for));
        let t = std::time::Instant::now();
        while !spilling() && t.elapsed().as_secs() < 60 {
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        assert!(spilling(), "{wait_for}: {:?}", names_in(&out));
        let k = std::process::Command::new("kill")
            .args(["-TERM", &child.id().to_string()])
            .status()
            .unwrap();
        assert!(k.success());
        assert_eq!(child.wait().unwrap().code(), Some(143));
        assert_eq!(names_in(&out), Vec::<String>::new(), "{wait_for}");
        std::fs::remove_dir(&out).unwrap();
    }
}
