//! Coordinate reference systems: read from a LAS header's WKT or GeoTIFF-key (E)VLRs, reported by
//! `zedi info` (`srs`), carried by the LAS writer, and written as GeoTIFF keys when only an EPSG
//! code is known (`zedi synth`).
//!
//! zedi has no CRS database: it reports what the file says. The EPSG code comes from the WKT's
//! top-level `AUTHORITY`/`ID`, else from the GeoTIFF projected or geodetic key; the units from
//! the WKT's `UNIT`/`LENGTHUNIT`, else from the GeoTIFF unit keys, else from a short table of
//! codes known to be in metres (UTM zones, RD New, Lambert-93, …).

use serde::Serialize;

/// A unit of the coordinates, as the CRS names it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Unit {
    /// Its name ("metre", "US survey foot", "degree", …).
    pub name: String,
    /// Metres per unit for a length unit; `None` for an angle (geographic coordinates).
    pub metres: Option<f64>,
}

impl Unit {
    fn metre() -> Unit {
        Unit {
            name: "metre".into(),
            metres: Some(1.0),
        }
    }

    fn degree() -> Unit {
        Unit {
            name: "degree".into(),
            metres: None,
        }
    }

    /// True for a length unit of one metre.
    pub fn is_metre(&self) -> bool {
        self.metres.is_some_and(|m| (m - 1.0).abs() < 1e-9)
    }
}

/// Horizontal and vertical units; `None` where the file does not say.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Units {
    /// Units of x and y.
    pub horizontal: Option<Unit>,
    /// Units of z.
    pub vertical: Option<Unit>,
}

/// A coordinate reference system, as far as the file describes it.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Srs {
    /// The CRS's name (WKT's first string, or the GeoTIFF citation).
    pub name: Option<String>,
    /// The WKT text, when the file has one.
    pub wkt: Option<String>,
    /// EPSG code of the (horizontal) CRS, when the file gives one.
    pub epsg: Option<u32>,
    /// EPSG code of the vertical CRS, when the file gives one.
    pub vertical_epsg: Option<u32>,
    /// Units of the coordinates.
    pub units: Units,
    /// Where it was read from: "wkt", "geotiff", "wkt+geotiff", or "given" (set by zedi).
    pub from: String,
}

impl Srs {
    /// A projected CRS in metres known only by its EPSG code (e.g. 32646, WGS 84 / UTM 46N).
    pub fn projected_epsg(code: u32, name: &str) -> Srs {
        Srs {
            name: Some(name.into()),
            epsg: Some(code),
            units: Units {
                horizontal: Some(Unit::metre()),
                vertical: Some(Unit::metre()),
            },
            from: "given".into(),
            ..Srs::default()
        }
    }

    /// The CRS of a LAS header, from its WKT (E)VLR and GeoTIFF keys; `Err` names what could
    /// not be parsed (the file is still read).
    pub fn from_las(header: &las::Header) -> Result<Option<Srs>, String> {
        let wkt = header
            .get_wkt_crs_bytes()
            .map(|b| {
                String::from_utf8_lossy(b)
                    .trim_end_matches('\0')
                    .trim()
                    .to_string()
            })
            .filter(|s| !s.is_empty());
        let geotiff = header
            .get_geotiff_crs()
            .map_err(|e| format!("unreadable GeoTIFF CRS keys: {e}"))?;
        if wkt.is_none() && geotiff.is_none() {
            return Ok(None);
        }
        let mut srs = Srs::default();
        let mut from = Vec::new();
        if let Some(w) = &wkt {
            from.push("wkt");
            let root = wkt::parse(w).ok_or("unparsable WKT CRS")?;
            srs = wkt::describe(&root);
            srs.wkt = wkt;
        }
        if let Some(g) = geotiff {
            from.push("geotiff");
            let keys = GeoKeys::from(&g);
            srs.name = srs.name.or(keys.citation.clone());
            srs.epsg = srs.epsg.or(keys.epsg());
            srs.vertical_epsg = srs
                .vertical_epsg
                .or(keys.vertical.filter(|&c| is_code(c)).map(u32::from));
            srs.units.horizontal = srs.units.horizontal.or(keys.horizontal_unit());
            srs.units.vertical = srs
                .units
                .vertical
                .or(keys.vertical_unit.and_then(unit_for_code));
        }
        if srs.units.horizontal.is_none() {
            srs.units.horizontal = srs.epsg.and_then(known_unit);
        }
        srs.from = from.join("+");
        Ok(Some(srs))
    }

    /// The CRS a WKT text describes (E57's `coordinateMetadata`); `None` when it is empty or not
    /// WKT.
    pub fn from_wkt(text: &str) -> Option<Srs> {
        let w = text.trim_end_matches('\0').trim();
        let root = wkt::parse(w)?;
        let mut srs = wkt::describe(&root);
        if srs.units.horizontal.is_none() {
            srs.units.horizontal = srs.epsg.and_then(known_unit);
        }
        srs.wkt = Some(w.to_string());
        srs.from = "wkt".into();
        Some(srs)
    }

    /// A warning when the coordinates are geographic (angles: zedi measures lengths), naming
    /// the units; `None` for length units, which the measuring commands convert to metres
    /// (`io::units`), or unknown ones.
    pub fn units_warning(&self, extent_x: Option<f64>) -> Option<String> {
        let u = self.units.horizontal.as_ref()?;
        let crs = self.label();
        match u.metres {
            Some(_) => None,
            None => {
                let odd = extent_x.is_some_and(|x| x.abs() > 360.0);
                Some(format!(
                    "coordinates are geographic ({}, CRS {crs}), not metres{}",
                    u.name,
                    if odd {
                        "; but they exceed ±360, so the file's CRS record is probably wrong"
                    } else {
                        ": reproject the cloud to a projected CRS in metres first"
                    }
                ))
            }
        }
    }

    /// "EPSG:2154 (RGF93 / Lambert-93)", or the name, or "unnamed".
    pub fn label(&self) -> String {
        match (&self.epsg, &self.name) {
            (Some(c), Some(n)) => format!("EPSG:{c} ({n})"),
            (Some(c), None) => format!("EPSG:{c}"),
            (None, Some(n)) => n.clone(),
            (None, None) => "unnamed".into(),
        }
    }

    /// The GeoTIFF key directory VLR (LASF_Projection 34735) for this CRS's EPSG code, or `None`
    /// without one. Valid in every LAS version.
    pub fn geotiff_vlr(&self) -> Option<las::Vlr> {
        let code = u16::try_from(self.epsg?).ok().filter(|&c| c >= 1024)?;
        let geographic = self
            .units
            .horizontal
            .as_ref()
            .is_some_and(|u| u.metres.is_none());
        let mut keys: Vec<[u16; 4]> = vec![[1024, 0, 1, if geographic { 2 } else { 1 }]];
        keys.push(if geographic {
            [2048, 0, 1, code]
        } else {
            [3072, 0, 1, code]
        });
        if let Some(m) = self.units.horizontal.as_ref().and_then(|u| u.metres) {
            if let Some(unit) = code_for_metres(m) {
                keys.push([3076, 0, 1, unit]);
            }
        }
        let mut data = Vec::new();
        for v in [1u16, 1, 0, keys.len() as u16] {
            data.extend_from_slice(&v.to_le_bytes());
        }
        for k in keys {
            k.iter()
                .for_each(|v| data.extend_from_slice(&v.to_le_bytes()));
        }
        Some(las::Vlr {
            user_id: "LASF_Projection".into(),
            record_id: 34735,
            description: "GeoTIFF GeoKeyDirectoryTag".into(),
            data,
        })
    }
}

/// An EPSG code (GeoTIFF reserves 0–1023 and 32767+ for other meanings).
fn is_code(c: u16) -> bool {
    (1024..32767).contains(&c)
}

/// The GeoTIFF keys zedi uses.
#[derive(Debug, Default)]
struct GeoKeys {
    model: Option<u16>,
    projected: Option<u16>,
    geodetic: Option<u16>,
    vertical: Option<u16>,
    linear_unit: Option<u16>,
    angular_unit: Option<u16>,
    vertical_unit: Option<u16>,
    citation: Option<String>,
}

impl GeoKeys {
    fn from(g: &las::crs::GeoTiffCrs) -> GeoKeys {
        use las::crs::GeoTiffData;
        let mut k = GeoKeys::default();
        for e in &g.entries {
            match (&e.data, e.id) {
                (GeoTiffData::U16(v), 1024) => k.model = Some(*v),
                (GeoTiffData::U16(v), 2048) => k.geodetic = Some(*v),
                (GeoTiffData::U16(v), 2054) => k.angular_unit = Some(*v),
                (GeoTiffData::U16(v), 3072) => k.projected = Some(*v),
                (GeoTiffData::U16(v), 3076) => k.linear_unit = Some(*v),
                (GeoTiffData::U16(v), 4096) => k.vertical = Some(*v),
                (GeoTiffData::U16(v), 4099) => k.vertical_unit = Some(*v),
                (GeoTiffData::String(s), 1026 | 3073 | 2049) if k.citation.is_none() => {
                    let s = s.trim_end_matches(['|', '\0']).trim();
                    if !s.is_empty() {
                        k.citation = Some(s.to_string());
                    }
                }
                _ => {}
            }
        }
        k
    }

    fn geographic(&self) -> bool {
        self.model == Some(2) || (self.projected.is_none() && self.geodetic.is_some())
    }

    fn epsg(&self) -> Option<u32> {
        let code = if self.geographic() {
            self.geodetic
        } else {
            self.projected
        };
        code.filter(|&c| is_code(c)).map(u32::from)
    }

    fn horizontal_unit(&self) -> Option<Unit> {
        if self.geographic() {
            return Some(
                self.angular_unit
                    .and_then(unit_for_code)
                    .unwrap_or_else(Unit::degree),
            );
        }
        self.linear_unit.and_then(unit_for_code)
    }
}

/// EPSG unit codes.
fn unit_for_code(c: u16) -> Option<Unit> {
    let (name, metres) = match c {
        9001 => ("metre", Some(1.0)),
        9002 => ("foot", Some(0.3048)),
        9003 => ("US survey foot", Some(1200.0 / 3937.0)),
        9036 => ("kilometre", Some(1000.0)),
        9101 => ("radian", None),
        9102 => ("degree", None),
        _ => return None,
    };
    Some(Unit {
        name: name.into(),
        metres,
    })
}

fn code_for_metres(m: f64) -> Option<u16> {
    [(1.0, 9001), (0.3048, 9002), (1200.0 / 3937.0, 9003)]
        .iter()
        .find(|(f, _)| (f - m).abs() < 1e-12)
        .map(|&(_, c)| c)
}

/// Units of a few EPSG codes common in survey data, for files that give only the code.
fn known_unit(code: u32) -> Option<Unit> {
    let metric = matches!(code,
        32601..=32660 | 32701..=32760 // WGS 84 / UTM
        | 25828..=25838 // ETRS89 / UTM
        | 26901..=26923 // NAD83 / UTM
        | 2154 | 28992 | 27700 | 3857 | 2949 | 2193 | 3035 | 31467 | 31468);
    let geographic = matches!(code, 4326 | 4269 | 4258 | 4617 | 4283 | 4167 | 4979);
    if metric {
        Some(Unit::metre())
    } else if geographic {
        Some(Unit::degree())
    } else {
        None
    }
}

/// A small WKT (1 and 2) reader: enough to find the name, the authority code and the units.
mod wkt {
    use super::{Srs, Unit};

    /// One `KEYWORD[item, …]`.
    #[derive(Debug)]
    pub(super) struct Node {
        pub(super) key: String,
        pub(super) items: Vec<Item>,
    }

    #[derive(Debug)]
    pub(super) enum Item {
        Text(String),
        Word(String),
        Node(Node),
    }

    /// Parses the text; `None` if it is not WKT.
    pub(super) fn parse(s: &str) -> Option<Node> {
        let mut p = Parser {
            b: s.as_bytes(),
            i: 0,
            depth: 0,
        };
        let n = p.node()?;
        Some(n)
    }

    struct Parser<'a> {
        b: &'a [u8],
        i: usize,
        depth: usize,
    }

    impl Parser<'_> {
        fn skip_ws(&mut self) {
            while self.b.get(self.i).is_some_and(|c| c.is_ascii_whitespace()) {
                self.i += 1;
            }
        }

        fn word(&mut self) -> String {
            self.skip_ws();
            let start = self.i;
            while self
                .b
                .get(self.i)
                .is_some_and(|c| !b"[](),\"".contains(c) && !c.is_ascii_whitespace())
            {
                self.i += 1;
            }
            String::from_utf8_lossy(&self.b[start..self.i]).into_owned()
        }

        fn node(&mut self) -> Option<Node> {
            self.depth += 1;
            if self.depth > 64 {
                return None;
            }
            let key = self.word();
            if key.is_empty() {
                return None;
            }
            self.skip_ws();
            let mut items = Vec::new();
            if matches!(self.b.get(self.i), Some(b'[' | b'(')) {
                self.i += 1;
                loop {
                    self.skip_ws();
                    match *self.b.get(self.i)? {
                        b']' | b')' => {
                            self.i += 1;
                            break;
                        }
                        b',' => self.i += 1,
                        b'"' => items.push(Item::Text(self.text()?)),
                        _ => {
                            let save = self.i;
                            let w = self.word();
                            self.skip_ws();
                            if matches!(self.b.get(self.i), Some(b'[' | b'(')) {
                                self.i = save;
                                items.push(Item::Node(self.node()?));
                            } else if w.is_empty() {
                                return None;
                            } else {
                                items.push(Item::Word(w));
                            }
                        }
                    }
                }
            }
            self.depth -= 1;
            Some(Node { key, items })
        }

        fn text(&mut self) -> Option<String> {
            self.i += 1;
            let mut out = Vec::new();
            loop {
                let c = *self.b.get(self.i)?;
                self.i += 1;
                if c == b'"' {
                    if self.b.get(self.i) == Some(&b'"') {
                        out.push(b'"');
                        self.i += 1;
                        continue;
                    }
                    return Some(String::from_utf8_lossy(&out).into_owned());
                }
                out.push(c);
            }
        }
    }

    impl Node {
        fn key_is(&self, keys: &[&str]) -> bool {
            keys.iter().any(|k| self.key.eq_ignore_ascii_case(k))
        }

        fn children(&self) -> impl Iterator<Item = &Node> {
            self.items.iter().filter_map(|i| match i {
                Item::Node(n) => Some(n),
                _ => None,
            })
        }

        fn child(&self, keys: &[&str]) -> Option<&Node> {
            self.children().find(|n| n.key_is(keys))
        }

        fn first_text(&self) -> Option<String> {
            self.items.iter().find_map(|i| match i {
                Item::Text(t) => Some(t.clone()),
                _ => None,
            })
        }

        fn value(&self, k: usize) -> Option<String> {
            match self.items.get(k)? {
                Item::Text(t) | Item::Word(t) => Some(t.clone()),
                Item::Node(_) => None,
            }
        }

        /// The node's own EPSG code: `AUTHORITY["EPSG","2154"]` or `ID["EPSG",2154]`.
        fn epsg(&self) -> Option<u32> {
            let a = self.child(&["AUTHORITY", "ID"])?;
            let auth = a.value(0)?;
            auth.eq_ignore_ascii_case("EPSG")
                .then(|| a.value(1)?.trim().parse().ok())?
        }

        /// The node's unit: a direct `UNIT`/`LENGTHUNIT`/`ANGLEUNIT`, else that of its first axis.
        fn unit(&self) -> Option<Unit> {
            let u = self
                .child(&["UNIT", "LENGTHUNIT", "ANGLEUNIT"])
                .or_else(|| {
                    self.child(&["AXIS"])?
                        .child(&["UNIT", "LENGTHUNIT", "ANGLEUNIT"])
                })?;
            let name = u.value(0)?;
            let factor: f64 = u.value(1)?.trim().parse().ok()?;
            let angular = u.key_is(&["ANGLEUNIT"])
                || self.key_is(&["GEOGCS", "GEOGCRS", "GEOGRAPHICCRS"])
                || name.to_ascii_lowercase().contains("degree");
            Some(Unit {
                name,
                metres: (!angular).then_some(factor),
            })
        }
    }

    const HORIZONTAL: &[&str] = &[
        "PROJCS",
        "PROJCRS",
        "PROJECTEDCRS",
        "GEOGCS",
        "GEOGCRS",
        "GEOGRAPHICCRS",
        "GEODCRS",
        "GEODETICCRS",
        "GEOCCS",
    ];
    const VERTICAL: &[&str] = &["VERT_CS", "VERTCRS", "VERTICALCRS"];

    /// Name, EPSG code and units of a parsed CRS.
    pub(super) fn describe(root: &Node) -> Srs {
        let compound = root.key_is(&["COMPD_CS", "COMPOUNDCRS"]);
        let horizontal = if compound {
            root.child(HORIZONTAL)
        } else {
            Some(root).filter(|n| n.key_is(HORIZONTAL))
        };
        let vertical = if compound {
            root.child(VERTICAL)
        } else {
            Some(root).filter(|n| n.key_is(VERTICAL))
        };
        let hu = horizontal.and_then(Node::unit);
        Srs {
            name: root.first_text(),
            epsg: horizontal.and_then(Node::epsg).or_else(|| root.epsg()),
            vertical_epsg: vertical.and_then(Node::epsg),
            units: super::Units {
                vertical: vertical.and_then(Node::unit).or_else(|| {
                    // A projected CRS's z is conventionally in its linear unit.
                    hu.clone().filter(|u| u.metres.is_some())
                }),
                horizontal: hu,
            },
            ..Srs::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wkt1_compound_with_feet() {
        let w = r#"COMPD_CS["NAD83 / Oregon + NAVD88",PROJCS["NAD83(HARN) / Oregon GIC Lambert (ft)",GEOGCS["NAD83(HARN)",UNIT["degree",0.0174532925199433]],UNIT["foot",0.3048,AUTHORITY["EPSG","9002"]],AUTHORITY["EPSG","2994"]],VERT_CS["NAVD88 height (ft)",UNIT["foot",0.3048],AUTHORITY["EPSG","6360"]]]"#;
        let s = wkt::describe(&wkt::parse(w).unwrap());
        assert_eq!(s.epsg, Some(2994));
        assert_eq!(s.vertical_epsg, Some(6360));
        assert_eq!(s.units.horizontal.as_ref().unwrap().metres, Some(0.3048));
        assert!(s.units_warning(None).is_none());
    }

    #[test]
    fn wkt2_projected_metres() {
        let w = r#"PROJCRS["RGF93 v1 / Lambert-93",BASEGEOGCRS["RGF93 v1",ANGLEUNIT["degree",0.0174532925199433]],CS[Cartesian,2],AXIS["easting (X)",east,ORDER[1],LENGTHUNIT["metre",1]],AXIS["northing (Y)",north,ORDER[2],LENGTHUNIT["metre",1]],ID["EPSG",2154]]"#;
        let s = wkt::describe(&wkt::parse(w).unwrap());
        assert_eq!(s.epsg, Some(2154));
        assert!(s.units.horizontal.unwrap().is_metre());
    }

    #[test]
    fn malformed_wkt_is_none() {
        for w in ["", "PROJCS[\"a\"", "[[[", "PROJCS[\"unterminated]"] {
            assert!(wkt::parse(w).is_none(), "{w}");
        }
    }
}
