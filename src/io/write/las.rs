//! LAS and LAZ output through the `las` crate, built from the source's header.
//!
//! A LAS/LAZ source hands its header (version, point format, transforms, VLRs and EVLRs) and,
//! chunk by chunk, its raw point records: by default the output has the same version, format,
//! scale and offset, and every record is copied byte for byte (only the classification is taken
//! from the chunk, so `zedi clean --keep-classes` can relabel points). With `--las-version` or
//! `--point-format`, each record is re-encoded field by field into the target format; anything
//! the target cannot hold is named in a warning (with the number of points it touched).
//!
//! Other sources (PLY, text, synthetic) get a LAS 1.2 header (format 2 with colour, else 0)
//! unless told otherwise, and a warning naming what LAS adds and what it cannot carry.
//!
//! VLRs kept: all of the source's but the LASzip one (the crate writes its own) and COPC's (the
//! output is not a COPC file). The CRS (WKT or GeoTIFF keys) and the extra-bytes descriptions
//! are among them.

use std::fs::File;
use std::io::{BufWriter, Seek, Write};

use las::point::Format as PointFormat;
use las::raw::point::{Flags, ScanAngle};
use las::{Builder, Header, Transform, Vector, Version};

use super::{Output, PointWriter, WriteOptions};
use crate::cloud::{CoordKind, PointChunk};
use crate::error::{Error, Result};
use crate::io::Meta;

/// Counts of points whose fields the target format could not hold.
#[derive(Debug, Default)]
struct Losses {
    classes_above_31: u64,
    returns_above_max: u64,
    scanner_channel: u64,
    overlap_as_class_12: u64,
    scan_angle_rounded: u64,
}

/// LAS/LAZ through the `las` crate.
pub(super) struct LasWriter {
    out: Output,
    /// `None` once closed.
    w: Unclosed,
    /// The target's record format (uncompressed layout).
    format: PointFormat,
    transforms: Vector<Transform>,
    /// The source's record format and transforms, when it is LAS.
    source: Option<(PointFormat, Vector<Transform>)>,
    /// Records can be copied as they are.
    copy: bool,
    /// The largest return number the target holds: 5 before LAS 1.4 (the header counts five),
    /// 7 in a legacy format of LAS 1.4, 15 in the extended formats.
    max_return: u8,
    /// "1.2", for warnings.
    version: String,
    losses: Losses,
    warnings: Vec<String>,
    n: u64,
    buf: Vec<u8>,
    /// The smallest and largest stored integer x, y, z written.
    grid: [[i32; 3]; 2],
}

/// The point format a version can hold that is closest to `pf` (the one with the same fields
/// but the LAS 1.4 ones).
fn legacy_equivalent(pf: u8) -> u8 {
    match pf {
        6 => 1,
        7 | 8 => 3,
        9 => 4,
        10 => 5,
        p => p,
    }
}

/// The lowest version that holds point format `pf`.
fn minimum_version(pf: u8) -> (u8, u8) {
    match pf {
        0 | 1 => (1, 2),
        2 | 3 => (1, 2),
        4 | 5 => (1, 3),
        _ => (1, 4),
    }
}

/// The version and point format to write, and why they differ from what was asked.
fn choose(
    src: Option<(Version, u8)>,
    rgb: bool,
    opts: &WriteOptions,
    target: &std::path::Path,
) -> Result<(Version, u8)> {
    let default_pf = if rgb { 2 } else { 0 };
    let (v, pf) = match (opts.las_version, opts.point_format, src) {
        (Some(v), Some(pf), _) => (v, pf),
        (Some(v), None, Some((_, pf))) => {
            let ver = Version::new(v.0, v.1);
            let f = PointFormat::new(pf).map_err(|e| Error::output(target, e.to_string()))?;
            (
                v,
                if ver.supports_point_format(f) {
                    pf
                } else {
                    legacy_equivalent(pf)
                },
            )
        }
        (Some(v), None, None) => (v, default_pf),
        (None, Some(pf), Some((sv, _))) => {
            let f = PointFormat::new(pf).map_err(|e| Error::output(target, e.to_string()))?;
            if sv.supports_point_format(f) {
                ((sv.major, sv.minor), pf)
            } else {
                (minimum_version(pf), pf)
            }
        }
        (None, Some(pf), None) => (minimum_version(pf), pf),
        (None, None, Some((sv, pf))) => ((sv.major, sv.minor), pf),
        (None, None, None) => ((1, 2), default_pf),
    };
    let version = Version::new(v.0, v.1);
    let format = PointFormat::new(pf).map_err(|e| Error::output(target, e.to_string()))?;
    if !(v.0 == 1 && v.1 <= 4) {
        return Err(Error::output(
            target,
            format!("LAS version {}.{} does not exist (1.0–1.4)", v.0, v.1),
        ));
    }
    if !version.supports_point_format(format) {
        return Err(Error::output(
            target,
            format!("LAS {}.{} cannot hold point format {pf}", v.0, v.1),
        ));
    }
    Ok((version, pf))
}

impl LasWriter {
    pub(super) fn new(
        out: Output,
        compress: bool,
        src: &Meta,
        opts: &WriteOptions,
    ) -> Result<Self> {
        let target = out.target.clone();
        let oerr = |e: las::Error| Error::output(&target, e.to_string());
        let src_header = src.las_header.as_deref();
        let rgb = src.schema.rgb_bits.is_some();
        let (version, pf) = choose(
            src_header.map(|h| (h.version(), h.point_format().to_u8().unwrap_or(0))),
            rgb,
            opts,
            &target,
        )?;
        let mut warnings = Vec::new();
        let mut b = match src_header {
            Some(h) => Builder::from(h.clone()),
            None => Builder::from(version),
        };
        b.version = version;
        let mut format = PointFormat::new(pf).map_err(oerr)?;
        let source = src_header.map(|h| {
            let mut f = *h.point_format();
            f.is_compressed = false;
            (f, *h.transforms())
        });
        if let Some((sf, _)) = &source {
            format.extra_bytes = sf.extra_bytes;
            warnings.extend(format_losses(sf, &format));
        } else if !src.properties.is_empty() {
            warnings.push(adds_and_loses(src, &format));
        }
        // Scale and offset: the source's (so coordinates are copied exactly), else 0.001 about
        // the source's origin; --las-scale replaces the scale.
        let (mut scale, offset) = match src.schema.coords {
            CoordKind::Scaled { scale, offset } => (scale, offset),
            _ => ([0.001; 3], src.origin),
        };
        if let Some(s) = opts.las_scale {
            scale = [s; 3];
        }
        let t = |a: usize| Transform {
            scale: scale[a],
            offset: offset[a],
        };
        b.transforms = Vector {
            x: t(0),
            y: t(1),
            z: t(2),
        };
        b.point_format = format;
        b.point_format.is_compressed = compress;
        b.generating_software = format!("zedi {}", env!("CARGO_PKG_VERSION"));
        if src_header.is_none() {
            b.system_identifier = "zedi".into();
        }
        keep_vlrs(&mut b, &mut warnings);
        fit_header_to_version(&mut b, &mut warnings);
        set_crs(&mut b, src, opts, &mut warnings);
        let transforms = b.transforms;
        let header: Header = b.into_header().map_err(oerr)?;
        let w = las::Writer::new(out.buffered()?, header).map_err(oerr)?;
        let copy = source.is_some_and(|(sf, st)| sf == format && st == transforms);
        Ok(LasWriter {
            out,
            w: Unclosed(Some(w)),
            format,
            transforms,
            source,
            copy,
            max_return: if format.is_extended {
                15
            } else if version < Version::new(1, 4) {
                5
            } else {
                7
            },
            version: format!("{}.{}", version.major, version.minor),
            losses: Losses::default(),
            warnings: warnings
                .into_iter()
                .map(|w| format!("{}: {w}", target.display()))
                .collect(),
            n: 0,
            buf: Vec::new(),
            grid: [[i32::MAX; 3], [i32::MIN; 3]],
        })
    }

    /// Appends the target record of point `i` of `c`, re-encoded from the source's record `rec`.
    fn convert(&mut self, c: &PointChunk, i: usize, rec: &[u8]) -> Result<()> {
        let (sf, st) = self
            .source
            .expect("invariant: records come from a LAS source");
        let mut p = las::raw::Point::read_from(rec, &sf)
            .map_err(|e| Error::output(&self.out.target, e.to_string()))?;
        if st != self.transforms {
            let xyz = [p.x, p.y, p.z];
            let abs = [
                st.x.direct(xyz[0]),
                st.y.direct(xyz[1]),
                st.z.direct(xyz[2]),
            ];
            let [x, y, z] = self.quantise(abs)?;
            (p.x, p.y, p.z) = (x, y, z);
        }
        let class = c.classification.get(i).copied();
        p.flags = flags_for(p.flags, class, self.max_return, &mut self.losses);
        p.scan_angle = match (p.scan_angle, self.format.is_extended) {
            (ScanAngle::Rank(r), true) => ScanAngle::Scaled((f32::from(r) / 0.006).round() as i16),
            (ScanAngle::Scaled(s), false) => {
                // Whole degrees are not whole steps of 0.006°: a step off is still a whole degree.
                let deg = f32::from(s) * 0.006;
                if (deg - deg.round()).abs() > 0.0031 {
                    self.losses.scan_angle_rounded += 1;
                }
                ScanAngle::Rank(deg.round().clamp(-128.0, 127.0) as i8)
            }
            (a, _) => a,
        };
        fit_optional(&mut p, &self.format);
        p.write_to(&mut self.buf, &self.format)
            .map_err(|e| Error::output(&self.out.target, e.to_string()))
    }

    /// Appends a record made from the chunk's columns (a source that is not LAS).
    fn encode(&mut self, c: &PointChunk, i: usize) -> Result<()> {
        let [x, y, z] = self.quantise(c.absolute(i))?;
        let class = c.classification.get(i).copied().unwrap_or(0);
        let mut p = las::raw::Point {
            x,
            y,
            z,
            intensity: c.intensity.get(i).copied().unwrap_or(0),
            flags: if self.format.is_extended {
                Flags::ThreeByte(0x11, 0, class)
            } else {
                Flags::TwoByte(0b0000_1001, 0)
            },
            scan_angle: if self.format.is_extended {
                ScanAngle::Scaled(0)
            } else {
                ScanAngle::Rank(0)
            },
            color: c.rgb.get(i).map(|&[r, g, b]| las::Color::new(r, g, b)),
            ..Default::default()
        };
        if !self.format.is_extended {
            p.flags = flags_for(p.flags, Some(class), self.max_return, &mut self.losses);
        }
        fit_optional(&mut p, &self.format);
        p.write_to(&mut self.buf, &self.format)
            .map_err(|e| Error::output(&self.out.target, e.to_string()))
    }

    /// Integer coordinates of `p` in the target's scale and offset.
    fn quantise(&self, p: [f64; 3]) -> Result<[i32; 3]> {
        let t = [self.transforms.x, self.transforms.y, self.transforms.z];
        let mut q = [0i32; 3];
        for a in 0..3 {
            let v = ((p[a] - t[a].offset) / t[a].scale).round();
            if !(f64::from(i32::MIN)..=f64::from(i32::MAX)).contains(&v) {
                return Err(Error::output(
                    &self.out.target,
                    format!(
                        "coordinate {} does not fit LAS with scale {} and offset {}",
                        p[a], t[a].scale, t[a].offset
                    ),
                ));
            }
            q[a] = v as i32;
        }
        Ok(q)
    }
}

/// The record's flags in the target's layout (extended when `max_return` is 15), with `class`
/// (the chunk's, when it has one) replacing the classification; counts what a legacy target
/// cannot hold.
fn flags_for(flags: Flags, class: Option<u8>, max_return: u8, losses: &mut Losses) -> Flags {
    // The extended layout: returns, then synthetic/key-point/withheld/overlap, scanner channel,
    // scan direction and edge, then the full class byte.
    let (mut a, mut b, mut c) = match flags {
        Flags::TwoByte(a, cls) => {
            let returns = ((a >> 3) & 7) << 4 | (a & 7);
            let bits = (cls >> 5) | (a & 0xc0);
            (returns, bits, cls & 0x1f)
        }
        Flags::ThreeByte(a, b, c) => (a, b, c),
    };
    if let Some(class) = class {
        c = class;
    }
    if max_return == 15 {
        return Flags::ThreeByte(a, b, c);
    }
    let (ret, num) = (a & 0x0f, a >> 4);
    if ret > max_return || num > max_return {
        losses.returns_above_max += 1;
        a = (num.min(max_return) << 4) | ret.min(max_return);
    }
    if b & 0x30 != 0 {
        losses.scanner_channel += 1;
        b &= !0x30;
    }
    if c > 31 {
        losses.classes_above_31 += 1;
        c = 0;
    }
    if b & 0x08 != 0 {
        losses.overlap_as_class_12 += 1;
        c = 12;
    }
    let first = (a >> 4) << 3 | (a & 0x0f) | (b & 0xc0);
    let second = c | (b & 0x07) << 5;
    Flags::TwoByte(first, second)
}

/// Gives `p` exactly the optional fields of `format`: fields it lacks are dropped (the warning
/// was given when the writer was made), fields it needs are zero.
fn fit_optional(p: &mut las::raw::Point, format: &PointFormat) {
    fn fit<T>(slot: &mut Option<T>, has: bool, zero: T) {
        if !has {
            *slot = None;
        } else if slot.is_none() {
            *slot = Some(zero);
        }
    }
    fit(&mut p.gps_time, format.has_gps_time, 0.0);
    fit(&mut p.color, format.has_color, las::Color::default());
    fit(&mut p.nir, format.has_nir, 0);
    fit(&mut p.waveform, format.has_waveform, Default::default());
    p.extra_bytes.resize(usize::from(format.extra_bytes), 0);
}

/// What a change of point format loses or adds.
fn format_losses(from: &PointFormat, to: &PointFormat) -> Vec<String> {
    let mut w = Vec::new();
    let fields = [
        ("GPS time", from.has_gps_time, to.has_gps_time),
        ("colour", from.has_color, to.has_color),
        ("NIR", from.has_nir, to.has_nir),
        ("waveform packets", from.has_waveform, to.has_waveform),
    ];
    let (f, t) = (from.to_u8().unwrap_or(0), to.to_u8().unwrap_or(0));
    for (name, had, has) in fields {
        if had && !has {
            w.push(format!(
                "point format {t} cannot hold {name}: dropped (the source's format {f} has it)"
            ));
        } else if has && !had {
            w.push(format!(
                "point format {t} adds {name}, written as 0 (the source's format {f} has none)"
            ));
        }
    }
    w
}

/// The warning for LAS written from a source that is not LAS.
fn adds_and_loses(src: &Meta, to: &PointFormat) -> String {
    let carried = [
        "x",
        "y",
        "z",
        "red",
        "green",
        "blue",
        "intensity",
        "classification",
    ];
    let lost: Vec<&str> = src
        .properties
        .iter()
        .map(String::as_str)
        .filter(|p| !(carried.contains(p) || (to.has_color && *p == "alpha")))
        .collect();
    let mut s = format!(
        "LAS written from {}: adds return 1 of 1, scan angle 0, user data 0, point source 0{}{}",
        src.format.name(),
        if to.has_gps_time { ", GPS time 0" } else { "" },
        if src.schema.classification {
            ""
        } else {
            ", classification 0"
        }
    );
    if src.schema.rgb_bits.is_some() && !to.has_color {
        s += "; drops colour (point format without colour)";
    }
    if !lost.is_empty() {
        s += &format!("; cannot carry {}", lost.join(", "));
    }
    if !matches!(src.schema.coords, CoordKind::Scaled { .. }) {
        s += "; coordinates are rounded to the LAS scale";
    }
    s
}

/// Keeps the VLRs and EVLRs that describe the data: all but LASzip's and COPC's.
fn keep_vlrs(b: &mut Builder, warnings: &mut Vec<String>) {
    let keep = |v: &las::Vlr| !(las::laz::is_laszip_vlr(v) || v.user_id == "copc");
    b.vlrs.retain(keep);
    b.evlrs.retain(keep);
    if b.version < Version::new(1, 4) {
        let large = b.evlrs.iter().filter(|v| v.has_large_data()).count();
        if large > 0 {
            warnings.push(format!(
                "LAS {}.{} has no extended VLRs: {large} record(s) over 64 KiB dropped",
                b.version.major, b.version.minor
            ));
            b.evlrs.retain(|v| !v.has_large_data());
        }
    }
}

/// Clears header features the target version lacks, saying so.
fn fit_header_to_version(b: &mut Builder, warnings: &mut Vec<String>) {
    let v = b.version;
    if v < Version::new(1, 1) && b.file_source_id != 0 {
        warnings.push("LAS 1.0 has no file source ID: dropped".into());
        b.file_source_id = 0;
    }
    if v < Version::new(1, 2) && b.gps_time_type.is_standard() {
        warnings.push(format!(
            "LAS {}.{} has no adjusted-standard GPS time flag: the GPS times are kept but \
             readers will take them for GPS week time",
            v.major, v.minor
        ));
        b.gps_time_type = las::GpsTimeType::Week;
    }
    if v < Version::new(1, 3) && b.has_synthetic_return_numbers {
        b.has_synthetic_return_numbers = false;
    }
    if v < Version::new(1, 4) {
        b.has_wkt_crs = false;
    }
}

/// The CRS in the output: the source's records are already kept; a legacy target gets GeoTIFF
/// keys next to a WKT-only CRS when its EPSG code is known; a CRS given to the writer (synth) is
/// written when the source has none.
fn set_crs(b: &mut Builder, src: &Meta, opts: &WriteOptions, warnings: &mut Vec<String>) {
    let has_wkt = b.vlrs.iter().chain(&b.evlrs).any(|v| v.is_wkt_crs());
    let has_geotiff = b.vlrs.iter().chain(&b.evlrs).any(|v| v.is_geotiff_crs());
    let srs = src.srs.as_ref().or(opts.srs.as_ref());
    let extended = b.point_format.is_extended;
    if !has_wkt && !has_geotiff {
        let Some(srs) = srs else { return };
        if let (Some(wkt), true) = (&srs.wkt, b.version >= Version::new(1, 4)) {
            b.vlrs.push(wkt_vlr(wkt));
            b.has_wkt_crs = true;
        } else if let Some(v) = srs.geotiff_vlr() {
            b.vlrs.push(v);
            if extended {
                warnings.push(format!(
                    "the CRS {} is written as GeoTIFF keys: LAS 1.4 point formats 6–10 call for \
                     WKT, which zedi cannot derive from an EPSG code",
                    srs.label()
                ));
            }
        } else {
            warnings.push(format!("the CRS {} cannot be written to LAS", srs.label()));
        }
        return;
    }
    if has_wkt && !has_geotiff && !extended {
        match srs.and_then(|s| s.geotiff_vlr()) {
            Some(v) => b.vlrs.push(v),
            None => warnings.push(
                "the CRS is kept as WKT only: readers of LAS before 1.4 may ignore it \
                 (it has no EPSG code to write as GeoTIFF keys)"
                    .into(),
            ),
        }
    }
    if has_geotiff && !has_wkt && extended {
        warnings.push(
            "the CRS is kept as GeoTIFF keys: LAS 1.4 point formats 6–10 call for WKT, which \
             zedi cannot derive from GeoTIFF keys"
                .into(),
        );
    }
    if has_wkt && extended {
        b.has_wkt_crs = true;
    }
}

fn wkt_vlr(wkt: &str) -> las::Vlr {
    let mut data = wkt.as_bytes().to_vec();
    data.push(0);
    las::Vlr {
        user_id: "LASF_Projection".into(),
        record_id: 2112,
        description: "OGC coordinate system WKT".into(),
        data,
    }
}

impl PointWriter for LasWriter {
    fn write(&mut self, c: &PointChunk) -> Result<()> {
        self.buf.clear();
        let len = usize::from(self.format.len());
        self.buf.reserve(c.len() * len);
        let records = self.source.is_some()
            && c.las_record_len > 0
            && c.las.len() >= c.len() * c.las_record_len;
        if records && self.copy {
            self.buf.extend_from_slice(&c.las[..c.len() * len]);
            if !c.classification.is_empty() {
                let legacy = !self.format.is_extended;
                for (rec, &class) in self.buf.chunks_exact_mut(len).zip(&c.classification) {
                    if legacy {
                        let class = if class > 31 {
                            self.losses.classes_above_31 += 1;
                            0
                        } else {
                            class
                        };
                        rec[15] = (rec[15] & 0xe0) | class;
                    } else {
                        rec[16] = class;
                    }
                }
            }
            if self.max_return < 7 {
                // Legacy records hold returns up to 7, but a header before LAS 1.4 counts five.
                for rec in self.buf.chunks_exact_mut(len) {
                    let (ret, num) = (rec[14] & 7, (rec[14] >> 3) & 7);
                    if ret > self.max_return || num > self.max_return {
                        self.losses.returns_above_max += 1;
                        let m = self.max_return;
                        rec[14] = (rec[14] & 0xc0) | (num.min(m) << 3) | ret.min(m);
                    }
                }
            }
        } else if records {
            for i in 0..c.len() {
                let rec = c.las_record(i).expect("invariant: checked above");
                self.convert(c, i, rec)?;
            }
        } else {
            for i in 0..c.len() {
                self.encode(c, i)?;
            }
        }
        for rec in self.buf.chunks_exact(len) {
            for a in 0..3 {
                let v = i32::from_le_bytes(rec[4 * a..4 * a + 4].try_into().expect("4 bytes"));
                self.grid[0][a] = self.grid[0][a].min(v);
                self.grid[1][a] = self.grid[1][a].max(v);
            }
        }
        let data = las::PointDataBuilder::new()
            .with_format(self.format)
            .with_transforms(self.transforms)
            .build_from_bytes(std::mem::take(&mut self.buf))
            .map_err(|e| Error::output(&self.out.target, e.to_string()))?;
        let w = self.w.0.as_mut().expect("invariant: open until finish");
        w.write_points(&data)
            .map_err(|e| Error::output(&self.out.target, e.to_string()))?;
        self.n += c.len() as u64;
        Ok(())
    }

    fn warnings(&mut self) -> Vec<String> {
        let l = &self.losses;
        let f = self.format.to_u8().unwrap_or(0);
        let t = self.out.target.display();
        let counted = [
            (
                l.classes_above_31,
                "had classes above 31, which point format {f} cannot hold: written as class 0",
            ),
            (
                l.returns_above_max,
                "had return numbers above {r}, which LAS {v} cannot hold: written as {r}",
            ),
            (
                l.scanner_channel,
                "had a scanner channel, which point format {f} cannot hold: dropped",
            ),
            (
                l.overlap_as_class_12,
                "had the overlap flag: written as class 12 (overlap)",
            ),
            (
                l.scan_angle_rounded,
                "had scan angles finer than 1°: rounded to whole degrees",
            ),
        ];
        let mut w = std::mem::take(&mut self.warnings);
        for (n, what) in counted {
            if n > 0 {
                let what = what
                    .replace("{f}", &f.to_string())
                    .replace("{r}", &self.max_return.to_string())
                    .replace("{v}", &self.version);
                w.push(format!("{t}: {n} points {what}"));
            }
        }
        self.losses = Losses::default();
        w
    }

    fn finish(mut self: Box<Self>) -> Result<u64> {
        let mut w = self.w.0.take().expect("invariant: open until finish");
        if let Err(e) = w.close() {
            // Dropped, the crate's writer would try to close again and panic.
            std::mem::forget(w);
            return Err(Error::output(&self.out.target, e.to_string()));
        }
        let mut inner = w
            .into_inner()
            .map_err(|e| Error::output(&self.out.target, e.to_string()))?;
        // The crate rounds the header's maxima up to the next grid step ((max − offset) / scale
        // lands a hair above an integer): write the bounds of the stored integers instead.
        if self.n > 0 {
            let t = [self.transforms.x, self.transforms.y, self.transforms.z];
            let mut b = Vec::with_capacity(48);
            for (a, t) in t.iter().enumerate() {
                for v in [self.grid[1][a], self.grid[0][a]] {
                    b.extend_from_slice(&t.direct(v).to_le_bytes());
                }
            }
            // max x, min x, max y, min y, max z, min z at byte 179 of every LAS header.
            inner
                .seek(std::io::SeekFrom::Start(179))
                .and_then(|_| inner.write_all(&b))
                .map_err(|e| self.out.err(e))?;
        }
        inner.flush().map_err(|e| self.out.err(e))?;
        drop(inner);
        let n = self.n;
        let LasWriter { out, .. } = *self;
        out.commit()?;
        Ok(n)
    }
}

/// The crate's LAS writer, which is never dropped unclosed: it closes itself on drop and panics
/// if that fails. An unfinished writer (an error upstream) is forgotten instead; its output is
/// abandoned anyway, and its buffers are leaked once.
struct Unclosed(Option<las::Writer<BufWriter<File>>>);

impl Drop for Unclosed {
    fn drop(&mut self) {
        if let Some(w) = self.0.take() {
            std::mem::forget(w);
        }
    }
}
