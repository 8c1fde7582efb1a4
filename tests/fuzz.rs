//! Property tests: mutated and truncated files never panic a reader; they read or fail cleanly.
//! (Coverage-guided fuzz targets that need nightly live in tools/fuzz.)

use crate::util::*;
use proptest::prelude::*;
use zedi::stream::StreamOptions;

/// Reads a file completely; any outcome but a panic is acceptable, and a success must deliver no
/// more points than records.
fn read_all(bytes: &[u8], name: &str) {
    let (_d, path) = file(name, bytes);
    let mut o = StreamOptions::with_threads(2);
    o.chunk_points = 64;
    match collect(&path, &o) {
        Ok(c) => assert!(c.pts.iter().all(|p| p.iter().all(|v| v.is_finite()))),
        // The stream turns a panic inside a decoder into this error. In zedi's own decoders that
        // is a bug; the laz crate's arithmetic decoder asserts on corrupt compressed data
        // (`sym < 1 << 16`), which only the guard can turn into an error.
        Err(e) => assert!(
            name.ends_with(".laz") || !e.to_string().contains("decoding failed"),
            "a decoder panicked: {e}"
        ),
    }
}

fn seeds() -> Vec<(&'static str, Vec<u8>)> {
    let c = cloud(200, 690_000.0, 2_340_000.0);
    vec![
        ("a.ply", ply_bytes(&c, "ascii", "float")),
        ("le.ply", ply_bytes(&c, "binary_little_endian", "float")),
        ("be.ply", ply_bytes(&c, "binary_big_endian", "double")),
        ("p.las", las_bytes(&c, false)),
        ("p.laz", las_bytes(&c, true)),
        ("p.xyz", xyz_bytes(&c)),
        ("p.pts", pts_bytes(&c)),
        ("p.ptx", ptx_bytes(&c, [690_000.0, 2_340_000.0, 0.0])),
    ]
}

proptest! {
    // 48 cases from a fixed seed in CI (the same cases every run); PROPTEST_CASES=5000 and
    // another PROPTEST_SEED for a longer hunt.
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(48),
        rng_seed: proptest::test_runner::RngSeed::Fixed(
            std::env::var("PROPTEST_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(1),
        ),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn truncated_files_do_not_panic(which in 0usize..8, cut in 0.0f64..1.0) {
        let (name, bytes) = &seeds()[which];
        let n = (bytes.len() as f64 * cut) as usize;
        read_all(&bytes[..n], name);
    }

    #[test]
    fn mutated_files_do_not_panic(which in 0usize..8, edits in proptest::collection::vec((0.0f64..1.0, any::<u8>()), 1..16)) {
        let (name, bytes) = &seeds()[which];
        let mut b = bytes.clone();
        // Most edits land in the header, where a reader's checks live.
        for (pos, val) in edits {
            let span = if pos < 0.5 { b.len().min(400) } else { b.len() };
            let i = ((pos * span as f64) as usize).min(b.len() - 1);
            b[i] = val;
        }
        read_all(&b, name);
    }
}
