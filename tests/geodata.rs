//! Faithful geodata (issue 15): LAS/LAZ written from the source's header keep every field of
//! every point, the extra bytes and the CRS; what a chosen target cannot hold is named; the CRS
//! of the shared files is reported.

use std::path::Path;

use crate::util::*;

/// An extra-bytes descriptor (LASF_Spec 4, 192 bytes): `data_type` (3 = u16, 9 = f32), `name`.
fn extra_bytes_descriptor(data_type: u8, name: &str) -> Vec<u8> {
    let mut d = vec![0u8; 192];
    d[2] = data_type;
    d[4..4 + name.len()].copy_from_slice(name.as_bytes());
    d
}

const WKT: &str = r#"PROJCS["RGF93 v1 / Lambert-93",GEOGCS["RGF93 v1",DATUM["Reseau_Geodesique_Francais_1993_v1",SPHEROID["GRS 1980",6378137,298.257222101]],PRIMEM["Greenwich",0],UNIT["degree",0.0174532925199433]],PROJECTION["Lambert_Conformal_Conic_2SP"],UNIT["metre",1,AUTHORITY["EPSG","9001"]],AUTHORITY["EPSG","2154"]]"#;

/// A LAS 1.4 file of point format `pf` with 6 extra bytes (Deviation u16, Reflectance f32), a
/// WKT CRS, and points whose every field varies (classes up to 255, 15 returns, scanner
/// channels, flags, scan angles, GPS time, colour, NIR).
fn las14(path: &Path, pf: u8, n: u32) {
    let mut b = las::Builder::from((1, 4));
    b.point_format = las::point::Format::new(pf).unwrap();
    b.point_format.extra_bytes = 6;
    b.generating_software = "zedi tests".into();
    b.transforms = las::Vector {
        x: las::Transform {
            scale: 0.001,
            offset: 651_000.0,
        },
        y: las::Transform {
            scale: 0.001,
            offset: 6_862_000.0,
        },
        z: las::Transform {
            scale: 0.0005,
            offset: 0.0,
        },
    };
    let mut data = extra_bytes_descriptor(3, "Deviation");
    data.extend(extra_bytes_descriptor(9, "Reflectance"));
    b.vlrs.push(las::Vlr {
        user_id: "LASF_Spec".into(),
        record_id: 4,
        description: "extra bytes".into(),
        data,
    });
    let mut header = b.into_header().unwrap();
    header.set_wkt_crs(WKT.as_bytes().to_vec()).unwrap();
    let mut w = las::Writer::from_path(path, header).unwrap();
    for i in 0..n {
        let h = i.wrapping_mul(2_654_435_761);
        let returns = 1 + (h % 15) as u8;
        let mut extra = ((h % 5000) as u16).to_le_bytes().to_vec();
        extra.extend((i as f32 * 0.25).to_le_bytes());
        let p = las::Point {
            x: 651_000.0 + f64::from(h % 100_000) * 0.001,
            y: 6_862_000.0 + f64::from((h >> 7) % 100_000) * 0.001,
            z: 20.0 + f64::from(i % 4000) * 0.0005,
            intensity: (h >> 3) as u16,
            return_number: 1 + (h >> 5) as u8 % returns,
            number_of_returns: returns,
            scan_direction: if h & 1 == 0 {
                las::point::ScanDirection::LeftToRight
            } else {
                las::point::ScanDirection::RightToLeft
            },
            is_edge_of_flight_line: h & 2 != 0,
            classification: las::point::Classification::new(
                [2, 6, 65, 200, 31, 32][(i % 6) as usize],
            )
            .unwrap(),
            is_synthetic: h & 4 != 0,
            is_key_point: h & 8 != 0,
            is_withheld: h & 16 != 0,
            is_overlap: h & 32 != 0,
            scanner_channel: (h >> 9) as u8 & 3,
            scan_angle: ((h % 3000) as f32 - 1500.0) * 0.006,
            user_data: (h >> 11) as u8,
            point_source_id: (h >> 13) as u16,
            gps_time: Some(3.0e8 + f64::from(i) * 1e-5),
            color: (pf != 6).then(|| las::Color::new(h as u16, (h >> 4) as u16, (h >> 8) as u16)),
            waveform: None,
            nir: (pf == 8).then_some((h >> 2) as u16),
            extra_bytes: extra,
        };
        w.write_point(p).unwrap();
    }
    w.close().unwrap();
}

fn run_ok(args: &[&str]) -> String {
    let out = zedi(args);
    assert_eq!(out.status.code(), Some(0), "{args:?}: {}", stderr(&out));
    stderr(&out)
}

/// `zedi info --json --quiet FILE`, parsed.
fn info(path: &Path) -> serde_json::Value {
    info_with(path, &[])
}

/// `zedi info --json --quiet EXTRA… FILE`, required to succeed, parsed.
fn info_with(path: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["info", "--json", "--quiet"];
    args.extend_from_slice(extra);
    args.push(path.to_str().unwrap());
    let out = zedi(&args);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn read_all(path: &Path) -> (las::Header, las::PointData) {
    let mut r = las::Reader::from_path(path).unwrap();
    let d = r.read_all().unwrap();
    (r.header().clone(), d)
}

#[test]
fn las14_formats_6_7_8_survive_laz_and_back_bit_for_bit() {
    for pf in [6u8, 7, 8] {
        let dir = tempfile::tempdir().unwrap();
        let src = dir.path().join("in.las");
        let laz = dir.path().join("mid.laz");
        let back = dir.path().join("back.las");
        las14(&src, pf, 20_000);
        let s = |p: &Path| p.to_str().unwrap().to_string();
        let w1 = run_ok(&["convert", &s(&src), &s(&laz)]);
        let w2 = run_ok(&["convert", &s(&laz), &s(&back)]);
        assert!(
            !w1.contains("warning") && !w2.contains("warning"),
            "{w1}{w2}"
        );
        let (ha, a) = read_all(&src);
        let (hl, l) = read_all(&laz);
        let (hb, b) = read_all(&back);
        assert!(hl.point_format().is_compressed);
        for (h, d) in [(&hl, &l), (&hb, &b)] {
            assert_eq!(h.version(), ha.version(), "format {pf}");
            assert_eq!(h.point_format().to_u8().unwrap(), pf);
            assert_eq!(h.point_format().extra_bytes, 6);
            assert_eq!(h.transforms(), ha.transforms());
            assert_eq!(d.len(), a.len());
            // Every field of every point: the records are the same bytes.
            assert!(
                d.raw_bytes() == a.raw_bytes(),
                "format {pf}: records differ"
            );
            assert_eq!(h.get_wkt_crs_bytes(), ha.get_wkt_crs_bytes(), "format {pf}");
            let eb = |h: &las::Header| {
                h.all_vlrs()
                    .find(|v| v.user_id == "LASF_Spec" && v.record_id == 4)
                    .map(|v| v.data.clone())
            };
            assert_eq!(eb(h), eb(&ha));
            assert_eq!(h.bounds(), ha.bounds());
            assert_eq!(h.number_of_points(), ha.number_of_points());
        }
        let pts: Vec<las::Point> = b.points().map(Result::unwrap).collect();
        assert!(pts.iter().any(|p| u8::from(p.classification) == 200));
        assert!(pts
            .iter()
            .any(|p| p.number_of_returns > 7 && p.scanner_channel > 0));
        let info = info(&back);
        assert_eq!(info["srs"]["epsg"], 2154);
        assert_eq!(info["srs"]["units"]["horizontal"]["name"], "metre");
        let props: Vec<&str> = info["properties"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        assert!(props.ends_with(&["Deviation", "Reflectance"]), "{props:?}");
    }
}

#[test]
fn a_legacy_target_names_what_it_cannot_hold() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("in.las");
    let out = dir.path().join("out.las");
    las14(&src, 8, 600);
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let w = run_ok(&["convert", &s(&src), &s(&out), "--las-version", "1.2"]);
    for what in [
        "cannot hold NIR",
        "classes above 31",
        "return numbers above 5",
        "scanner channel",
        "overlap flag",
    ] {
        assert!(w.contains(what), "no warning about {what}: {w}");
    }
    let (h, d) = read_all(&out);
    assert_eq!(
        (h.version().minor, h.point_format().to_u8().unwrap()),
        (2, 3)
    );
    assert_eq!(h.point_format().extra_bytes, 6, "extra bytes are kept");
    assert_eq!(d.len(), 600);
    // GPS time, colour and the extra bytes survive a change of format.
    let (_, a) = read_all(&src);
    let pa: Vec<las::Point> = a.points().map(Result::unwrap).collect();
    let pb: Vec<las::Point> = d.points().map(Result::unwrap).collect();
    for (p, q) in pa.iter().zip(&pb) {
        assert_eq!((p.x, p.y, p.z), (q.x, q.y, q.z));
        assert_eq!(
            (p.gps_time, p.color, &p.extra_bytes),
            (q.gps_time, q.color, &q.extra_bytes)
        );
        assert_eq!(
            (p.intensity, p.user_data, p.point_source_id),
            (q.intensity, q.user_data, q.point_source_id)
        );
        let c = u8::from(p.classification);
        if !p.is_overlap && c <= 31 {
            assert_eq!(u8::from(q.classification), c);
        }
        assert_eq!(
            (p.is_synthetic, p.is_key_point, p.is_withheld),
            (q.is_synthetic, q.is_key_point, q.is_withheld)
        );
    }
    // And back to 1.4: the WKT is still there.
    let up = dir.path().join("up.las");
    run_ok(&["convert", &s(&out), &s(&up), "--point-format", "7"]);
    let (hu, _) = read_all(&up);
    assert_eq!(hu.version().minor, 4);
    assert!(hu.get_wkt_crs_bytes().is_some());
}

#[test]
fn ply_to_las_says_what_it_adds() {
    let c = cloud(200, 690_000.0, 2_340_000.0);
    let (dir, ply) = file("in.ply", &ply_bytes(&c, "binary_little_endian", "double"));
    let las = dir.path().join("out.las");
    let w = run_ok(&["convert", ply.to_str().unwrap(), las.to_str().unwrap()]);
    assert!(w.contains("adds return 1 of 1"), "{w}");
    assert!(w.contains("LAS written from ply-binary-le"), "{w}");
}

#[test]
fn info_reports_the_crs_of_the_shared_files() {
    let Some(dir) = shared_data() else { return };
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap();
    let epsg = |name: &str| match name {
        "NAD83 / UTM zone 12N" => Some(26912),
        "NAD83(CSRS) / MTM zone 7" => Some(2949),
        "WGS 84" => Some(4326),
        _ => None,
    };
    let mut with_crs = 0;
    for entry in manifest.as_array().unwrap() {
        if entry["kind"] != "las" {
            continue;
        }
        let name = entry["file"].as_str().unwrap();
        let v = info(&dir.join(name));
        match entry["crs"].as_str() {
            None => assert!(v["srs"].is_null(), "{name}: {}", v["srs"]),
            Some(crs) => {
                with_crs += 1;
                let srs = &v["srs"];
                assert!(srs.is_object(), "{name}: no srs");
                match epsg(crs) {
                    Some(code) => assert_eq!(srs["epsg"], code, "{name}"),
                    None => assert_eq!(srs["name"], crs, "{name}"),
                }
            }
        }
    }
    assert_eq!(with_crs, 6);
}

/// `zedi info` names the units a cloud in feet is measured in (tests/units.rs: how it is
/// measured), without the warning the measuring commands give.
#[test]
fn info_names_the_units_of_a_cloud_in_feet() {
    let Some(dir) = shared_data() else { return };
    let out = zedi(&["info", dir.join("autzen_trim.laz").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0));
    let w = stderr(&out);
    assert!(!w.contains("coordinates"), "{w}");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("crs ") && text.contains("foot"), "{text}");
    assert!(
        text.contains("units       foot, 0.3048 m each, from the CRS: measured in metres"),
        "{text}"
    );
}

/// Converts the shared file `name` to LAS in a temporary directory: (the directory, the source,
/// the output, the warnings); `None` when ../shared/data is absent.
fn convert_shared(
    name: &str,
) -> Option<(
    tempfile::TempDir,
    std::path::PathBuf,
    std::path::PathBuf,
    String,
)> {
    let src = shared_data()?.join(name);
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("out.las");
    let w = run_ok(&["convert", src.to_str().unwrap(), out.to_str().unwrap()]);
    Some((t, src, out, w))
}

#[test]
fn convert_carries_the_crs_of_a_shared_file() {
    let Some((_t, src, out, _)) = convert_shared("lidR_MixedConifer.laz") else {
        return;
    };
    let (ha, a) = read_all(&src);
    let (hb, b) = read_all(&out);
    assert!(a.raw_bytes() == b.raw_bytes());
    let keys = |h: &las::Header| {
        h.all_vlrs()
            .filter(|v| v.is_crs())
            .map(|v| (v.record_id, v.data.clone()))
            .collect::<Vec<_>>()
    };
    assert_eq!(keys(&ha), keys(&hb));
    assert_eq!(info(&out)["srs"]["epsg"], 26912);
}

#[test]
fn synth_las_records_utm_46n() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("scene.las");
    run_ok(&[
        "synth",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
        "--points",
        "20000",
    ]);
    let srs = &info(&out)["srs"];
    assert_eq!(srs["epsg"], 32646, "{srs}");
    assert_eq!(srs["units"]["horizontal"]["name"], "metre");
}

/// `zedi info --summary` answers from the header: a LAZ whose compressed points are garbage
/// still gets its count, bounds, dimensions and CRS.
#[test]
fn info_summary_reads_no_point() {
    let c = cloud(5000, 690_000.0, 2_340_000.0);
    let mut bytes = las_bytes(&c, true);
    let start = u32::from_le_bytes(bytes[96..100].try_into().unwrap()) as usize;
    // Keep the chunk-table offset and the table (at the end), spoil the chunk between.
    let end = bytes.len() - 64;
    for b in &mut bytes[start + 8 + 100..end] {
        *b = 0xA5;
    }
    let (_d, path) = file("spoilt.laz", &bytes);
    let full = zedi(&["info", "--json", "--quiet", path.to_str().unwrap()]);
    // (That header was written by the las crate, which rounds maxima up a grid step; zedi's
    // LAS writer writes the stored integers' bounds: see header_bounds_are_the_data_bounds.)
    assert_ne!(full.status.code(), Some(0), "the points are unreadable");
    let v = info_with(&path, &["--summary"]);
    assert_eq!(v["summary"], true);
    assert_eq!(v["points"], 5000);
    // Not even the origin's sample was decoded; the pristine file says the same.
    assert_eq!(v["decoded_points"], 0);
    let (_d1, good) = file("good.laz", &las_bytes(&c, true));
    let g = info_with(&good, &["--summary"]);
    for k in ["points", "bounds", "properties", "srs", "returns", "origin"] {
        assert_eq!(v[k], g[k], "{k}");
    }
    // The full read decodes the sample (1024) and every record.
    assert_eq!(info(&good)["decoded_points"], 1024 + 5000);
    let min_x = c.pts.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
    // The header's (written by the las crate from unrounded coordinates: within a scale step).
    assert!(
        (v["bounds"]["min"][0].as_f64().unwrap() - min_x).abs() <= 1.5e-3,
        "{} vs {min_x}",
        v["bounds"]
    );
    // Text formats have no such header.
    let (_d2, xyz) = file("p.xyz", &xyz_bytes(&c));
    let out = zedi(&["info", "--summary", xyz.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
}

/// A LAZ chunk table that declares billions of chunks is refused before the decompressor
/// allocates for them.
#[test]
fn a_lying_laz_chunk_table_is_one_error() {
    let c = cloud(500, 690_000.0, 2_340_000.0);
    let mut bytes = las_bytes(&c, true);
    let start = u32::from_le_bytes(bytes[96..100].try_into().unwrap()) as usize;
    let table = i64::from_le_bytes(bytes[start..start + 8].try_into().unwrap()) as usize;
    bytes[table + 4..table + 8].copy_from_slice(&0xA5A5_A5A5u32.to_le_bytes());
    let (_d, path) = file("lying.laz", &bytes);
    for args in [vec!["info"], vec!["info", "--summary"]] {
        let mut a = args.clone();
        a.push(path.to_str().unwrap());
        let out = zedi(&a);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(err.contains("chunk table declares"), "{err}");
    }
}

/// lidR_Topography.laz (LAS 1.2) has points with 6 returns: the 1.2 header counts five, so
/// they are clamped with a warning rather than failing the write.
#[test]
fn six_returns_in_las_1_2_are_named() {
    let Some((_t, src, out, w)) = convert_shared("lidR_Topography.laz") else {
        return;
    };
    assert!(w.contains("12 points had return numbers above 5"), "{w}");
    assert_eq!(read_all(&out).1.len(), read_all(&src).1.len());
}

/// The header's bounds are those of the stored points (the las crate alone rounds the maxima up
/// to the next grid step when (max − offset) / scale lands a hair above an integer).
#[test]
fn header_bounds_are_the_data_bounds() {
    let c = cloud(20_000, 690_000.0, 2_340_000.0);
    let (dir, src) = file("in.las", &las_bytes(&c, false));
    for out in ["out.las", "out.laz"] {
        let out = dir.path().join(out);
        run_ok(&["convert", src.to_str().unwrap(), out.to_str().unwrap()]);
        let (h, d) = read_all(&out);
        let fold = |v: Vec<f64>| {
            v.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                })
        };
        let b = h.bounds();
        for (k, (lo, hi)) in [
            fold(d.x().collect()),
            fold(d.y().collect()),
            fold(d.z().collect()),
        ]
        .into_iter()
        .enumerate()
        {
            let (hlo, hhi) = [(b.min.x, b.max.x), (b.min.y, b.max.y), (b.min.z, b.max.z)][k];
            assert_eq!((hlo, hhi), (lo, hi), "axis {k}");
        }
    }
}

/// The full read counts classes and returns from the records (checked against the las crate's
/// own decoding), for the 1.4 layout (4 + 4 bits) and the legacy one (3 + 3 bits); --summary
/// gives the header's points by return. (Extra-byte names: las14_formats_6_7_8_survive….)
#[test]
fn info_counts_classes_and_returns() {
    let d = tempfile::tempdir().unwrap();
    let p14 = d.path().join("f7.las");
    las14(&p14, 7, 3000);
    let legacy = d.path().join("f1.laz");
    let mut b = las::Builder::from((1, 2));
    b.point_format = las::point::Format::new(1).unwrap();
    b.point_format.is_compressed = true;
    let mut w = las::Writer::from_path(&legacy, b.into_header().unwrap()).unwrap();
    for i in 0..700u32 {
        // The las crate writes at most 5 returns into a LAS 1.2 file.
        let n = 1 + (i % 5) as u8;
        w.write_point(las::Point {
            x: f64::from(i),
            y: 1.0,
            z: 2.0,
            return_number: 1 + (i / 5 % 5) as u8 % n,
            number_of_returns: n,
            classification: las::point::Classification::new([1, 2, 9, 31][i as usize % 4]).unwrap(),
            gps_time: Some(0.0),
            ..Default::default()
        })
        .unwrap();
    }
    w.close().unwrap();
    for (path, max) in [(&p14, 15), (&legacy, 7)] {
        let (h, data) = read_all(path);
        let mut classes = std::collections::BTreeMap::<String, u64>::new();
        let (mut by_r, mut by_n) = (vec![0u64; max], vec![0u64; max]);
        for p in data.points() {
            let p = p.unwrap();
            *classes
                .entry(u8::from(p.classification).to_string())
                .or_default() += 1;
            by_r[usize::from(p.return_number) - 1] += 1;
            by_n[usize::from(p.number_of_returns) - 1] += 1;
        }
        let v = info(path);
        let name = path.display();
        assert_eq!(
            v["classification_counts"],
            serde_json::json!(classes),
            "{name}"
        );
        assert_eq!(v["returns"]["by_return"], serde_json::json!(by_r), "{name}");
        assert_eq!(
            v["returns"]["by_number_of_returns"],
            serde_json::json!(by_n),
            "{name}"
        );
        assert_eq!(v["returns"]["return_number_zero"], 0, "{name}");
        let s = info_with(path, &["--summary"]);
        let header: Vec<u64> = (1..=if max == 15 { 15 } else { 5 })
            .map(|r| h.number_of_points_by_return(r).unwrap_or(0))
            .collect();
        assert_eq!(
            s["returns"]["by_return"],
            serde_json::json!(header),
            "{name}"
        );
        assert!(s["classification_counts"].is_null(), "{name}");
    }
}

/// The shared LAS/LAZ files: the classes, the share of multi-return pulses and the extra-byte
/// names `zedi info` reports are those of the data's manifest (computed with laspy).
#[test]
fn info_counts_of_the_shared_files_match_their_manifest() {
    let Some(dir) = shared_data() else { return };
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap();
    for entry in manifest.as_array().unwrap() {
        if entry["kind"] != "las" {
            continue;
        }
        let name = entry["file"].as_str().unwrap();
        let v = info(&dir.join(name));
        assert_eq!(v["classification_counts"], entry["classes"], "{name}");
        let by_n: Vec<u64> = v["returns"]["by_number_of_returns"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n.as_u64().unwrap())
            .collect();
        let multi = by_n[1..].iter().sum::<u64>() as f64 / v["points"].as_f64().unwrap();
        let want = entry["multi_return_fraction"].as_f64().unwrap();
        assert!((multi - want).abs() <= 5e-4, "{name}: {multi} vs {want}");
        for dim in entry["extra_dims"].as_array().unwrap() {
            let props = v["properties"].as_array().unwrap();
            assert!(props.contains(dim), "{name}: {dim} not in {props:?}");
        }
    }
}

/// Every EVLR of a LAS file, as (user id, record id, data), parsed from its bytes (the `las`
/// crate 0.11 reads only the first).
fn evlrs_of(path: &Path) -> Vec<(String, u16, Vec<u8>)> {
    let bytes = std::fs::read(path).unwrap();
    let e = las::raw::Header::read_from(&bytes[..])
        .unwrap()
        .evlr
        .unwrap();
    let mut read = &bytes[e.start_of_first_evlr as usize..];
    (0..e.number_of_evlrs)
        .map(|_| {
            let v = las::raw::Vlr::read_from(&mut read, true).unwrap();
            let id = String::from_utf8_lossy(&v.user_id)
                .trim_end_matches('\0')
                .to_string();
            (id, v.record_id, v.data)
        })
        .collect()
}

/// A CRS in the second EVLR (as copc-lib writes it, after the COPC hierarchy) is found, and
/// every EVLR survives LAS → LAZ → LAS byte for byte: the `las` crate alone reads the first
/// EVLR only.
#[test]
fn every_evlr_is_read_and_kept() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("two.las");
    let mut b = las::Builder::from((1, 4));
    b.point_format = las::point::Format::new(6).unwrap();
    b.has_wkt_crs = true;
    let t = |offset: f64| las::Transform {
        scale: 0.001,
        offset,
    };
    b.transforms = las::Vector {
        x: t(651_000.0),
        y: t(6_862_000.0),
        z: t(0.0),
    };
    b.evlrs.push(las::Vlr {
        user_id: "zedi-test".into(),
        record_id: 7,
        description: "first".into(),
        data: vec![1, 2, 3, 4, 5],
    });
    b.evlrs.push(las::Vlr {
        user_id: "LASF_Projection".into(),
        record_id: 2112,
        description: "WKT".into(),
        data: WKT.as_bytes().to_vec(),
    });
    let mut w = las::Writer::from_path(&src, b.into_header().unwrap()).unwrap();
    for i in 0..100 {
        w.write_point(las::Point {
            x: 651_000.0 + f64::from(i),
            y: 6_862_000.0,
            z: 20.0,
            gps_time: Some(0.0),
            ..Default::default()
        })
        .unwrap();
    }
    w.close().unwrap();
    let want = evlrs_of(&src);
    assert_eq!(want.len(), 2);
    assert_eq!(info(&src)["srs"]["epsg"], 2154);
    let laz = dir.path().join("mid.laz");
    let back = dir.path().join("back.las");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    run_ok(&["convert", &s(&src), &s(&laz)]);
    run_ok(&["convert", &s(&laz), &s(&back)]);
    for p in [&laz, &back] {
        assert_eq!(evlrs_of(p), want, "{}", p.display());
        assert_eq!(info(p)["srs"]["epsg"], 2154, "{}", p.display());
    }
}
