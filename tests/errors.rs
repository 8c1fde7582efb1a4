//! Bad input gives one clear line naming the file and what is wrong, exit code 1, never a panic.

use crate::util::*;

/// Runs `zedi info` on `bytes` and returns its stderr after checking the exit code and the shape
/// of the message.
fn info_fails(name: &str, bytes: &[u8]) -> String {
    let (_d, path) = file(name, bytes);
    let out = zedi(&["info", path.to_str().unwrap()]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{name}: {err}");
    assert!(err.starts_with("zedi: "), "{name}: {err}");
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{name}: one line, got {err}"
    );
    assert!(
        err.contains(name),
        "{name}: the message names the file: {err}"
    );
    assert!(!err.contains("panicked"), "{name}: {err}");
    err
}

fn header(encoding: &str, n: usize) -> String {
    format!("ply\nformat {encoding} 1.0\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\nend_header\n")
}

#[test]
fn empty_file() {
    assert!(info_fails("empty.ply", b"").contains("the file is empty"));
}

#[test]
fn ply_header_without_end_header() {
    let h = header("ascii", 3).replace("end_header\n", "");
    assert!(info_fails("noend.ply", h.as_bytes()).contains("no 'end_header'"));
}

#[test]
fn binary_ply_truncated_mid_vertex() {
    let mut b = header("binary_little_endian", 10).into_bytes();
    b.extend_from_slice(&[0u8; 12 * 4 + 5]);
    let err = info_fails("cut.ply", &b);
    assert!(
        err.contains("truncated: the header declares 10 vertices but the file holds only 4"),
        "{err}"
    );
}

#[test]
fn vertex_count_larger_than_data() {
    let mut b = header("binary_big_endian", 1000).into_bytes();
    b.extend_from_slice(&[0u8; 12 * 7]);
    assert!(
        info_fails("short.ply", &b).contains("declares 1000 vertices but the file holds only 7")
    );
    let mut a = header("ascii", 5).into_bytes();
    a.extend_from_slice(b"1 2 3\n4 5 6\n");
    assert!(
        info_fails("short_ascii.ply", &a).contains("declares 5 vertices but the file holds only 2")
    );
}

#[test]
fn property_type_that_does_not_exist() {
    let h = header("ascii", 1).replace("property float y", "property quaternion y") + "1 2 3\n";
    assert!(info_fails("badtype.ply", h.as_bytes()).contains("bad PLY header"));
}

#[test]
fn ply_without_coordinates() {
    let h = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n";
    assert!(info_fails("noz.ply", h.as_bytes()).contains("no scalar 'z' property"));
}

#[test]
fn ascii_ply_with_garbage_value() {
    let h = header("ascii", 2) + "1 2 3\n4 five 6\n";
    let err = info_fails("garbage.ply", h.as_bytes());
    assert!(
        err.contains("line 9") && err.contains("'five' is not a number"),
        "{err}"
    );
}

#[test]
fn all_points_nonfinite_is_an_empty_cloud() {
    let h = header("ascii", 2) + "nan 2 3\n4 inf 6\n";
    let err = info_fails("allnan.ply", h.as_bytes());
    assert!(err.contains("no valid point"), "{err}");
}

#[test]
fn nonfinite_rejected_by_flag() {
    let (_d, path) = file(
        "nan.ply",
        (header("ascii", 3) + "1 2 3\n4 nan 6\n7 8 9\n").as_bytes(),
    );
    let out = zedi(&["info", "--nonfinite", "reject", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("point 1 has a non-finite coordinate"),
        "{}",
        stderr(&out)
    );
    let out = zedi(&["info", "--json", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0));
    assert!(stderr(&out).contains("skipped 1 points with non-finite coordinates"));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["points"], 2);
    assert_eq!(v["nonfinite_skipped"], 1);
}

#[test]
fn las_with_wrong_point_count() {
    let mut b = las_bytes(&cloud(50, 0.0, 0.0), false);
    // Legacy point count at byte 107 of the public header block: claim 80 points.
    b[107..111].copy_from_slice(&80u32.to_le_bytes());
    let err = info_fails("count.las", &b);
    assert!(
        err.contains("declares 80 points but the file holds only 50"),
        "{err}"
    );
}

#[test]
fn laz_truncated() {
    let b = las_bytes(&cloud(5000, 0.0, 0.0), true);
    let err = info_fails("cut.laz", &b[..b.len() * 2 / 3]);
    assert!(err.contains("cut.laz"), "{err}");
}

#[test]
fn las_with_broken_header() {
    let mut b = las_bytes(&cloud(5, 0.0, 0.0), false);
    b[24] = 9; // version 1.9 does not exist
    b[25] = 9;
    info_fails("version.las", &b);
}

#[test]
fn binary_garbage_is_an_unknown_format() {
    let err = info_fails("noise.bin", &[0u8, 1, 2, 3, 255, 254, 0, 0, 7]);
    assert!(err.contains("unrecognised format"), "{err}");
}

#[test]
fn xyz_with_too_few_columns() {
    let err = info_fails("two.xyz", b"1 2 3\n4 5\n");
    assert!(err.contains("line 2"), "{err}");
}

#[test]
fn directory_given_as_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = zedi(&["info", dir.path().to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("not a regular file"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn missing_file() {
    let out = zedi(&["info", "/nonexistent/cloud.ply"]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(
        err.contains("/nonexistent/cloud.ply") && err.contains("No such file"),
        "{err}"
    );
}

#[cfg(unix)]
#[test]
fn unreadable_file() {
    use std::os::unix::fs::PermissionsExt;
    let (_d, path) = file("secret.ply", header("ascii", 0).as_bytes());
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o000)).unwrap();
    if std::fs::read(&path).is_ok() {
        eprintln!("skipped: running as root, permissions do not stop reads");
        return;
    }
    let out = zedi(&["info", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("ermission denied"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn bad_usage_exits_2() {
    assert_eq!(zedi(&["info"]).status.code(), Some(2));
    assert_eq!(zedi(&["frobnicate"]).status.code(), Some(2));
    assert_eq!(
        zedi(&["info", "x.ply", "--nonfinite", "maybe"])
            .status
            .code(),
        Some(2)
    );
}

#[test]
fn duplicate_ply_property_names_are_refused() {
    let h = "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
    let mut b = h.as_bytes().to_vec();
    b.extend_from_slice(&[0u8; 16]);
    assert!(info_fails("dup.ply", &b).contains("declares property 'x' twice"));
}

#[test]
fn overflowing_element_counts_are_refused() {
    let h = "ply\nformat ascii 1.0\nelement foo 9223372036854775808\nproperty float a\nelement bar 9223372036854775808\nproperty float a\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n7 8 9\n";
    info_fails("wrap.ply", h.as_bytes());
}

#[test]
fn las_holding_more_records_than_declared_warns() {
    let mut b = las_bytes(&cloud(50, 0.0, 0.0), false);
    b[107..111].copy_from_slice(&40u32.to_le_bytes());
    let (_d, path) = file("more.las", &b);
    let out = zedi(&["info", "--json", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0));
    assert!(
        stderr(&out).contains("holds 50 point records but its header declares 40"),
        "{}",
        stderr(&out)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["points"], 40);
}

#[test]
fn convert_usage_errors_exit_2() {
    let (_d, src) = file("in.xyz", b"1 2 3\n");
    let out = src.with_file_name("out.foo");
    assert_eq!(
        zedi(&["convert", src.to_str().unwrap(), out.to_str().unwrap()])
            .status
            .code(),
        Some(2)
    );
    let las = src.with_file_name("out.las");
    let r = zedi(&[
        "convert",
        "--las-scale",
        "0",
        src.to_str().unwrap(),
        las.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(2));
}
