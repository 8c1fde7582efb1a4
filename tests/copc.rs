//! COPC: recognised by `zedi info`; a bounded read (a survey's sites, `clean --roi`) decodes only
//! the octree nodes meeting its region and streams the same points as the full read followed by
//! the region test; a hierarchy that lies about the file is refused in one line.
//!
//! The files are written by `tools/copc_writer.rs` (zedi does not write COPC); `laspy`'s
//! `CopcReader` reads them (docs/formats.md).

#[allow(dead_code)]
#[path = "../tools/copc_writer.rs"]
mod copc_writer;

use std::path::{Path, PathBuf};

use crate::util::*;
use copc_writer::{copc_bytes, records_of, CopcOptions};
use zedi::io::copc::{within, Region};
use zedi::stream::{for_each_chunk, StreamOptions};
use zedi::survey::catalog::Area;
use zedi::survey::route::route;

fn transforms() -> las::Vector<las::Transform> {
    let t = |offset: f64| las::Transform {
        scale: 0.001,
        offset,
    };
    las::Vector {
        x: t(691_000.0),
        y: t(2_340_000.0),
        z: t(0.0),
    }
}

/// A 200 m × 200 m survey of `n` points (a seeded hash for x, y; a bumpy z), with colours and
/// intensities, as format-7 records.
fn survey_records(n: usize) -> Vec<u8> {
    let mut s = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let pts = (0..n).map(|i| {
        let (x, y) = (next() * 200.0, next() * 200.0);
        Ok(las::Point {
            x: 691_100.0 + x,
            y: 2_340_100.0 + y,
            z: 50.0 + (x / 17.0).sin() * 3.0 + next() * 0.1,
            intensity: i as u16,
            color: Some(las::Color::new(i as u16, (i * 7) as u16, 3)),
            ..Default::default()
        })
    });
    records_of(pts, true, &transforms()).unwrap()
}

/// COPC bytes of `records` (format 7) in nodes of at most `max_node` points.
fn copc_of(records: &[u8], max_node: usize) -> Vec<u8> {
    let opts = CopcOptions {
        max_node_points: max_node,
        ..CopcOptions::default()
    };
    copc_bytes(records, 7, transforms(), &opts).unwrap().0
}

/// The same file with its COPC info VLR renamed: plain LAZ with the same points in the same
/// order, which zedi reads in full.
fn plain_twin(copc: &[u8]) -> Vec<u8> {
    let mut b = copc.to_vec();
    // The info VLR is the first, at 375; its user id at 2 bytes into its header.
    assert_eq!(&b[377..381], b"copc");
    b[377..381].copy_from_slice(b"copX");
    b
}

/// Where the hierarchy page's entries start (one page: the writer's).
fn page_at(bytes: &[u8]) -> usize {
    let raw = las::raw::Header::read_from(bytes).unwrap();
    raw.evlr.unwrap().start_of_first_evlr as usize + 60
}

/// Runs `zedi ARGS` and returns (exit code, stderr).
fn run(args: &[&str]) -> (Option<i32>, String) {
    let r = zedi(args);
    (r.status.code(), stderr(&r))
}

fn info_json(args: &[&str]) -> serde_json::Value {
    let mut all = vec!["info", "--quiet", "--json"];
    all.extend_from_slice(args);
    let r = zedi(&all);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    serde_json::from_slice(&r.stdout).unwrap()
}

#[test]
fn info_reports_copc_and_its_hierarchy() {
    let recs = survey_records(30_000);
    let dir = tempfile::tempdir().unwrap();
    let copc = dir.path().join("s.copc.laz");
    std::fs::write(&copc, copc_of(&recs, 2_000)).unwrap();
    let plain = dir.path().join("s.laz");
    std::fs::write(&plain, plain_twin(&std::fs::read(&copc).unwrap())).unwrap();
    for summary in [true, false] {
        let mut args = vec![];
        if summary {
            args.push("--summary");
        }
        args.push(copc.to_str().unwrap());
        let j = info_json(&args);
        assert_eq!(j["copc"], true);
        let h = &j["copc_hierarchy"];
        assert!(h["nodes"].as_u64().unwrap() > 8, "{h}");
        assert!(h["levels"].as_u64().unwrap() >= 2, "{h}");
        assert!(h["spacing"].as_f64().unwrap() > 0.0, "{h}");
        assert!(h["max_node_points"].as_u64().unwrap() <= 2_000 * 8, "{h}");
        assert_eq!(j["points"], 30_000);
    }
    let j = info_json(&[plain.to_str().unwrap()]);
    assert_eq!(j["copc"], false);
    assert!(j.get("copc_hierarchy").is_none());
    let r = zedi(&["info", copc.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&r.stdout).contains("copc        "));
}

/// Everything a stream delivers: absolute coordinates, colours and intensities, in order.
fn stream(src: &dyn zedi::io::Source, keep: impl Fn([f64; 3]) -> bool) -> Vec<([f64; 3], u16)> {
    let mut o = StreamOptions::with_threads(2);
    o.chunk_points = 1_000;
    let mut out = Vec::new();
    for_each_chunk(src, &o, |c| {
        for i in 0..c.len() {
            let p = c.absolute(i);
            if keep(p) {
                out.push((p, c.intensity[i]));
            }
        }
        Ok(())
    })
    .unwrap();
    out
}

#[test]
fn bounded_read_streams_the_full_reads_points_in_the_region() {
    let recs = survey_records(60_000);
    let dir = tempfile::tempdir().unwrap();
    let copc = dir.path().join("s.copc.laz");
    std::fs::write(&copc, copc_of(&recs, 1_500)).unwrap();
    let full = zedi::io::open(&copc).unwrap();
    // A box in a corner, a box across the middle, one outside the survey, and everything.
    for (k, b) in [
        [691_110.0, 2_340_120.0, 691_150.5, 2_340_160.25],
        [691_150.0, 2_340_050.0, 691_230.0, 2_340_400.0],
        [600_000.0, 2_000_000.0, 600_001.0, 2_000_001.0],
        [0.0, 0.0, 1e7, 1e7],
    ]
    .into_iter()
    .enumerate()
    {
        let region = Region::xy(b);
        let bounded = within(full.as_ref(), region).unwrap().expect("a COPC file");
        let got = stream(&bounded, |_| true);
        let want = stream(full.as_ref(), |p| region.contains(p));
        assert_eq!(got, want, "{b:?}");
        let s = bounded.selection();
        assert_eq!(s.of_points, 60_000);
        assert_eq!(bounded.decoded_points(), s.points, "{b:?}");
        // The corner box covers 4 % of the survey, the middle one 40 %; the upper levels of the
        // octree, which hold a sample of every part, are decoded for any box.
        let most = [60_000 / 3, 60_000 * 3 / 4, 0, 60_000][k];
        assert!(s.points <= most, "{b:?}: decoded {s:?}");
    }
    // Not COPC: no bounded read.
    let plain = dir.path().join("s.laz");
    std::fs::write(&plain, plain_twin(&std::fs::read(&copc).unwrap())).unwrap();
    let p = zedi::io::open(&plain).unwrap();
    assert!(within(p.as_ref(), Region::xy([0.0, 0.0, 1.0, 1.0]))
        .unwrap()
        .is_none());
}

/// The routed site files of `mosaic`: each site's bytes, and the points read and decoded.
fn routed(mosaic: &Path, areas: &[Area], dir: &Path) -> (Vec<Vec<u8>>, u64, u64) {
    let sources = vec![zedi::io::open(mosaic).unwrap()];
    let r = route(
        &sources,
        areas,
        dir,
        &StreamOptions::with_threads(2),
        1 << 20,
    )
    .unwrap();
    let files = r
        .files
        .iter()
        .map(|f| std::fs::read(&f.as_ref().expect("points in every site").0).unwrap())
        .collect();
    (files, r.points_read, r.points_decoded)
}

#[test]
fn survey_routing_of_a_copc_mosaic_decodes_the_sites_nodes_and_gives_the_same_site_files() {
    let recs = survey_records(80_000);
    let dir = tempfile::tempdir().unwrap();
    let copc = dir.path().join("m.copc.laz");
    let bytes = copc_of(&recs, 2_000);
    std::fs::write(&copc, &bytes).unwrap();
    let plain = dir.path().join("m.laz");
    std::fs::write(&plain, plain_twin(&bytes)).unwrap();
    let areas = vec![
        Area::Circle {
            center: [691_130.0, 2_340_130.0],
            radius_m: 20.0,
        },
        Area::Polygon {
            roi: vec![
                [691_150.0, 2_340_120.0],
                [691_180.0, 2_340_125.0],
                [691_160.0, 2_340_160.0],
            ],
        },
    ];
    let (full, full_read, full_decoded) = routed(&plain, &areas, &dir.path().join("full"));
    let (part, part_read, part_decoded) = routed(&copc, &areas, &dir.path().join("part"));
    assert_eq!(full_decoded, 80_000);
    assert!(part_decoded < 80_000 / 3, "decoded {part_decoded} of 80000");
    assert!(part_read <= part_decoded && part_read < full_read);
    assert_eq!(full.len(), 2);
    for (k, (f, p)) in full.iter().zip(&part).enumerate() {
        assert!(f.len() > 1_000, "site {k}");
        assert!(f == p, "site {k}: the site files differ");
    }
}

/// Writes a two-monument mosaic with `zedi synth` and its COPC (and plain LAZ twin) conversion;
/// returns the files and the first site's x, y.
fn synth_mosaic(dir: &Path) -> (PathBuf, PathBuf, [f64; 2]) {
    synth_scene(
        dir,
        "m.las",
        &["--sites", "2", "--points", "250000", "--seed", "3"],
    );
    let mut reader = las::Reader::from_path(dir.join("m.las")).unwrap();
    let t = *reader.header().transforms();
    let data = reader.read_all().unwrap();
    let recs = records_of(data.points(), true, &t).unwrap();
    let opts = CopcOptions {
        max_node_points: 5_000,
        ..CopcOptions::default()
    };
    let bytes = copc_bytes(&recs, 7, t, &opts).unwrap().0;
    let copc = dir.join("m.copc.laz");
    std::fs::write(&copc, &bytes).unwrap();
    let plain = dir.join("m.plain.laz");
    std::fs::write(&plain, plain_twin(&bytes)).unwrap();
    let sites = std::fs::read_to_string(dir.join("m.sites.toml")).unwrap();
    let v: toml::Value = toml::from_str(&sites).unwrap();
    let c = &v["site"][0]["center"];
    let xy = [c[0].as_float().unwrap(), c[1].as_float().unwrap()];
    (copc, plain, xy)
}

#[test]
fn clean_roi_on_copc_cleans_the_regions_points_and_decodes_fewer() {
    let dir = tempfile::tempdir().unwrap();
    let (copc, plain, [x, y]) = synth_mosaic(dir.path());
    let roi = format!("{},{},{},{}", x - 20.0, x + 20.0, y - 20.0, y + 20.0);
    let clean = |input: &Path, out: &str| {
        let out = dir.path().join(out);
        zedi_json(
            "clean",
            &[
                "--roi",
                &roi,
                input.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
        )
    };
    let full = clean(&plain, "full.ply");
    let part = clean(&copc, "part.ply");
    let read = &part["copc_read"];
    let decoded = read["points_decoded"].as_u64().unwrap();
    // Three reads (bounds and sample, ROI and ground, the write), each of the nodes meeting the
    // region only.
    assert!(decoded < 3 * 500_000 * 3 / 4, "{read}");
    assert!(read["nodes"].as_u64() < read["of_nodes"].as_u64(), "{read}");
    assert!(part["points_in"].as_u64() < full["points_in"].as_u64());
    for st in part["stages"].as_array().unwrap() {
        assert!(st["points_decoded"].as_u64().unwrap() < 500_000, "{st}");
    }
    // The ROI's points are the same; the kept monument within 5 % (the sample, and the
    // parameters measured on it, come from the region instead of the whole mosaic: 2.2 % on this
    // mosaic, docs/formats.md).
    assert_eq!(part["points_roi"], full["points_roi"]);
    let (kf, kp) = (
        full["points_kept"].as_f64().unwrap(),
        part["points_kept"].as_f64().unwrap(),
    );
    assert!((kf - kp).abs() <= 0.05 * kf, "kept {kp} vs {kf}");

    // Exactly the cleaning of the region's points read in full.
    let cut = region_cut(&copc, [x, y], 40.0, &dir.path().join("cut.las"));
    let same = clean(&cut, "cut.ply");
    for k in ["points_in", "points_roi", "points_kept", "plane", "roi"] {
        assert_eq!(same[k], part[k], "{k}");
    }
}

/// The points of `copc` within `half` of `c` in x and y (every z), written as LAS to `out`: the
/// region a box read decodes, read in full by whatever reads `out`.
fn region_cut(copc: &Path, c: [f64; 2], half: f64, out: &Path) -> PathBuf {
    let src = zedi::io::open(copc).unwrap();
    let region = Region::xy([c[0] - half, c[1] - half, c[0] + half, c[1] + half]);
    let bounded = within(src.as_ref(), region).unwrap().unwrap();
    let mut w = zedi::io::write::create(
        out,
        zedi::io::write::OutFormat::Las,
        zedi::io::Source::meta(&bounded),
        &zedi::io::write::WriteOptions::default(),
    )
    .unwrap();
    let mut o = StreamOptions::with_threads(2);
    o.columns = zedi::cloud::Columns::ALL;
    o.columns.las_records = true;
    for_each_chunk(&bounded, &o, |c| w.write(c)).unwrap();
    w.finish().unwrap();
    out.to_path_buf()
}

/// `zedi run --roi BOX` on a COPC mosaic reads only the nodes meeting the box grown to twice its
/// size, as `zedi clean --roi` does: report.json's `copc_read` says how many points that was, and
/// every figure is that of the region read in full (the same damage, volumes and points to the
/// last digit). Against the whole plain LAZ read in full the ROI's points are the same; the
/// figures differ by what the region's sample changes in the cleaning (docs/formats.md).
#[test]
fn run_roi_on_copc_reads_the_regions_nodes_and_gives_the_region_reads_figures() {
    let dir = tempfile::tempdir().unwrap();
    let (copc, plain, [x, y]) = synth_mosaic(dir.path());
    let reference = dir.path().join("m.sites/site-01.profile.toml");
    let roi = format!("{},{},{},{}", x - 20.0, x + 20.0, y - 20.0, y + 20.0);
    let run = |input: &Path, out: &str| {
        let out = dir.path().join(out);
        let r = zedi_run(input, &reference, &out, &["--quiet", "--roi", &roi]);
        // 0 or 5 (unreliable): the report is written either way.
        assert!(matches!(r.status.code(), Some(0 | 5)), "{}", stderr(&r));
        let text = std::fs::read_to_string(out.join("report.json")).unwrap();
        serde_json::from_str::<serde_json::Value>(&text).unwrap()
    };
    let full = run(&plain, "full");
    let part = run(&copc, "part");
    let cut = region_cut(&copc, [x, y], 40.0, &dir.path().join("cut.las"));
    let same = run(&cut, "cut");
    let read = &part["copc_read"];
    assert!(full.get("copc_read").is_none());
    assert_eq!(read["of_points"], 500_000, "{read}");
    // Two reads (bounds and sample; ROI and ground), each of the region's nodes only.
    let decoded = read["points_decoded"].as_u64().unwrap();
    assert!(decoded < 2 * 500_000 * 3 / 4, "{read}");
    assert!(read["nodes"].as_u64() < read["of_nodes"].as_u64(), "{read}");
    assert!(part["points"]["input"].as_u64() < full["points"]["input"].as_u64());
    for k in [
        "damage_percent",
        "damage_percent_interval",
        "volume_m3",
        "measured_volume_m3",
        "placement",
        "plane",
    ] {
        assert_eq!(part[k], same[k], "{k}");
    }
    assert_eq!(part["points"]["roi"], full["points"]["roi"]);
    assert_eq!(part["points"], same["points"]);
    let (df, dp) = (
        full["damage_percent"].as_f64().unwrap(),
        part["damage_percent"].as_f64().unwrap(),
    );
    eprintln!("run --roi: damage {dp} % from the COPC box read, {df} % from the full read; decoded {decoded} of 2 × 500000");
    assert!((df - dp).abs() < 1.0, "damage {dp} vs {df}");
}

/// A hierarchy that lies (a node beyond the end of the file, more points than the header, a
/// node outside the octree) or a truncated file: one line naming the file, exit 1, no panic.
#[test]
fn a_lying_hierarchy_or_a_truncated_copc_is_refused_in_one_line() {
    let good = copc_of(&survey_records(20_000), 1_000);
    let page = page_at(&good);
    let len = good.len();
    let entry = |b: &mut Vec<u8>, field: usize, v: &[u8]| {
        // The second entry: key (16 bytes), offset (8), bytes (4), points (4).
        let at = page + 32 + field;
        b[at..at + v.len()].copy_from_slice(v);
    };
    let mut beyond = good.clone();
    entry(&mut beyond, 16, &(len as u64 + 100).to_le_bytes());
    let mut more = good.clone();
    entry(&mut more, 28, &(1_000_000i32).to_le_bytes());
    let mut outside = good.clone();
    entry(&mut outside, 4, &(1_000i32).to_le_bytes());
    let mut huge = good.clone();
    entry(&mut huge, 0, &(40i32).to_le_bytes());
    let cases = [
        ("beyond", beyond, "outside the file"),
        ("more", more, "the hierarchy lists"),
        ("outside", outside, "outside the octree"),
        ("level", huge, "outside the octree"),
        ("cut-evlr", good[..len - 40].to_vec(), ""),
        ("cut-points", good[..len / 2].to_vec(), ""),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (name, bytes, says) in cases {
        let path = dir.path().join(format!("{name}.copc.laz"));
        std::fs::write(&path, bytes).unwrap();
        let out = dir.path().join(format!("{name}.ply"));
        for args in [
            vec!["info", "--summary", path.to_str().unwrap()],
            vec![
                "clean",
                "--roi",
                "691100,691150,2340100,2340150",
                path.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
        ] {
            let (code, err) = run(&args);
            assert_eq!(code, Some(1), "{name} {args:?}: {err}");
            assert_eq!(err.trim().lines().count(), 1, "{name}: {err}");
            assert!(err.contains(&format!("{name}.copc.laz")), "{name}: {err}");
            assert!(err.contains(says), "{name}: {err}");
            assert!(!err.contains("panicked"), "{name}: {err}");
        }
    }
}

/// Reads `bytes` as a file in full and, when it opens as COPC, within a box: any outcome but a
/// panic is acceptable (the stream turns a decoder's panic into an error).
fn read_both(bytes: &[u8]) {
    let (_d, path) = file("f.copc.laz", bytes);
    let Ok(src) = zedi::io::open(&path) else {
        return;
    };
    let mut o = StreamOptions::with_threads(2);
    o.chunk_points = 500;
    let _ = for_each_chunk(src.as_ref(), &o, |_| Ok(()));
    let region = Region::xy([691_100.0, 2_340_100.0, 691_160.0, 2_340_170.0]);
    if let Ok(Some(b)) = within(src.as_ref(), region) {
        let _ = for_each_chunk(&b, &o, |c| {
            assert!((0..c.len()).all(|i| region.contains(c.absolute(i))));
            Ok(())
        });
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(32),
        rng_seed: proptest::test_runner::RngSeed::Fixed(
            std::env::var("PROPTEST_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(1),
        ),
        failure_persistence: None,
        ..proptest::prelude::ProptestConfig::default()
    })]

    /// Edits in the header, the info VLR and the hierarchy page, or a cut anywhere: no panic.
    #[test]
    fn mutated_or_truncated_copc_does_not_panic(
        cut in 0.0f64..1.0,
        edits in proptest::collection::vec((0.0f64..1.0, 0u8..3, proptest::prelude::any::<u8>()), 1..12),
    ) {
        static GOOD: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
        let good = GOOD.get_or_init(|| copc_of(&survey_records(8_000), 500));
        let page = page_at(good);
        let mut b = good.clone();
        for (pos, part, val) in edits {
            let (lo, hi) = match part {
                0 => (0, 375),
                1 => (375, 375 + 54 + 160),
                _ => (page, b.len()),
            };
            let i = lo + ((pos * (hi - lo) as f64) as usize).min(hi - lo - 1);
            b[i] = val;
        }
        read_both(&b);
        read_both(&good[..(good.len() as f64 * cut) as usize]);
    }
}

/// Whether `python3` has copc-lib, laspy and lazrs (for `tools/copclib_copc.py`); says what is
/// skipped when not.
fn copclib() -> bool {
    let ok = std::process::Command::new("python3")
        .args(["-c", "import copclib, laspy, lazrs"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        eprintln!("skipped: python3 with copclib, laspy and lazrs is absent (pip install copclib laspy lazrs)");
    }
    ok
}

/// `(x, y, z)` on the 0.01 grid, and intensity, of every point of `src` inside `keep`, sorted:
/// the same for two files of the same points in any order and with any origin.
fn grid_points(src: &dyn zedi::io::Source, keep: impl Fn([f64; 3]) -> bool) -> Vec<[i64; 4]> {
    let mut v: Vec<[i64; 4]> = stream(src, keep)
        .into_iter()
        .map(|(p, i)| {
            let g = p.map(|c| (c * 100.0).round() as i64);
            [g[0], g[1], g[2], i64::from(i)]
        })
        .collect();
    v.sort_unstable();
    v
}

/// A COPC file of an outside writer, copc-lib (`tools/copclib_copc.py`), of a real survey:
/// autzen_trim.laz of ../shared/data, 110 000 points in feet, its CRS in the file's second EVLR.
/// zedi recognises it, reports its CRS, reads the points of the original; a box read decodes only
/// the nodes meeting the box and streams what the full read holds in it, and `zedi clean --roi`
/// gives the figures of that region read in full.
#[test]
fn a_copc_file_of_copc_lib_reads_as_its_source() {
    let Some(data) = shared_data() else {
        return;
    };
    if !copclib() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let copc = dir.path().join("autzen.copc.laz");
    let source = data.join("autzen_trim.laz");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/copclib_copc.py");
    let out = std::process::Command::new("python3")
        .arg(&script)
        .arg(&source)
        .arg(&copc)
        .arg("5000")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j = info_json(&[copc.to_str().unwrap()]);
    let original = info_json(&[source.to_str().unwrap()]);
    assert_eq!(j["copc"], true);
    assert_eq!(j["points"], 110_000);
    assert!(j["copc_hierarchy"]["levels"].as_u64().unwrap() >= 3, "{j}");
    assert_eq!(j["srs"]["name"], original["srs"]["name"]);
    assert_eq!(j["srs"]["wkt"], original["srs"]["wkt"]);
    assert_eq!(
        j["classification_counts"],
        original["classification_counts"]
    );

    let full = zedi::io::open(&copc).unwrap();
    let theirs = zedi::io::open(&source).unwrap();
    assert!(grid_points(full.as_ref(), |_| true) == grid_points(theirs.as_ref(), |_| true));
    let region = Region::xy([636_300.0, 849_000.0, 636_700.0, 849_400.0]);
    let bounded = within(full.as_ref(), region).unwrap().expect("a COPC file");
    let got = stream(&bounded, |_| true);
    assert!(!got.is_empty());
    assert_eq!(got, stream(full.as_ref(), |p| region.contains(p)));
    let s = bounded.selection();
    // A box of 14 % of the survey's area: the nodes meeting it, with the upper levels that
    // sample the whole survey, hold 57 % of its points (copc-lib's nodes of up to 5 000 points).
    assert!(s.points < 110_000 * 3 / 4 && s.nodes < s.of_nodes, "{s:?}");
    assert_eq!(bounded.decoded_points(), s.points);

    let roi = "636400,636600,849100,849300";
    let clean = |input: &Path, out: &str| {
        let out = dir.path().join(out);
        zedi_json(
            "clean",
            &[
                "--roi",
                roi,
                input.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
        )
    };
    let part = clean(&copc, "part.ply");
    let cut = region_cut(
        &copc,
        [636_500.0, 849_200.0],
        200.0,
        &dir.path().join("cut.las"),
    );
    let same = clean(&cut, "cut.ply");
    // Two decodes of the region (the cleaning's first pass spills what it decoded beside the
    // output and its second reads that; the third, writing, decodes again), and the first node
    // again for a typical point (the units in feet are checked against the coordinates' size).
    let decoded = part["copc_read"]["points_decoded"].as_u64().unwrap();
    assert!(
        (2 * s.points..=2 * s.points + 5_000).contains(&decoded),
        "{decoded} vs {s:?}"
    );
    for k in ["points_in", "points_roi", "points_kept", "roi"] {
        assert_eq!(same[k], part[k], "{k}");
    }
    // The same plane, up to the f32 rounding of coordinates relative to another origin (the cut
    // file's first points choose its own).
    let (a, b) = (&part["plane"], &same["plane"]);
    assert_eq!(a["inliers"], b["inliers"]);
    let close = |x: &serde_json::Value, y: &serde_json::Value, tol: f64| {
        (x.as_f64().unwrap() - y.as_f64().unwrap()).abs() < tol
    };
    assert!(
        (0..3).all(|i| close(&a["normal"][i], &b["normal"][i], 1e-6)),
        "{a} vs {b}"
    );
    // 0.1 mm at 732 m: the f32 rounding (ulp 61 µm there).
    assert!(close(&a["offset"], &b["offset"], 1e-4), "{a} vs {b}");
}
