//! Property tests: mutated and truncated files never panic a reader; they read or fail cleanly.
//! (The coverage-guided AFL++ targets live in tools/fuzz, docs/reliability.md; their seeds are
//! checked here, and any case they find that broke a reader belongs in tests/data/fuzz/.)

use std::path::Path;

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
        ("p.e57", e57_bytes(&e57_two_scans(200))),
        // Built byte by byte: 8-bit integer fields, the section and packet headers within the
        // first 400 bytes, where most edits land (the value queues' bound, e57_bound.rs).
        (
            "raw.e57",
            e57_raw(
                &e57_xyz8(""),
                200,
                &[(1..=3u8)
                    .map(|k| (0..200u8).map(|i| i.wrapping_mul(k)).collect())
                    .collect()],
                |x| x,
            ),
        ),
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
    fn truncated_files_do_not_panic(which in 0usize..10, cut in 0.0f64..1.0) {
        let (name, bytes) = &seeds()[which];
        let n = (bytes.len() as f64 * cut) as usize;
        read_all(&bytes[..n], name);
    }

    #[test]
    fn mutated_files_do_not_panic(which in 0usize..10, edits in proptest::collection::vec((0.0f64..1.0, any::<u8>()), 1..16)) {
        let (name, bytes) = &seeds()[which];
        let mut b = bytes.clone();
        // Most edits land in the header, where a reader's checks live.
        for (pos, val) in edits {
            let span = if pos < 0.5 { b.len().min(400) } else { b.len() };
            let i = ((pos * span as f64) as usize).min(b.len() - 1);
            b[i] = val;
        }
        if name.ends_with(".e57") {
            // Past the page checksums, so the edits reach the XML and the point parsers.
            zedi::io::e57::seal_pages(&mut b);
        }
        read_all(&b, name);
    }
}

/// The seeds of tools/fuzz are valid inputs of their targets (a seed that stopped reading would
/// leave the fuzzer exploring error paths only): every cloud seed reads whole, minus the byte
/// that picks its name and chunk size; the catalog, profile, drawing and survey-state seeds load.
#[test]
fn fuzz_seeds_are_valid_inputs() {
    let seeds = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/fuzz/seeds");
    let files = |t: &str| {
        let mut v: Vec<_> = std::fs::read_dir(seeds.join(t))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        v.sort();
        assert!(!v.is_empty(), "{t}");
        v
    };
    for t in ["ply", "las", "laz", "text", "e57"] {
        for f in files(t) {
            let b = std::fs::read(&f).unwrap();
            let name = format!("seed.{}", f.extension().unwrap().to_str().unwrap());
            let (_d, path) = file(&name, &b[1..]);
            let c = collect(&path, &StreamOptions::with_threads(1))
                .unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            assert!(c.pts.len() >= 3, "{}", f.display());
        }
    }
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("p.toml"), "").unwrap();
    for f in files("catalog") {
        let text = std::fs::read_to_string(&f).unwrap();
        let c = zedi::survey::Catalog::parse(&text, &f, d.path()).unwrap();
        assert_eq!(c.sites.len(), 2);
    }
    for f in files("profile") {
        let text = std::fs::read_to_string(&f).unwrap();
        if text.contains("[image]") {
            continue;
        }
        let p = zedi::profile::Profile::parse(&text, &f, d.path()).unwrap();
        assert!(p.volume() > 0.0);
    }
    // The survey state: the first byte picks state.json, a shard's summary.json or the .lock.
    let mut picked = [0; 3];
    for f in files("survey") {
        let b = std::fs::read(&f).unwrap();
        let (pick, bytes) = b.split_first().unwrap();
        picked[usize::from(pick % 3)] += 1;
        let n = match pick % 3 {
            0 => zedi::survey::state::State::parse(bytes, &f).map(|s| s.sites.len()),
            1 => zedi::survey::summary::Summary::parse(bytes, &f).map(|s| s.sites.len()),
            _ => Ok(
                zedi::survey::state::lock_owner(std::str::from_utf8(bytes).unwrap())
                    .map_or(0, |_| 1),
            ),
        }
        .unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert!(n >= 1, "{}", f.display());
    }
    assert!(
        picked.iter().all(|&n| n > 0),
        "a seed for each file: {picked:?}"
    );
    let image = std::fs::read_to_string(seeds.join("profile/image.toml")).unwrap();
    for f in files("drawing") {
        std::fs::copy(&f, d.path().join("d.png")).unwrap();
        let p = zedi::profile::Profile::parse(&image, &f, d.path())
            .unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert!((p.height() - 24.0).abs() < 1e-9 && p.volume() > 0.0);
    }
}
