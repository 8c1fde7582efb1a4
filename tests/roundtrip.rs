//! Conversions keep coordinates (within the LAS scale) and colours, and never leave partial files.

use crate::util::*;
use zedi::stream::StreamOptions;

fn convert(input: &std::path::Path, output: &std::path::Path, extra: &[&str]) {
    let mut args = vec![
        "convert",
        "--quiet",
        input.to_str().unwrap(),
        output.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let out = zedi(&args);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
}

#[test]
fn ply_to_las_to_ply_keeps_coordinates_and_colours() {
    let c = cloud(3000, 690_000.0, 2_340_000.0);
    let (dir, ply) = file("in.ply", &ply_bytes(&c, "binary_little_endian", "double"));
    let las = dir.path().join("mid.las");
    let back = dir.path().join("back.ply");
    convert(&ply, &las, &["--las-scale", "0.001"]);
    convert(&las, &back, &[]);
    let opts = StreamOptions::with_threads(2);
    let a = collect(&ply, &opts).unwrap();
    let b = collect(&back, &opts).unwrap();
    assert_eq!(a.pts.len(), b.pts.len());
    for (p, q) in a.pts.iter().zip(&b.pts) {
        for k in 0..3 {
            assert!((p[k] - q[k]).abs() <= 0.0005 + 1e-9, "{p:?} vs {q:?}");
        }
    }
    assert_eq!(a.rgb, b.rgb);
    // LAS keeps 16-bit colour; the PLY written from it says so.
    let info = zedi(&["info", "--json", back.to_str().unwrap()]);
    let v: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    assert_eq!(v["rgb_bits"], 16);
    assert_eq!(v["format"], "ply-binary-le");
}

#[test]
fn every_output_format_reads_back() {
    let c = cloud(777, 512_000.0, 4_100_000.0);
    let (dir, src) = file("in.las", &las_bytes(&c, false));
    let opts = StreamOptions::with_threads(2);
    let original = collect(&src, &opts).unwrap();
    for ext in ["ply", "las", "laz", "xyz", "csv"] {
        let out = dir.path().join(format!("out.{ext}"));
        convert(&src, &out, &[]);
        let got = collect(&out, &opts).unwrap();
        assert_eq!(got.pts.len(), 777, "{ext}");
        for (p, q) in original.pts.iter().zip(&got.pts) {
            for k in 0..3 {
                assert!((p[k] - q[k]).abs() < 5e-4, "{ext}: {p:?} vs {q:?}");
            }
        }
        assert_eq!(got.rgb.len(), 777, "{ext}");
        if ext != "xyz" && ext != "csv" {
            assert_eq!(got.rgb, original.rgb, "{ext}");
        }
    }
}

#[test]
fn las_to_las_is_exact() {
    let c = cloud(500, 690_000.0, 2_340_000.0);
    let (dir, src) = file("in.las", &las_bytes(&c, false));
    let out = dir.path().join("out.las");
    convert(&src, &out, &[]);
    let opts = StreamOptions::with_threads(1);
    let a = collect(&src, &opts).unwrap();
    let b = collect(&out, &opts).unwrap();
    assert_eq!(a, b);
}

#[test]
fn existing_output_is_kept_unless_forced() {
    let (dir, src) = file("in.xyz", b"1 2 3\n4 5 6\n");
    let out = dir.path().join("out.ply");
    std::fs::write(&out, b"precious").unwrap();
    let r = zedi(&["convert", src.to_str().unwrap(), out.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(1));
    assert!(stderr(&r).contains("already exists"));
    assert_eq!(std::fs::read(&out).unwrap(), b"precious");
    convert(&src, &out, &["--force"]);
    assert_eq!(
        collect(&out, &StreamOptions::default()).unwrap().pts,
        vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]
    );
}

#[test]
fn failed_conversion_leaves_no_output_and_no_temporary() {
    let mut b = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n".to_vec();
    b.extend_from_slice(b"1 2 3\n4 5 6\n");
    let (dir, src) = file("short.ply", &b);
    let out = dir.path().join("out.las");
    let r = zedi(&["convert", src.to_str().unwrap(), out.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(1));
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec!["short.ply".to_string()]);
}

#[test]
fn output_onto_input_is_refused() {
    let (_d, src) = file("in.xyz", b"1 2 3\n");
    let r = zedi(&[
        "convert",
        "--force",
        src.to_str().unwrap(),
        src.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(1));
    assert_eq!(std::fs::read(&src).unwrap(), b"1 2 3\n");
}

#[test]
fn coordinates_that_do_not_fit_las_fail_cleanly() {
    let c = cloud(100, 690_000.0, 2_340_000.0);
    let (dir, src) = file("in.ply", &ply_bytes(&c, "binary_little_endian", "double"));
    let out = dir.path().join("out.laz");
    let r = zedi(&[
        "convert",
        "--las-scale",
        "1e-9",
        src.to_str().unwrap(),
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(1));
    let err = stderr(&r);
    assert!(
        err.contains("does not fit LAS") && !err.contains("panicked"),
        "{err}"
    );
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "no temporary left"
    );
}
