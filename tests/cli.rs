//! The command line's contract: JSON keys, help text, exit codes.

use crate::util::*;

#[test]
fn info_json_has_the_documented_keys() {
    let c = cloud(1234, 690_000.0, 2_340_000.0);
    let (_d, path) = file("s.ply", &ply_bytes(&c, "binary_little_endian", "float"));
    let out = zedi(&["info", "--json", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["format"], "ply-binary-le");
    assert_eq!(v["points"], 1234);
    assert_eq!(
        v["properties"],
        serde_json::json!(["x", "y", "z", "red", "green", "blue"])
    );
    let f = |p: &[f64; 3], a: usize| f64::from(p[a] as f32);
    for a in 0..3 {
        let lo = c.pts.iter().map(|p| f(p, a)).fold(f64::INFINITY, f64::min);
        let hi = c
            .pts
            .iter()
            .map(|p| f(p, a))
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(v["bounds"]["min"][a].as_f64().unwrap(), lo);
        assert_eq!(v["bounds"]["max"][a].as_f64().unwrap(), hi);
    }
    for key in [
        "version",
        "file_bytes",
        "seconds",
        "points_per_second",
        "zedi_version",
    ] {
        assert!(!v[key].is_null(), "{key}");
    }
    // Nothing but the JSON on stdout.
    assert!(String::from_utf8(out.stdout)
        .unwrap()
        .trim_end()
        .ends_with('}'));
}

#[test]
fn text_info_names_format_and_count() {
    let (_d, path) = file("s.xyz", b"# a comment\nx y z\n1 2 3\n4 5 6.5\n");
    let out = zedi(&["info", path.to_str().unwrap()]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("format      xyz"), "{text}");
    assert!(text.contains("points      2"), "{text}");
    assert!(text.contains("z           3.0000 .. 6.5000"), "{text}");
}

#[test]
fn every_subcommand_has_help_with_its_own_defaults() {
    for (cmd, own) in [
        (vec!["--help"], "[default: all cores]"),
        (vec!["info", "--help"], "Print one JSON object"),
        (vec!["convert", "--help"], "[default: refuse]"),
        (vec!["synth", "--help"], "[default: 2000000]"),
    ] {
        let out = zedi(&cmd);
        assert_eq!(out.status.code(), Some(0));
        let text = String::from_utf8(out.stdout).unwrap();
        assert!(text.contains("--threads"), "{cmd:?}");
        assert!(text.contains(own), "{cmd:?} lacks {own}");
    }
}

#[test]
fn quiet_prints_nothing_on_stderr() {
    let (_d, path) = file("nan.xyz", b"1 2 3\nnan 1 1\n");
    let out = zedi(&["--quiet", "info", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0));
    assert!(out.stderr.is_empty(), "{}", stderr(&out));
}

#[test]
fn info_tiles_reports_voxel_statistics() {
    let c = cloud(5000, 690_000.0, 2_340_000.0);
    let (_d, path) = file("t.ply", &ply_bytes(&c, "binary_little_endian", "double"));
    let out = zedi(&[
        "info",
        "--json",
        "--tiles",
        "--voxel",
        "10",
        path.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let t = &v["tiles"];
    // Just under 100 m × 100 m at 10 m: 10 × 10 columns, all occupied.
    assert_eq!(t["size"], serde_json::json!([10, 10]));
    let occupied = t["occupied"].as_f64().unwrap();
    assert_eq!(occupied, 100.0);
    let total = t["density"].as_f64().unwrap() * occupied * 100.0;
    assert!((total - 5000.0).abs() < 1e-6, "{total}");
    // z spans 0..30 in every column: all are "tall".
    assert_eq!(t["tall_cells"].as_f64().unwrap(), occupied);
    let plain = zedi(&["info", "--json", path.to_str().unwrap()]);
    let v: serde_json::Value = serde_json::from_slice(&plain.stdout).unwrap();
    assert!(v.get("tiles").is_none());
}
