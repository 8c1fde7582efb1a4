//! Helpers shared by the integration tests: file builders, a collector, and the binary runner.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use zedi::stream::{for_each_chunk, StreamOptions};

/// A small cloud to write in any format.
#[derive(Debug, Clone, PartialEq)]
pub struct Cloud {
    pub pts: Vec<[f64; 3]>,
    pub rgb: Option<Vec<[u8; 3]>>,
}

/// A deterministic cloud of `n` points around (`x0`, `y0`), with colours.
pub fn cloud(n: usize, x0: f64, y0: f64) -> Cloud {
    let mut s = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let pts = (0..n)
        .map(|_| {
            // Quantised to 1 mm so every format (LAS at 0.001, text with 3 decimals) holds it exactly.
            let q = |v: f64| (v * 1000.0).round() / 1000.0;
            [
                q(x0 + 100.0 * next()),
                q(y0 + 100.0 * next()),
                q(30.0 * next()),
            ]
        })
        .collect();
    let rgb = (0..n)
        .map(|i| [(i % 256) as u8, (i * 7 % 256) as u8, 255 - (i % 256) as u8])
        .collect();
    Cloud {
        pts,
        rgb: Some(rgb),
    }
}

/// The cloud's colours as a reader delivers them: 16-bit, an 8-bit value v as v × 257.
pub fn rgb16(c: &Cloud) -> Vec<[u16; 3]> {
    c.rgb.as_ref().map_or(Vec::new(), |r| {
        r.iter().map(|p| p.map(|v| u16::from(v) * 257)).collect()
    })
}

/// PLY bytes. `encoding` is `ascii`, `binary_little_endian` or `binary_big_endian`; `ty` the
/// coordinate type (`float` or `double`).
pub fn ply_bytes(c: &Cloud, encoding: &str, ty: &str) -> Vec<u8> {
    let mut h = format!(
        "ply\nformat {encoding} 1.0\ncomment test\nelement vertex {}\n",
        c.pts.len()
    );
    for a in ["x", "y", "z"] {
        h += &format!("property {ty} {a}\n");
    }
    if c.rgb.is_some() {
        h += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    }
    h += "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
    let mut out = h.into_bytes();
    let be = encoding == "binary_big_endian";
    for (i, p) in c.pts.iter().enumerate() {
        if encoding == "ascii" {
            let mut line = format!("{} {} {}", p[0], p[1], p[2]);
            if let Some(rgb) = &c.rgb {
                line += &format!(" {} {} {}", rgb[i][0], rgb[i][1], rgb[i][2]);
            }
            out.extend_from_slice(line.as_bytes());
            out.push(b'\n');
            continue;
        }
        for v in p {
            match (ty, be) {
                ("float", false) => out.extend_from_slice(&(*v as f32).to_le_bytes()),
                ("float", true) => out.extend_from_slice(&(*v as f32).to_be_bytes()),
                (_, false) => out.extend_from_slice(&v.to_le_bytes()),
                (_, true) => out.extend_from_slice(&v.to_be_bytes()),
            }
        }
        if let Some(rgb) = &c.rgb {
            out.extend_from_slice(&rgb[i]);
        }
    }
    if encoding == "ascii" {
        out.extend_from_slice(b"3 0 1 2\n");
    } else {
        out.push(3);
        for k in 0..3i32 {
            out.extend_from_slice(&if be { k.to_be_bytes() } else { k.to_le_bytes() });
        }
    }
    out
}

/// XYZ text with a header line and comma separators.
pub fn xyz_bytes(c: &Cloud) -> Vec<u8> {
    let mut s = String::from("//X,Y,Z,R,G,B\n");
    for (i, p) in c.pts.iter().enumerate() {
        let rgb = c.rgb.as_ref().map_or([0; 3], |r| r[i]);
        s += &format!(
            "{:.3},{:.3},{:.3},{},{},{}\n",
            p[0], p[1], p[2], rgb[0], rgb[1], rgb[2]
        );
    }
    s.into_bytes()
}

/// Leica PTS: a count line, then `x y z intensity r g b` (intensity in Leica's −2048…2047).
pub fn pts_bytes(c: &Cloud) -> Vec<u8> {
    let mut s = format!("{}\n", c.pts.len());
    for (i, p) in c.pts.iter().enumerate() {
        let rgb = c.rgb.as_ref().map_or([0; 3], |r| r[i]);
        let intensity = (i % 4096) as i32 - 2048;
        s += &format!(
            "{:.3} {:.3} {:.3} {intensity} {} {} {}\n",
            p[0], p[1], p[2], rgb[0], rgb[1], rgb[2]
        );
    }
    s.into_bytes()
}

/// Leica PTX: one scan of `c.pts.len()` × 1 cells, its points relative to `shift` (the
/// transform's translation), intensity 0.5 and colour.
pub fn ptx_bytes(c: &Cloud, shift: [f64; 3]) -> Vec<u8> {
    let mut s = format!(
        "{}\n1\n{} {} {}\n1 0 0\n0 1 0\n0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n{} {} {} 1\n",
        c.pts.len(),
        shift[0],
        shift[1],
        shift[2],
        shift[0],
        shift[1],
        shift[2]
    );
    for (i, p) in c.pts.iter().enumerate() {
        let rgb = c.rgb.as_ref().map_or([0; 3], |r| r[i]);
        s += &format!(
            "{:.3} {:.3} {:.3} 0.5 {} {} {}\n",
            p[0] - shift[0],
            p[1] - shift[1],
            p[2] - shift[2],
            rgb[0],
            rgb[1],
            rgb[2]
        );
    }
    s.into_bytes()
}

/// LAS bytes written by the `las` crate itself (an independent writer), format 2, scale 0.001.
pub fn las_bytes(c: &Cloud, compressed: bool) -> Vec<u8> {
    let mut b = las::Builder::from((1, 2));
    b.point_format = las::point::Format::new(2).unwrap();
    b.point_format.is_compressed = compressed;
    let first = c.pts.first().copied().unwrap_or([0.0; 3]);
    let t = |v: f64| las::Transform {
        scale: 0.001,
        offset: (v / 1000.0).floor() * 1000.0,
    };
    b.transforms = las::Vector {
        x: t(first[0]),
        y: t(first[1]),
        z: t(0.0),
    };
    let header = b.into_header().unwrap();
    let mut w = las::Writer::new(std::io::Cursor::new(Vec::new()), header).unwrap();
    for (i, p) in c.pts.iter().enumerate() {
        let rgb = c.rgb.as_ref().map_or([0; 3], |r| r[i]);
        let point = las::Point {
            x: p[0],
            y: p[1],
            z: p[2],
            intensity: i as u16,
            classification: las::point::Classification::Ground,
            color: Some(las::Color::new(
                u16::from(rgb[0]) * 257,
                u16::from(rgb[1]) * 257,
                u16::from(rgb[2]) * 257,
            )),
            ..Default::default()
        };
        w.write_point(point).unwrap();
    }
    w.into_inner().unwrap().into_inner()
}

/// Everything a stream delivers, as absolute coordinates and 16-bit colours, in order.
#[derive(Debug, Default, PartialEq)]
pub struct Collected {
    pub pts: Vec<[f64; 3]>,
    pub rgb: Vec<[u16; 3]>,
    pub nonfinite: u64,
}

pub fn collect(path: &Path, opts: &StreamOptions) -> zedi::Result<Collected> {
    let src = zedi::io::open(path)?;
    let mut out = Collected::default();
    let summary = for_each_chunk(src.as_ref(), opts, |c| {
        out.pts.extend((0..c.len()).map(|i| c.absolute(i)));
        out.rgb.extend_from_slice(&c.rgb);
        Ok(())
    })?;
    out.nonfinite = summary.nonfinite;
    Ok(out)
}

/// Writes every point of the cloud `from` to the XYZ text file `to` (`x y z r g b`, 8-bit
/// colour) with its coordinates divided by `metres_per_unit`: the same cloud in other units
/// (`1.0` writes it as it is, in the same format).
pub fn write_in_units(from: &Path, to: &Path, metres_per_unit: f64) {
    use std::io::Write;
    let c = collect(from, &StreamOptions::with_threads(2)).unwrap();
    let mut w = std::io::BufWriter::new(std::fs::File::create(to).unwrap());
    for (i, p) in c.pts.iter().enumerate() {
        let rgb = c.rgb.get(i).map_or([0; 3], |v| v.map(|x| x / 257));
        let q = p.map(|v| v / metres_per_unit);
        writeln!(
            w,
            "{:.7} {:.7} {:.7} {} {} {}",
            q[0], q[1], q[2], rgb[0], rgb[1], rgb[2]
        )
        .unwrap();
    }
    w.flush().unwrap();
}

/// A temporary directory holding `name` with `bytes`.
pub fn file(name: &str, bytes: &[u8]) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    (dir, path)
}

/// Writes a synthetic scene `name` in `dir` with `zedi synth` and returns its truth.
pub fn synth_scene(dir: &Path, name: &str, extra: &[&str]) -> serde_json::Value {
    let out = dir.join(name);
    let mut args = vec!["synth", "--quiet", "--json", "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let r = zedi(&args);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    serde_json::from_slice(&r.stdout).unwrap()
}

/// The binary under test: this build's, or `ZEDI_TEST_BIN` when set (to check that a new test
/// fails on an older build).
pub fn zedi_bin() -> PathBuf {
    std::env::var_os("ZEDI_TEST_BIN")
        .map_or_else(|| env!("CARGO_BIN_EXE_zedi").into(), PathBuf::from)
}

/// Runs the `zedi` binary.
pub fn zedi(args: &[&str]) -> Output {
    Command::new(zedi_bin())
        .args(args)
        .output()
        .expect("zedi runs")
}

/// Runs `zedi run SCENE --reference REFERENCE --out OUT EXTRA…`.
pub fn zedi_run(scene: &Path, reference: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "run",
        scene.to_str().unwrap(),
        "--reference",
        reference.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    zedi(&args)
}

/// Runs `zedi SUBCOMMAND --quiet --json --force ARGS…`, requires success, and parses stdout.
pub fn zedi_json(subcommand: &str, args: &[&str]) -> serde_json::Value {
    let mut all = vec![subcommand, "--quiet", "--json", "--force"];
    all.extend_from_slice(args);
    let r = zedi(&all);
    assert_eq!(r.status.code(), Some(0), "{all:?}: {}", stderr(&r));
    serde_json::from_slice(&r.stdout).unwrap()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The shared real data folder, or `None` (and a note on stderr) when it is absent.
pub fn shared_data() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if p.join("manifest.json").exists() {
        Some(p)
    } else {
        eprintln!("skipped: ../shared/data is absent");
        None
    }
}

/// One scan of a test E57 file, in the scanner's own frame.
#[derive(Debug, Clone, Default)]
pub struct E57Scan {
    /// Local cartesian positions.
    pub local: Vec<[f64; 3]>,
    /// The pose (`[w, x, y, z]` unit quaternion, translation), or none (identity).
    pub pose: Option<([f64; 4], [f64; 3])>,
    /// Store range, azimuth and elevation instead of x, y, z.
    pub spherical: bool,
    /// 8-bit colour per point.
    pub rgb: Option<Vec<[u8; 3]>>,
    /// 16-bit intensity per point.
    pub intensity: Option<Vec<u16>>,
    /// cartesianInvalidState (or sphericalInvalidState) per point; empty: no such record.
    pub invalid: Vec<i64>,
}

impl E57Scan {
    /// The positions a reader must deliver: the valid points, posed (quaternion rotation by
    /// v' = v + 2w (u × v) + 2 u × (u × v), independent of the matrix form readers use).
    pub fn expected(&self) -> Vec<[f64; 3]> {
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        self.local
            .iter()
            .enumerate()
            .filter(|(i, _)| self.invalid.get(*i).is_none_or(|&s| s == 0))
            .map(|(_, &v)| match self.pose {
                None => v,
                Some((q, t)) => {
                    let u = [q[1], q[2], q[3]];
                    let a = cross(u, v);
                    let b = cross(u, a);
                    [0, 1, 2].map(|k| v[k] + 2.0 * q[0] * a[k] + 2.0 * b[k] + t[k])
                }
            })
            .collect()
    }
}

/// An E57 file holding `scans`, written with the `e57` crate's writer.
pub fn e57_bytes(scans: &[E57Scan]) -> Vec<u8> {
    use e57::{E57Writer, Quaternion, Record, RecordValue, Transform, Translation};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("w.e57");
    let mut w = E57Writer::from_file(&path, "zedi-test-file").unwrap();
    for (k, s) in scans.iter().enumerate() {
        let mut proto = if s.spherical {
            vec![
                Record::SPHERICAL_RANGE_F64,
                Record::SPHERICAL_AZIMUTH_F64,
                Record::SPHERICAL_ELEVATION_F64,
            ]
        } else {
            vec![
                Record::CARTESIAN_X_F64,
                Record::CARTESIAN_Y_F64,
                Record::CARTESIAN_Z_F64,
            ]
        };
        if !s.invalid.is_empty() {
            proto.push(if s.spherical {
                Record::SPHERICAL_INVALID_STATE
            } else {
                Record::CARTESIAN_INVALID_STATE
            });
        }
        if s.rgb.is_some() {
            proto.extend([
                Record::COLOR_RED_U8,
                Record::COLOR_GREEN_U8,
                Record::COLOR_BLUE_U8,
            ]);
        }
        if s.intensity.is_some() {
            proto.push(Record::INTENSITY_U16);
        }
        let mut pc = w
            .add_pointcloud(&format!("zedi-test-scan-{k}"), proto)
            .unwrap();
        pc.set_name(Some(format!("scan {k}")));
        if let Some((q, t)) = s.pose {
            pc.set_transform(Some(Transform {
                rotation: Quaternion {
                    w: q[0],
                    x: q[1],
                    y: q[2],
                    z: q[3],
                },
                translation: Translation {
                    x: t[0],
                    y: t[1],
                    z: t[2],
                },
            }));
        }
        for (i, p) in s.local.iter().enumerate() {
            let mut v = if s.spherical {
                let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                vec![
                    RecordValue::Double(r),
                    RecordValue::Double(p[1].atan2(p[0])),
                    RecordValue::Double((p[2] / r).asin()),
                ]
            } else {
                p.iter().map(|&c| RecordValue::Double(c)).collect()
            };
            if let Some(&st) = s.invalid.get(i) {
                v.push(RecordValue::Integer(st));
            }
            if let Some(c) = &s.rgb {
                v.extend(c[i].map(|b| RecordValue::Integer(i64::from(b))));
            }
            if let Some(n) = &s.intensity {
                v.push(RecordValue::Integer(i64::from(n[i])));
            }
            pc.add_point(v).unwrap();
        }
        pc.finalize().unwrap();
    }
    w.finalize().unwrap();
    drop(w);
    std::fs::read(&path).unwrap()
}

/// Two scans with different poses: a cartesian one with colour, intensity and invalid points,
/// and a spherical one without either, at UTM magnitudes.
pub fn e57_two_scans(n: usize) -> Vec<E57Scan> {
    let c = cloud(n, 0.0, 0.0);
    let local: Vec<[f64; 3]> = c
        .pts
        .iter()
        .map(|p| [p[0] - 50.0, p[1] - 50.0, p[2] + 1.0])
        .collect();
    let half = |a: f64| (a / 2.0).to_radians();
    let a = E57Scan {
        local: local.clone(),
        // 30° about z, then to Bagan.
        pose: Some((
            [half(30.0).cos(), 0.0, 0.0, half(30.0).sin()],
            [690_000.0, 2_340_000.0, 12.0],
        )),
        rgb: c.rgb.clone(),
        intensity: Some((0..n).map(|i| (i * 613 % 65536) as u16).collect()),
        invalid: (0..n)
            .map(|i| [0, 0, 0, 0, 0, 0, 1, 2][i % 8] * i64::from(i % 16 < 8))
            .collect(),
        ..E57Scan::default()
    };
    // 100° about an oblique axis (1, 2, 2)/3, a different station.
    let (s, k) = (half(100.0).sin(), half(100.0).cos());
    let b = E57Scan {
        local: local
            .iter()
            .take(n / 2)
            .map(|p| [p[1], p[0], p[2] * 0.5])
            .collect(),
        pose: Some((
            [k, s / 3.0, 2.0 * s / 3.0, 2.0 * s / 3.0],
            [690_040.5, 2_340_010.25, 9.0],
        )),
        spherical: true,
        ..E57Scan::default()
    };
    vec![a, b]
}

/// An E57 file built byte by byte, for hostile-file tests (the crate's writer only writes well
/// formed files): the XML of a one-scan file of the crate's writer, its `points` element
/// replaced by one of `prototype` (XML record elements) and `records`, then passed through
/// `edit`; and one compressed-vector section of `packets`, each a list of byte-stream buffers
/// (one per prototype field). Pages and checksums as the standard has them.
pub fn e57_raw(
    prototype: &str,
    records: u64,
    packets: &[Vec<Vec<u8>>],
    edit: impl Fn(String) -> String,
) -> Vec<u8> {
    const PAYLOAD: usize = 1020;
    let physical = |l: usize| l / PAYLOAD * 1024 + l % PAYLOAD;
    let logical = |p: usize| p - p / 1024 * 4;
    let base = e57_bytes(&[E57Scan {
        local: vec![[1.0, 2.0, 3.0]; 3],
        ..E57Scan::default()
    }]);
    let unpaged: Vec<u8> = base
        .chunks(1024)
        .flat_map(|p| &p[..p.len().saturating_sub(4)])
        .copied()
        .collect();
    let u64_at = |b: &[u8], at: usize| u64::from_le_bytes(b[at..at + 8].try_into().unwrap());
    let (xml_at, xml_len) = (
        logical(u64_at(&base, 24) as usize),
        u64_at(&base, 32) as usize,
    );
    let xml = String::from_utf8(unpaged[xml_at..xml_at + xml_len].to_vec()).unwrap();
    // The section right after the 48-byte header: its own 32-byte header, then the packets.
    let section = 48;
    let mut b = vec![0u8; section + 32];
    for streams in packets {
        let start = b.len();
        b.extend_from_slice(&[1, 0, 0, 0]);
        b.extend_from_slice(&(streams.len() as u16).to_le_bytes());
        for s in streams {
            b.extend_from_slice(&(s.len() as u16).to_le_bytes());
        }
        for s in streams {
            b.extend_from_slice(s);
        }
        while !b.len().is_multiple_of(4) {
            b.push(0);
        }
        let len = (b.len() - start - 1) as u16;
        b[start + 2..start + 4].copy_from_slice(&len.to_le_bytes());
    }
    let section_len = (b.len() - section) as u64;
    b[section] = 1;
    b[section + 8..section + 16].copy_from_slice(&section_len.to_le_bytes());
    let data = physical(section + 32) as u64;
    b[section + 16..section + 24].copy_from_slice(&data.to_le_bytes());
    let (open, close) = (
        xml.find("<points").unwrap(),
        xml.find("</points>").unwrap() + 9,
    );
    let points = format!(
        "<points type=\"CompressedVector\" fileOffset=\"{}\" recordCount=\"{records}\"><prototype type=\"Structure\">{prototype}</prototype><codecs type=\"Vector\" allowHeterogeneousChildren=\"1\"></codecs></points>",
        physical(section)
    );
    let xml = edit(format!("{}{points}{}", &xml[..open], &xml[close..]));
    let xml_at = b.len();
    b.extend_from_slice(xml.as_bytes());
    while !b.len().is_multiple_of(PAYLOAD) {
        b.push(0);
    }
    b[..8].copy_from_slice(b"ASTM-E57");
    b[8..12].copy_from_slice(&1u32.to_le_bytes());
    let pages = b.len() / PAYLOAD;
    b[16..24].copy_from_slice(&(pages as u64 * 1024).to_le_bytes());
    b[24..32].copy_from_slice(&(physical(xml_at) as u64).to_le_bytes());
    b[32..40].copy_from_slice(&(xml.len() as u64).to_le_bytes());
    b[40..48].copy_from_slice(&1024u64.to_le_bytes());
    let mut out: Vec<u8> = b
        .chunks(PAYLOAD)
        .flat_map(|p| p.iter().copied().chain([0; 4]))
        .collect();
    zedi::io::e57::seal_pages(&mut out);
    out
}

/// The prototype of `e57_raw` for x, y, z as 8-bit integers, then `extra` more fields.
pub fn e57_xyz8(extra: &str) -> String {
    let f = |n: &str| format!("<{n} type=\"Integer\" minimum=\"0\" maximum=\"255\"/>");
    format!(
        "{}{}{}{extra}",
        f("cartesianX"),
        f("cartesianY"),
        f("cartesianZ")
    )
}
