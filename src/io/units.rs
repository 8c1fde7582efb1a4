//! The units of a cloud's coordinates, and measuring a cloud that is not in metres as if it were.
//!
//! zedi's defaults are metres (the plane and cluster distances, the ROI margin and sizes, the
//! voxel columns, the bridge, the local ground's tiles, the floors and ceilings of what it
//! measures on the data), and so is the reference profile (`from_m`, `width_*_m`). Rather than
//! scale each of those by the units (and miss one), a cloud in other units is streamed in
//! metres: [`InMetres`] multiplies its coordinates as they are decoded, so every stage, default
//! and profile sees the cloud a metre survey of the same monument would give, and every figure
//! comes out in metres and cubic metres. What the user gives (`--plane-distance`, `--roi`,
//! `--base-z`, …) is in the cloud's own units and is converted by the caller with
//! [`CloudUnits::h`] and [`CloudUnits::v`]; what zedi writes as a cloud (`zedi clean --out`,
//! `monument.ply`) is in the cloud's own units again.
//!
//! `--units auto` (the default) takes the units from the file's CRS ([`super::srs`]); a file that
//! states none, or an angle (a geographic CRS), is taken as metres, as before units were known.

use serde::Serialize;

use super::srs::Srs;
use super::{Access, Meta, ScanInfo, Source};
use crate::cloud::{Columns, PointChunk};
use crate::error::Result;

/// Metres in a US survey foot.
pub const US_FOOT: f64 = 1200.0 / 3937.0;
/// Metres in an international foot.
pub const FOOT: f64 = 0.3048;
/// Smallest and largest metres per unit `--units` takes (a millimetre, a kilometre).
pub const METRES_PER_UNIT: crate::limits::Range = crate::limits::Range {
    key: "units",
    min: 1e-3,
    above_min: false,
    max: 1e3,
};

/// What `--units` (or a site's `units`) says.
#[derive(Debug, Clone, PartialEq)]
pub enum UnitsOption {
    /// From the file's CRS; metres when it states none.
    Auto,
    /// Given: a unit's name and its metres.
    Given {
        /// "metre", "foot", "US survey foot", or the number as written.
        name: String,
        /// Metres per unit.
        metres: f64,
    },
}

impl UnitsOption {
    /// Parses `auto`, `m`, `ft`, `us-ft` or a number of metres per unit (0.001–1000).
    pub fn parse(s: &str) -> std::result::Result<UnitsOption, String> {
        let t = s.trim();
        let given = |name: &str, metres: f64| UnitsOption::Given {
            name: name.into(),
            metres,
        };
        Ok(match t.to_ascii_lowercase().as_str() {
            "auto" => UnitsOption::Auto,
            "m" | "metre" | "meter" => given("metre", 1.0),
            "ft" | "foot" | "feet" => given("foot", FOOT),
            "us-ft" | "us-foot" | "ftus" => given("US survey foot", US_FOOT),
            _ => match t.parse::<f64>() {
                Ok(m) if METRES_PER_UNIT.holds(m) => given(&format!("{} m", m), m),
                _ => {
                    return Err(format!(
                        "--units '{s}': expected auto, m, ft, us-ft or the metres in one unit, \
                         {}",
                        METRES_PER_UNIT.allowed()
                    ))
                }
            },
        })
    }

    /// How the option was written back: `auto`, `m`, `ft`, `us-ft` or the number (the
    /// survey's content key holds it).
    pub fn spec(&self) -> String {
        match self {
            UnitsOption::Auto => "auto".into(),
            UnitsOption::Given { metres, .. } => {
                let m = *metres;
                if m == 1.0 {
                    "m".into()
                } else if m == FOOT {
                    "ft".into()
                } else if m == US_FOOT {
                    "us-ft".into()
                } else {
                    format!("{m}")
                }
            }
        }
    }
}

/// Where the units a run used came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum UnitsFrom {
    /// The file's coordinate reference system.
    Crs,
    /// `--units` (or the site's `units`).
    Option,
    /// Neither said: metres.
    Default,
}

/// The units of a cloud's coordinates as a run used them (report.json's `units`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CloudUnits {
    /// The horizontal unit's name.
    pub name: String,
    /// Metres per unit of x and y.
    pub metres_per_unit: f64,
    /// The vertical unit's name.
    pub vertical_name: String,
    /// Metres per unit of z.
    pub vertical_metres_per_unit: f64,
    /// Where they came from.
    pub from: UnitsFrom,
    /// The option as given (`auto`, `ft`, …).
    pub option: String,
}

impl CloudUnits {
    /// Metres, as no option or CRS said otherwise.
    pub fn metres() -> CloudUnits {
        CloudUnits {
            name: "metre".into(),
            metres_per_unit: 1.0,
            vertical_name: "metre".into(),
            vertical_metres_per_unit: 1.0,
            from: UnitsFrom::Default,
            option: "auto".into(),
        }
    }

    /// The units `option` gives a file whose CRS is `srs`: the option's when given, else the
    /// CRS's length units (z in its vertical unit, else in the horizontal one), else metres.
    pub fn resolve(option: &UnitsOption, srs: Option<&Srs>) -> CloudUnits {
        let spec = option.spec();
        if let UnitsOption::Given { name, metres } = option {
            return CloudUnits {
                name: name.clone(),
                metres_per_unit: *metres,
                vertical_name: name.clone(),
                vertical_metres_per_unit: *metres,
                from: UnitsFrom::Option,
                option: spec,
            };
        }
        let length = |u: Option<&super::srs::Unit>| {
            u.and_then(|u| {
                Some((
                    u.name.clone(),
                    u.metres.filter(|m| METRES_PER_UNIT.holds(*m))?,
                ))
            })
        };
        let Some((name, metres)) = srs.and_then(|s| length(s.units.horizontal.as_ref())) else {
            return CloudUnits::metres();
        };
        let (vertical_name, vertical) = srs
            .and_then(|s| length(s.units.vertical.as_ref()))
            .unwrap_or((name.clone(), metres));
        CloudUnits {
            name,
            metres_per_unit: metres,
            vertical_name,
            vertical_metres_per_unit: vertical,
            from: UnitsFrom::Crs,
            option: spec,
        }
    }

    /// The units of `option` for a survey whose mosaics have the CRSs `srs`: with `auto`, the
    /// mosaics must agree.
    pub fn resolve_all(
        option: &UnitsOption,
        srs: &[Option<Srs>],
    ) -> std::result::Result<CloudUnits, String> {
        let mut all = srs.iter().map(|s| CloudUnits::resolve(option, s.as_ref()));
        let first = all
            .next()
            .unwrap_or_else(|| CloudUnits::resolve(option, None));
        match all.find(|u| u.factors() != first.factors()) {
            Some(other) => Err(format!(
                "the mosaics are in different units ({} and {}): measure them apart, or give --units",
                first.describe(),
                other.describe()
            )),
            None => Ok(first),
        }
    }

    /// True when nothing is converted.
    pub fn is_metres(&self) -> bool {
        self.factors() == [1.0; 3]
    }

    /// Metres per unit of x, y and z.
    pub fn factors(&self) -> [f64; 3] {
        let (h, v) = (self.metres_per_unit, self.vertical_metres_per_unit);
        [h, h, v]
    }

    /// A horizontal length (or x, y) in the cloud's units, in metres.
    pub fn h(&self, v: f64) -> f64 {
        v * self.metres_per_unit
    }

    /// A vertical length (or z) in the cloud's units, in metres.
    pub fn v(&self, v: f64) -> f64 {
        v * self.vertical_metres_per_unit
    }

    /// "US survey foot, 0.3048006 m each", with z's when it differs.
    pub fn describe(&self) -> String {
        let one = |name: &str, m: f64| {
            if m == 1.0 {
                name.to_string()
            } else {
                format!("{name}, {} m each", crate::limits::num(m))
            }
        };
        let h = one(&self.name, self.metres_per_unit);
        if self.vertical_metres_per_unit == self.metres_per_unit {
            h
        } else {
            format!(
                "{h} (z in {})",
                one(&self.vertical_name, self.vertical_metres_per_unit)
            )
        }
    }

    /// The one line to tell the user when the cloud is not in metres: its units, where they
    /// came from, and what was done; `None` for metres. `srs` names the CRS.
    pub fn note(&self, srs: Option<&Srs>) -> Option<String> {
        if self.is_metres() {
            return None;
        }
        let from = match self.from {
            UnitsFrom::Crs => format!(
                "from the CRS {}",
                srs.map_or("of the file".into(), Srs::label)
            ),
            UnitsFrom::Option => format!("--units {}", self.option),
            UnitsFrom::Default => "by default".into(),
        };
        Some(format!(
            "coordinates in {} ({from}): measured in metres: the defaults and the reference \
             profile are metres, options are read in the cloud's units, reports are in metres \
             and m³, written clouds keep the cloud's units",
            self.describe(),
        ))
    }

    /// A warning when `--units` contradicts the length units the CRS states.
    pub fn contradiction(&self, srs: Option<&Srs>) -> Option<String> {
        if self.from != UnitsFrom::Option {
            return None;
        }
        let crs = CloudUnits::resolve(&UnitsOption::Auto, srs);
        (crs.from == UnitsFrom::Crs && crs.factors() != self.factors()).then(|| {
            format!(
                "--units {} says {}, but the file's CRS {} says {}: --units is used",
                self.option,
                self.describe(),
                srs.map_or(String::new(), Srs::label),
                crs.describe()
            )
        })
    }
}

/// How a source's decoded coordinates are turned into metres (`Meta::scale`): the stream decodes
/// each chunk relative to `decode_origin`, and turns each coordinate into metres relative to the
/// source's `origin` (computed in f64, so that each is rounded to f32 once more only, as a
/// metre file's would be against that origin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scale {
    /// Metres per unit of x, y and z.
    pub factors: [f64; 3],
    /// The origin the file's decoder works in (the source's origin, in the cloud's units).
    pub decode_origin: [f64; 3],
}

impl Scale {
    /// Converts a decoded chunk (relative to `decode_origin`) into metres relative to
    /// `origin`.
    pub fn apply(&self, chunk: &mut PointChunk, origin: [f64; 3]) {
        let cols = [&mut chunk.x, &mut chunk.y, &mut chunk.z];
        for (a, col) in cols.into_iter().enumerate() {
            let (o, f, to) = (self.decode_origin[a], self.factors[a], origin[a]);
            col.iter_mut()
                .for_each(|v| *v = ((o + f64::from(*v)) * f - to) as f32);
        }
        chunk.origin = origin;
    }

    /// The inverse: a chunk in metres (relative to its origin) back into the cloud's units,
    /// relative to `decode_origin`.
    pub fn undo(&self, chunk: &mut PointChunk) {
        let cols = [&mut chunk.x, &mut chunk.y, &mut chunk.z];
        for (a, col) in cols.into_iter().enumerate() {
            let (o, f, to) = (chunk.origin[a], self.factors[a], self.decode_origin[a]);
            col.iter_mut()
                .for_each(|v| *v = ((o + f64::from(*v)) / f - to) as f32);
        }
        chunk.origin = self.decode_origin;
    }
}

/// A source streamed in metres: the same file, its coordinates × the units' metres.
pub struct InMetres<'a> {
    inner: &'a dyn Source,
    meta: Meta,
}

impl<'a> InMetres<'a> {
    /// `source` in metres under `units`.
    pub fn new(source: &'a dyn Source, units: &CloudUnits) -> InMetres<'a> {
        let mut meta = source.meta().clone();
        let factors = units.factors();
        let decode_origin = meta.origin;
        // The origin a file in metres would have (`io::origin_near` of a typical point).
        let typical = super::sample_point(source, meta.declared_points.unwrap_or(1024))
            .unwrap_or(decode_origin);
        meta.origin = super::origin_near([0, 1, 2].map(|a| typical[a] * factors[a]));
        meta.scale = Some(Scale {
            factors,
            decode_origin,
        });
        InMetres {
            inner: source,
            meta,
        }
    }
}

impl Source for InMetres<'_> {
    fn meta(&self) -> &Meta {
        &self.meta
    }

    fn scans(&self) -> &[ScanInfo] {
        self.inner.scans()
    }

    fn access(&self, columns: Columns) -> Result<Access<'_>> {
        self.inner.access(columns)
    }
}

/// `source` itself when `units` are metres, else it in metres.
pub fn in_metres<'a>(source: &'a dyn Source, units: &CloudUnits) -> Box<dyn Source + 'a> {
    if units.is_metres() {
        Box::new(Same(source))
    } else {
        Box::new(InMetres::new(source, units))
    }
}

/// A source as it is.
struct Same<'a>(&'a dyn Source);

impl Source for Same<'_> {
    fn meta(&self) -> &Meta {
        self.0.meta()
    }

    fn scans(&self) -> &[ScanInfo] {
        self.0.scans()
    }

    fn access(&self, columns: Columns) -> Result<Access<'_>> {
        self.0.access(columns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_names_and_numbers_and_refuses_the_rest() {
        assert_eq!(UnitsOption::parse("auto").unwrap(), UnitsOption::Auto);
        for (s, m, spec) in [
            ("m", 1.0, "m"),
            ("FT", FOOT, "ft"),
            ("us-ft", US_FOOT, "us-ft"),
            ("0.5", 0.5, "0.5"),
        ] {
            let o = UnitsOption::parse(s).unwrap();
            assert!(
                matches!(&o, UnitsOption::Given { metres, .. } if *metres == m),
                "{s}"
            );
            assert_eq!(o.spec(), spec);
            assert_eq!(UnitsOption::parse(&o.spec()).unwrap(), o, "{s}");
        }
        for bad in ["", "yards", "0", "-1", "1e9", "NaN", "inf"] {
            let e = UnitsOption::parse(bad).unwrap_err();
            assert!(e.starts_with("--units") && !e.contains('\n'), "{bad}: {e}");
        }
    }

    fn srs(h: Option<(&str, Option<f64>)>, v: Option<(&str, f64)>) -> Srs {
        let unit = |(name, metres): (&str, Option<f64>)| super::super::srs::Unit {
            name: name.into(),
            metres,
        };
        Srs {
            units: super::super::srs::Units {
                horizontal: h.map(unit),
                vertical: v.map(|(n, m)| unit((n, Some(m)))),
            },
            ..Srs::default()
        }
    }

    #[test]
    fn auto_takes_the_crs_length_units_else_metres() {
        let feet = srs(Some(("US survey foot", Some(US_FOOT))), None);
        let u = CloudUnits::resolve(&UnitsOption::Auto, Some(&feet));
        assert_eq!(u.from, UnitsFrom::Crs);
        assert_eq!(u.factors(), [US_FOOT; 3]);
        assert!(u.note(Some(&feet)).unwrap().contains("US survey foot"));
        // z in metres under x, y in feet.
        let mixed = srs(Some(("foot", Some(FOOT))), Some(("metre", 1.0)));
        let u = CloudUnits::resolve(&UnitsOption::Auto, Some(&mixed));
        assert_eq!(u.factors(), [FOOT, FOOT, 1.0]);
        // Degrees, no units, no CRS: metres by default.
        for s in [
            Some(srs(Some(("degree", None)), None)),
            Some(srs(None, None)),
            None,
        ] {
            let u = CloudUnits::resolve(&UnitsOption::Auto, s.as_ref());
            assert_eq!(u, CloudUnits::metres());
            assert!(u.note(s.as_ref()).is_none());
        }
        // The option wins, and says so when the CRS disagrees.
        let m = UnitsOption::parse("m").unwrap();
        let u = CloudUnits::resolve(&m, Some(&feet));
        assert_eq!((u.from, u.is_metres()), (UnitsFrom::Option, true));
        assert!(u.contradiction(Some(&feet)).is_some());
        assert!(u.contradiction(None).is_none());
    }

    #[test]
    fn mosaics_in_different_units_are_refused_under_auto() {
        let feet = Some(srs(Some(("foot", Some(FOOT))), None));
        let auto = UnitsOption::Auto;
        assert!(CloudUnits::resolve_all(&auto, &[feet.clone(), None]).is_err());
        assert!(CloudUnits::resolve_all(&auto, &[feet.clone(), feet.clone()]).is_ok());
        let ft = UnitsOption::parse("ft").unwrap();
        assert!(CloudUnits::resolve_all(&ft, &[feet, None]).is_ok());
    }

    #[test]
    fn scale_and_undo_round_trip() {
        let s = Scale {
            factors: [FOOT, FOOT, 1.0],
            decode_origin: [1024.0, 2048.0, 0.0],
        };
        let mut c = PointChunk {
            origin: s.decode_origin,
            x: vec![1.0, 2.0],
            y: vec![3.0, 4.0],
            z: vec![5.0, 6.0],
            ..PointChunk::default()
        };
        let before = c.absolute(1);
        let origin = [1024.0 * FOOT, 2048.0 * FOOT, 0.0];
        s.apply(&mut c, origin);
        let m = c.absolute(1);
        assert!((m[0] - before[0] * FOOT).abs() < 1e-4 && (m[2] - 6.0).abs() < 1e-6);
        s.undo(&mut c);
        let back = c.absolute(1);
        assert!((0..3).all(|a| (back[a] - before[a]).abs() < 1e-4));
    }
}
