//! Every reader gives the points that were written, in order, whatever the threads and chunking.

use crate::util::*;
use zedi::stream::StreamOptions;

fn opts(threads: usize, chunk: usize) -> StreamOptions {
    let mut o = StreamOptions::with_threads(threads);
    o.chunk_points = chunk;
    o
}

/// Writes `c` in every format, reads each back, and checks coordinates within `tol` and colours.
#[test]
fn every_format_reads_back_what_was_written() {
    let c = cloud(1500, 690_000.0, 2_340_000.0);
    let files = [
        ("a.ply", ply_bytes(&c, "ascii", "double"), "ply-ascii"),
        (
            "le.ply",
            ply_bytes(&c, "binary_little_endian", "double"),
            "ply-binary-le",
        ),
        (
            "be.ply",
            ply_bytes(&c, "binary_big_endian", "double"),
            "ply-binary-be",
        ),
        ("p.xyz", xyz_bytes(&c), "xyz"),
        ("p.las", las_bytes(&c, false), "las"),
        ("p.laz", las_bytes(&c, true), "laz"),
    ];
    for (name, bytes, format) in files {
        // A misleading extension: detection is by content.
        let (_d, path) = file(&format!("{name}.bin"), &bytes);
        let src = zedi::io::open(&path).unwrap();
        assert_eq!(src.meta().format.name(), format, "{name}");
        let got = collect(&path, &opts(2, 333)).unwrap();
        assert_eq!(got.pts.len(), c.pts.len(), "{name}");
        for (g, w) in got.pts.iter().zip(&c.pts) {
            for a in 0..3 {
                // f32 relative to a 1024 m origin: well below 1 mm within 1 km.
                assert!((g[a] - w[a]).abs() < 2e-4, "{name}: {g:?} vs {w:?}");
            }
        }
        let want = rgb16(&c);
        assert_eq!(got.rgb, want, "{name}");
    }
}

/// Float PLY coordinates are kept bit for bit, even at UTM magnitudes.
#[test]
fn float_ply_coordinates_are_exact() {
    let c = cloud(999, 690_123.0, 2_340_456.0);
    for enc in ["binary_little_endian", "binary_big_endian"] {
        let (_d, path) = file("f.ply", &ply_bytes(&c, enc, "float"));
        let got = collect(&path, &opts(2, 100)).unwrap();
        for (g, w) in got.pts.iter().zip(&c.pts) {
            assert_eq!(*g, w.map(|v| f64::from(v as f32)), "{enc}");
        }
    }
}

/// The central streaming property: the same points in the same order for any thread count and
/// chunk size, including one point per chunk and one chunk for everything.
#[test]
fn threads_and_chunk_sizes_do_not_change_the_stream() {
    let c = cloud(2000, 500_000.0, 4_000_000.0);
    for (name, bytes) in [
        ("le.ply", ply_bytes(&c, "binary_little_endian", "float")),
        ("a.ply", ply_bytes(&c, "ascii", "double")),
        ("p.las", las_bytes(&c, false)),
        ("p.laz", las_bytes(&c, true)),
        ("p.xyz", xyz_bytes(&c)),
    ] {
        let (_d, path) = file(name, &bytes);
        let reference = collect(&path, &opts(1, 1 << 20)).unwrap();
        assert_eq!(reference.pts.len(), 2000);
        for threads in [1, 2, 4] {
            for chunk in [1, 7, 1000, 2000, 5000] {
                let got = collect(&path, &opts(threads, chunk)).unwrap();
                assert_eq!(got, reference, "{name} threads {threads} chunk {chunk}");
            }
        }
    }
}

/// Chunks hold at most the configured number of points, arrive in file order, and together
/// cover every record once.
#[test]
fn chunks_are_bounded_ordered_and_complete() {
    let c = cloud(10_000, 0.0, 0.0);
    let (_d, path) = file("le.ply", &ply_bytes(&c, "binary_little_endian", "float"));
    let src = zedi::io::open(&path).unwrap();
    let o = opts(3, 999);
    let mut seen = Vec::new();
    zedi::stream::for_each_chunk(src.as_ref(), &o, |c| {
        assert!(c.len() <= 999);
        seen.push((c.seq, c.first_record, c.len()));
        Ok(())
    })
    .unwrap();
    assert_eq!(seen.len(), 11);
    for (i, (seq, first, _)) in seen.iter().enumerate() {
        assert_eq!(*seq, i as u64);
        assert_eq!(*first, i as u64 * 999);
    }
    assert_eq!(seen.iter().map(|s| s.2).sum::<usize>(), 10_000);
}

/// Elements before the vertices are skipped, lists included, and properties may come in any
/// order and type.
#[test]
fn ply_with_leading_list_element_and_odd_property_order() {
    let mut bytes = b"ply\nformat binary_little_endian 1.0\nelement junk 2\nproperty list uchar int idx\nelement vertex 2\nproperty ushort green\nproperty double z\nproperty short q\nproperty float x\nproperty uchar red\nproperty float y\nproperty ushort blue\nend_header\n".to_vec();
    // junk: [2: 7, 8], [0]
    bytes.push(2);
    bytes.extend_from_slice(&7i32.to_le_bytes());
    bytes.extend_from_slice(&8i32.to_le_bytes());
    bytes.push(0);
    for (g, z, x, r, y, b) in [
        (1000u16, 5.5f64, 1.25f32, 9u8, -2.5f32, 65535u16),
        (0, -1.0, 3.0, 255, 4.0, 7),
    ] {
        bytes.extend_from_slice(&g.to_le_bytes());
        bytes.extend_from_slice(&z.to_le_bytes());
        bytes.extend_from_slice(&(-3i16).to_le_bytes());
        bytes.extend_from_slice(&x.to_le_bytes());
        bytes.push(r);
        bytes.extend_from_slice(&y.to_le_bytes());
        bytes.extend_from_slice(&b.to_le_bytes());
    }
    let (_d, path) = file("odd.ply", &bytes);
    let got = collect(&path, &opts(2, 1)).unwrap();
    assert_eq!(got.pts, vec![[1.25, -2.5, 5.5], [3.0, 4.0, -1.0]]);
    // red is 8-bit (scaled to 16), green and blue 16-bit (kept).
    assert_eq!(got.rgb, vec![[9 * 257, 1000, 65535], [255 * 257, 0, 7]]);
}

/// A vertex element holding a list is walked record by record.
#[test]
fn ply_vertex_with_list_property() {
    let mut bytes = b"ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty float x\nproperty list uchar float extra\nproperty float y\nproperty float z\nend_header\n".to_vec();
    for (i, n) in [0u8, 2, 1].iter().enumerate() {
        bytes.extend_from_slice(&(i as f32).to_be_bytes());
        bytes.push(*n);
        for _ in 0..*n {
            bytes.extend_from_slice(&99f32.to_be_bytes());
        }
        bytes.extend_from_slice(&(10.0 + i as f32).to_be_bytes());
        bytes.extend_from_slice(&(20.0 + i as f32).to_be_bytes());
    }
    let (_d, path) = file("list.ply", &bytes);
    let got = collect(&path, &opts(1, 2)).unwrap();
    assert_eq!(
        got.pts,
        vec![[0.0, 10.0, 20.0], [1.0, 11.0, 21.0], [2.0, 12.0, 22.0]]
    );
}

/// NaN and infinite coordinates are counted and dropped by default, rejected on request.
#[test]
fn nonfinite_points_are_skipped_or_rejected() {
    let mut c = cloud(100, 0.0, 0.0);
    c.pts[10][0] = f64::NAN;
    c.pts[50][2] = f64::INFINITY;
    c.pts[99][1] = f64::NEG_INFINITY;
    for (name, bytes) in [
        ("a.ply", ply_bytes(&c, "ascii", "double")),
        ("b.ply", ply_bytes(&c, "binary_little_endian", "float")),
    ] {
        let (_d, path) = file(name, &bytes);
        let got = collect(&path, &opts(2, 30)).unwrap();
        assert_eq!(got.pts.len(), 97, "{name}");
        assert_eq!(got.nonfinite, 3, "{name}");
        assert_eq!(got.rgb.len(), 97, "{name}");
        for a in 0..3 {
            assert!(
                (got.pts[10][a] - c.pts[11][a]).abs() < 1e-5,
                "{name}: the 11th point moved up"
            );
        }
        let mut o = opts(2, 30);
        o.nonfinite = zedi::stream::NonFinite::Reject;
        let err = collect(&path, &o).unwrap_err().to_string();
        assert!(
            err.contains("point 10 has a non-finite coordinate"),
            "{err}"
        );
    }
}

/// A NaN first point must not move the origin to 0: with an origin of 0, x ≈ 690 000 in f32 is
/// off by centimetres. Every reader takes its origin from the first finite point.
#[test]
fn nan_first_point_keeps_precision() {
    let mut c = cloud(50, 690_123.0, 2_340_456.0);
    c.pts[0] = [f64::NAN; 3];
    for (name, bytes) in [
        ("a.ply", ply_bytes(&c, "ascii", "double")),
        ("b.ply", ply_bytes(&c, "binary_little_endian", "double")),
        ("c.xyz", xyz_bytes(&c).into_iter().collect::<Vec<u8>>()),
    ] {
        let (_d, path) = file(name, &bytes);
        let src = zedi::io::open(&path).unwrap();
        assert!(
            src.meta().origin[0] > 600_000.0,
            "{name}: origin {:?}",
            src.meta().origin
        );
        let got = collect(&path, &opts(2, 16)).unwrap();
        assert_eq!(got.pts.len(), 49);
        for (g, w) in got.pts.iter().zip(&c.pts[1..]) {
            assert!(
                (g[0] - w[0]).abs() < 1e-3 && (g[1] - w[1]).abs() < 1e-3,
                "{name}: {g:?} vs {w:?}"
            );
        }
    }
}

/// LAS headers whose bounds are zero (some writers leave them) do not make the origin 0.
#[test]
fn las_with_zero_header_bounds_keeps_precision() {
    let c = cloud(50, 690_123.0, 2_340_456.0);
    let mut b = las_bytes(&c, false);
    b[179..227].fill(0);
    let (_d, path) = file("zero.las", &b);
    let got = collect(&path, &opts(1, 10)).unwrap();
    for (g, w) in got.pts.iter().zip(&c.pts) {
        assert!(
            (g[0] - w[0]).abs() < 1e-3 && (g[1] - w[1]).abs() < 1e-3,
            "{g:?} vs {w:?}"
        );
    }
}

/// XYZ columns come from the header's names when it has them; a byte order mark is skipped.
#[test]
fn xyz_header_names_choose_the_columns() {
    let (_d, path) = file(
        "named.xyz",
        b"\xEF\xBB\xBFx y z intensity red green blue\n1 2 3 900 10 20 30\n4 5 6 100 40 50 60\n",
    );
    let got = collect(&path, &opts(1, 10)).unwrap();
    assert_eq!(got.pts, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
    assert_eq!(
        got.rgb,
        vec![
            [10 * 257, 20 * 257, 30 * 257],
            [40 * 257, 50 * 257, 60 * 257]
        ]
    );
    let (_d, path) = file("swapped.csv", b"Z,Y,X\n3,2,1\n");
    assert_eq!(
        collect(&path, &opts(1, 10)).unwrap().pts,
        vec![[1.0, 2.0, 3.0]]
    );
    let (_d, path) = file("bom.xyz", b"\xEF\xBB\xBF1 2 3\n4 5 6\n");
    assert_eq!(collect(&path, &opts(1, 10)).unwrap().pts.len(), 2);
}

/// Leica PTS: the count line is not a point and the fourth column is intensity, not red.
#[test]
fn pts_keeps_intensity_and_colour() {
    let c = cloud(500, 690_000.0, 2_340_000.0);
    let (_d, path) = file("scan.pts", &pts_bytes(&c));
    let src = zedi::io::open(&path).unwrap();
    assert_eq!(src.meta().format.name(), "pts");
    assert_eq!(
        src.meta().properties,
        ["x", "y", "z", "intensity", "red", "green", "blue"]
    );
    let mut intensity = Vec::new();
    let mut rgb = Vec::new();
    let mut pts = Vec::new();
    zedi::stream::for_each_chunk(src.as_ref(), &opts(2, 64), |ch| {
        intensity.extend_from_slice(&ch.intensity);
        rgb.extend_from_slice(&ch.rgb);
        pts.extend((0..ch.len()).map(|i| ch.absolute(i)));
        Ok(())
    })
    .unwrap();
    assert_eq!(pts.len(), 500);
    // f32 relative to the origin: finer than 0.1 mm here.
    for (p, q) in pts.iter().zip(&c.pts) {
        assert!((0..3).all(|k| (p[k] - q[k]).abs() < 1e-4), "{p:?} vs {q:?}");
    }
    assert_eq!(rgb, rgb16(&c));
    // Leica's −2048…2047 → (i + 2048) × 16.
    let want: Vec<u16> = (0..500).map(|i| (i % 4096) as u16 * 16).collect();
    assert_eq!(intensity, want);
}

#[test]
fn pts_and_ptx_with_lying_counts_fail_in_one_line() {
    let c = cloud(50, 690_000.0, 2_340_000.0);
    let pts = pts_bytes(&c);
    let body = &pts[pts.iter().position(|&b| b == b'\n').unwrap() + 1..];
    let ptx = ptx_bytes(&c, [690_000.0, 2_340_000.0, 0.0]);
    let half = &ptx[..ptx.len() / 2];
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "more.pts",
            [b"60\n".as_slice(), body].concat(),
            "declares 60 points",
        ),
        (
            "fewer.pts",
            [b"40\n".as_slice(), body].concat(),
            "more follow",
        ),
        ("cut.ptx", half.to_vec(), "truncated"),
        (
            "header.ptx",
            b"50\n1\n0 0 0\n1 0 0\n".to_vec(),
            "PTX header ends",
        ),
        (
            "words.ptx",
            b"2\n1\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 0 0 0\n0 1 0 0\nx 0 1 0\n0 0 0 1\n".to_vec(),
            "PTX line 9",
        ),
        (
            "huge.ptx",
            b"1000000000000000\n1\n".to_vec(),
            "whole number",
        ),
    ];
    fails_in_one_line(cases);
}

/// `zedi info` on each `(name, bytes, what)` exits 1 with one line naming the file and saying
/// `what`, and no panic.
fn fails_in_one_line(cases: Vec<(&str, Vec<u8>, &str)>) {
    for (name, bytes, want) in cases {
        let (_d, path) = file(name, &bytes);
        let out = zedi(&["info", path.to_str().unwrap()]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{name}: {err}");
        assert!(err.contains(want) && err.contains(name), "{name}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
}

/// PTX: every point is moved by its scan's transform; cells with no return are skipped.
#[test]
fn ptx_applies_the_scan_transform() {
    let c = cloud(300, 690_000.0, 2_340_000.0);
    let mut bytes = ptx_bytes(&c, [690_000.0, 2_340_000.0, 0.0]);
    // A second scan, rotated 90° about z and shifted: (x, y) → (−y, x) + (10, 20).
    bytes.extend_from_slice(
        b"2\n1\n10 20 0\n0 1 0\n-1 0 0\n0 0 1\n0 1 0 0\n-1 0 0 0\n0 0 1 0\n10 20 0 1\n1 2 3 0.25\n0 0 0 0\n",
    );
    let (_d, path) = file("scans.ptx", &bytes);
    let got = collect(&path, &opts(2, 64)).unwrap();
    assert_eq!(got.pts.len(), 301);
    for (p, q) in got.pts.iter().zip(&c.pts) {
        assert!((0..3).all(|k| (p[k] - q[k]).abs() < 1e-4), "{p:?} vs {q:?}");
    }
    let last = got.pts[300];
    assert!(
        (last[0] - 8.0).abs() < 1e-6
            && (last[1] - 21.0).abs() < 1e-6
            && (last[2] - 3.0).abs() < 1e-6,
        "{last:?}"
    );
    assert_eq!(got.nonfinite, 0);
}

#[test]
fn meshes_are_refused_by_name() {
    let mut stl = vec![0u8; 80];
    stl.extend(1u32.to_le_bytes());
    stl.extend([0u8; 50]);
    for (name, bytes, kind) in [
        (
            "m.obj",
            b"# made by hand\nv 1 2 3\nv 4 5 6\nv 7 8 9\nf 1 2 3\n".to_vec(),
            "OBJ",
        ),
        (
            "m.stl",
            b"solid m\n facet normal 0 0 1\n outer loop\n".to_vec(),
            "STL",
        ),
        ("b.stl", stl, "STL"),
    ] {
        let (_d, path) = file(name, &bytes);
        let out = zedi(&["info", path.to_str().unwrap()]);
        let err = stderr(&out);
        assert!(
            err.contains(&format!("{kind} is a mesh format; zedi reads")),
            "{name}: {err}"
        );
        assert!(!err.contains("line 2"), "{err}");
    }
}

/// Every point of a read, absolute, with its colour and intensity columns.
fn columns(path: &std::path::Path, o: &StreamOptions) -> (Vec<[f64; 3]>, Vec<[u16; 3]>, Vec<u16>) {
    let src = zedi::io::open(path).unwrap();
    let (mut pts, mut rgb, mut int) = (Vec::new(), Vec::new(), Vec::new());
    zedi::stream::for_each_chunk(src.as_ref(), o, |ch| {
        pts.extend((0..ch.len()).map(|i| ch.absolute(i)));
        rgb.extend_from_slice(&ch.rgb);
        int.extend_from_slice(&ch.intensity);
        Ok(())
    })
    .unwrap();
    (pts, rgb, int)
}

/// Asserts `got` equals `want` point for point, within `tol` on every axis.
fn assert_points(got: &[[f64; 3]], want: &[[f64; 3]], tol: f64, what: &str) {
    assert_eq!(got.len(), want.len(), "{what}");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (0..3).all(|k| (g[k] - w[k]).abs() < tol),
            "{what}: point {i}: {g:?} vs {w:?}"
        );
    }
}

/// E57: both scans, each moved by its own pose (one stored spherical), in scan order; invalid
/// points skipped and counted; colour and intensity kept where a scan has them, 0 where not;
/// the same stream for any chunking and thread count.
#[test]
fn e57_scans_read_posed_in_one_stream() {
    let scans = e57_two_scans(1000);
    let (_d, path) = file("site.e57", &e57_bytes(&scans));
    let (a, b) = (scans[0].expected(), scans[1].expected());
    let want: Vec<[f64; 3]> = a.iter().chain(&b).copied().collect();
    let valid: Vec<usize> = (0..1000).filter(|&i| scans[0].invalid[i] == 0).collect();
    assert_eq!(valid.len(), a.len());
    // f32 relative to a 1024 m origin, up to ~1100 m from it: half an ulp is 61 µm.
    let (pts, rgb, int) = columns(&path, &opts(2, 333));
    assert_points(&pts, &want, 1e-4, "stream");
    let c = scans[0].rgb.as_ref().unwrap();
    let want_rgb: Vec<[u16; 3]> = valid
        .iter()
        .map(|&i| c[i].map(|v| u16::from(v) * 257))
        .chain(std::iter::repeat_n([0; 3], b.len()))
        .collect();
    assert_eq!(rgb, want_rgb);
    let n = scans[0].intensity.as_ref().unwrap();
    let want_int: Vec<u16> = valid
        .iter()
        .map(|&i| n[i])
        .chain(std::iter::repeat_n(0, b.len()))
        .collect();
    assert_eq!(int, want_int);
    for (threads, chunk) in [(1, 1), (1, 1 << 20), (4, 7), (2, 1024)] {
        let (p, r, i) = columns(&path, &opts(threads, chunk));
        assert!(
            p == pts && r == rgb && i == int,
            "{threads} threads, chunk {chunk}"
        );
    }

    let info_json = |extra: &[&str]| {
        let mut args = vec!["info", "--json"];
        args.extend_from_slice(extra);
        args.push(path.to_str().unwrap());
        let out = zedi(&args);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let info = info_json(&[]);
    assert_eq!(info["format"], "e57");
    assert_eq!(info["declared_points"], 1500);
    assert_eq!(info["points"], want.len() as u64);
    assert_eq!(info["invalid_skipped"], 1000 - a.len() as u64);
    let js = info["scans"].as_array().unwrap();
    assert_eq!(js.len(), 2);
    assert_eq!(js[0]["records"], 1000);
    assert_eq!(js[1]["records"], 500);
    assert_eq!(js[0]["coordinates"], "cartesian");
    assert_eq!(js[1]["coordinates"], "spherical");
    assert_eq!(
        (js[0]["color"].clone(), js[0]["intensity"].clone()),
        (true.into(), true.into())
    );
    assert_eq!(
        (js[1]["color"].clone(), js[1]["intensity"].clone()),
        (false.into(), false.into())
    );
    assert_eq!(js[0]["pose"]["translation"][0], 690_000.0);
    assert_eq!(js[1]["pose"]["translation"][1], 2_340_010.25);
    assert_eq!(
        info["properties"],
        serde_json::json!(["x", "y", "z", "intensity", "red", "green", "blue"])
    );
    // The header alone answers --summary: the declared count and the scans, no point read.
    let s = info_json(&["--summary"]);
    assert_eq!(
        (s["points"].clone(), s["summary"].clone()),
        (1500.into(), true.into())
    );
    assert_eq!(s["scans"], info["scans"]);

    // Converted, the points are the posed ones (double PLY; XYZ at 6 decimals), colours and
    // intensity kept.
    let d = tempfile::tempdir().unwrap();
    for (out, tol) in [("out.ply", 1e-4), ("out.xyz", 1e-4)] {
        let o = d.path().join(out);
        let r = zedi(&[
            "convert",
            "--quiet",
            path.to_str().unwrap(),
            o.to_str().unwrap(),
        ]);
        assert_eq!(r.status.code(), Some(0), "{out}: {}", stderr(&r));
        let (p, r, i) = columns(&o, &opts(2, 1000));
        assert_points(&p, &want, tol, out);
        assert_eq!(r, rgb, "{out}");
        if out.ends_with(".ply") {
            assert_eq!(i, int, "{out}");
        }
    }
}

/// E57: a read of at most 1024 records in all (800 here) is decoded as it opens, without the
/// scan thread; it gives what the scan thread gives a larger file (2 000), colour and intensity
/// included, for any chunking and thread count.
#[test]
fn small_e57_reads_match_the_scan_thread() {
    for n in [400, 1000] {
        let scans = e57_two_scans(n);
        let (_d, path) = file("s.e57", &e57_bytes(&scans));
        let want: Vec<[f64; 3]> = (scans[0].expected().iter())
            .chain(&scans[1].expected())
            .copied()
            .collect();
        let (pts, rgb, int) = columns(&path, &opts(2, 333));
        assert_points(&pts, &want, 1e-4, &format!("{n} points a scan"));
        assert_eq!((rgb.len(), int.len()), (want.len(), want.len()));
        for (threads, chunk) in [(1, 1), (1, 1 << 20), (4, 7)] {
            let got = columns(&path, &opts(threads, chunk));
            assert!(
                got == (pts.clone(), rgb.clone(), int.clone()),
                "{n} points a scan, {threads} threads, chunk {chunk}"
            );
        }
    }
}

/// A cut, a rewritten length, a cut header and a broken XML: one line naming the file,
/// exit 1, no panic.
#[test]
fn bad_e57_files_fail_in_one_line() {
    let bytes = e57_bytes(&e57_two_scans(300));
    let mut lying = bytes.clone();
    lying[16..24].copy_from_slice(&(bytes.len() as u64 * 4).to_le_bytes());
    let mut xml = bytes.clone();
    let at = xml.windows(5).rposition(|w| w == b"<?xml").unwrap();
    xml[at + 1] = b'!';
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("cut.e57", bytes[..bytes.len() / 2].to_vec(), "truncated"),
        ("len.e57", lying, "truncated"),
        ("head.e57", bytes[..40].to_vec(), "truncated"),
        ("xml.e57", xml, "E57"),
    ];
    fails_in_one_line(cases);
}

/// Issue 15: a hostile E57 cannot make the reader allocate what its XML and packets claim. The
/// crate would fill the queue of a constant (0-bit) field without end, hold every queue of a
/// packet of 1-bit values at 16 bytes a value, and let unbalanced packets grow their queues with
/// the file; zedi works out those amounts from the packet headers first and refuses what exceeds
/// the reader's share of the memory budget (a quarter of --memory), in one line, before a point
/// is decoded. Huge record counts and images, and deep XML, cost nothing.
#[test]
fn hostile_e57_files_stay_within_the_memory_budget() {
    let xyz = |n: usize| -> Vec<Vec<u8>> {
        (1..=3u8)
            .map(|k| (0..n).map(|i| (i as u8).wrapping_mul(k)).collect())
            .collect()
    };
    let same = |x: String| x;
    // The builder's sound file: 100 points of 8-bit x, y, z in one packet.
    let good = e57_raw(&e57_xyz8(""), 100, &[xyz(100)], same);
    let (_d, p) = file("good.e57", &good);
    let c = collect(&p, &opts(2, 64)).unwrap();
    assert_eq!(c.pts.len(), 100);
    assert_eq!(c.pts[7], [7.0, 14.0, 21.0]);

    let constant = |n: &str| format!("<{n} type=\"Integer\" minimum=\"5\" maximum=\"5\"/>");
    let all_constant = format!(
        "{}{}{}",
        constant("cartesianX"),
        constant("cartesianY"),
        constant("cartesianZ")
    );
    // x of 1 bit, y and z constant, and 400 more constant fields: 480 000 points in one packet.
    let mut wide = format!(
        "<cartesianX type=\"Integer\" minimum=\"0\" maximum=\"1\"/>{}{}",
        constant("cartesianY"),
        constant("cartesianZ")
    );
    let mut wide_packet = vec![vec![0x55u8; 60_000], vec![], vec![]];
    for k in 0..400 {
        wide += &constant(&format!("pad{k}"));
        wide_packet.push(vec![]);
    }
    // x gets 60 000 bytes a packet, y and z one: 40 packets queue 2.4 M values of x.
    let unbalanced: Vec<Vec<Vec<u8>>> = (0..40)
        .map(|_| vec![vec![1u8; 60_000], vec![2], vec![3]])
        .collect();
    let deep = |x: String| {
        x.replace(
            "</e57Root>",
            &format!(
                "{}{}</e57Root>",
                "<d>".repeat(200_000),
                "</d>".repeat(200_000)
            ),
        )
    };
    let image = |x: String| {
        x.replace(
            "<images2D type=\"Vector\" allowHeterogeneousChildren=\"1\">",
            "<images2D type=\"Vector\" allowHeterogeneousChildren=\"1\"><vectorChild type=\"Structure\"><guid type=\"String\"><![CDATA[img]]></guid><visualReferenceRepresentation type=\"Structure\"><jpegImage type=\"Blob\" fileOffset=\"48\" length=\"1000000000000000\"/><imageWidth type=\"Integer\">100000000</imageWidth><imageHeight type=\"Integer\">100000000</imageHeight></visualReferenceRepresentation></vectorChild>",
        )
    };
    let mut past = good.clone();
    past[32..40].copy_from_slice(&(good.len() as u64 * 2).to_le_bytes());
    zedi::io::e57::seal_pages(&mut past);

    // Refused under every budget.
    fails_in_one_line(vec![
        (
            "constant.e57",
            e57_raw(&all_constant, 1_000_000_000_000, &[vec![vec![]; 3]], same),
            "every field of its points is a constant",
        ),
        (
            "wide.e57",
            e57_raw(&wide, 480_000, &[wide_packet], same),
            "decoding scan 0 holds up to",
        ),
        (
            "records.e57",
            e57_raw(&e57_xyz8(""), 1_000_000_000_000_000_000, &[xyz(100)], same),
            "bad E57 file",
        ),
        ("past.e57", past, "runs past the end of the file"),
    ]);
    // Read in full under the default budget, refused under a small one.
    let dir = tempfile::tempdir().unwrap();
    for (name, bytes, points, says) in [
        (
            "unbalanced.e57",
            e57_raw(&e57_xyz8(""), 40, &unbalanced, same),
            40,
            "decoding scan 0 holds up to",
        ),
        (
            "deep.e57",
            e57_raw(&e57_xyz8(""), 100, &[xyz(100)], deep),
            100,
            "parsing its XML section",
        ),
    ] {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        let c = collect(&path, &opts(2, 64)).unwrap();
        assert_eq!(c.pts.len(), points, "{name}");
        let r = zedi(&[
            "volume",
            "--threads",
            "1",
            "--memory",
            "2M",
            path.to_str().unwrap(),
        ]);
        let err = stderr(&r);
        assert_eq!(r.status.code(), Some(1), "{name}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{name}: {err}");
        assert!(err.contains(name) && err.contains(says), "{name}: {err}");
        assert!(err.contains("raise --memory"), "{name}: {err}");
    }
    // A huge image is only XML: the points read, nothing allocated for it.
    let (_d2, p) = file(
        "image.e57",
        &e57_raw(&e57_xyz8(""), 100, &[xyz(100)], image),
    );
    assert_eq!(collect(&p, &opts(2, 64)).unwrap().pts.len(), 100);
    let info = zedi(&["info", "--summary", "--json", p.to_str().unwrap()]);
    assert_eq!(info.status.code(), Some(0), "{}", stderr(&info));
}
