//! The survey's outputs over all sites: `summary.json`, `summary.csv` and `index.html` (a table
//! sorted by damage with links to each site's report, and a top view of the mosaics with each
//! site drawn where it stands, coloured by damage). `survey-merge` reads `summary.json` back.

use std::fmt::Write;

use serde::{Deserialize, Serialize};

use std::path::Path;

use super::catalog::{check_id, union, Area};
use super::state::{check_report, valid_box, SiteResult};
use crate::error::{Error, Result};
use crate::report::html::escape;
use crate::report::svg::{north_arrow, scale_bar, Frame};

/// One site in `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SummarySite {
    /// Its result.
    #[serde(flatten)]
    pub result: SiteResult,
    /// Its name.
    pub name: String,
    /// Where it is.
    pub area: Area,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Summary {
    /// Every site, sorted by id.
    pub sites: Vec<SummarySite>,
    /// Wall time of the run; for a merge, the sum over the shards.
    pub seconds: f64,
    /// Bounding boxes `[xmin, ymin, xmax, ymax]` of the mosaics, where known.
    #[serde(default)]
    pub mosaics: Vec<[f64; 4]>,
    /// zedi's version.
    #[serde(default)]
    pub zedi_version: String,
    /// The mosaics' coordinate system as their files state it (`srs` of report.json; null when
    /// they state none): the x, y of the sites are in it.
    #[serde(default)]
    pub srs: Option<serde_json::Value>,
}

impl Summary {
    /// Reads and checks `dir/summary.json` as survey-merge does with a shard's.
    pub fn load(dir: &Path) -> Result<Summary> {
        let path = dir.join("summary.json");
        let bytes = std::fs::read(&path).map_err(|e| Error::io(&path, e))?;
        Summary::parse(&bytes, &path)
    }

    /// Parses and checks the bytes of a `summary.json` (`path` names it in errors). The ids
    /// name folders that survey-merge reads and writes, so each is checked as the catalog checks
    /// it ([`check_id`]: a plain name, never a path), and so are each site's report (none, or
    /// `<id>/report.json`) and area, and the mosaics' boxes.
    pub fn parse(bytes: &[u8], path: &Path) -> Result<Summary> {
        let s: Summary =
            serde_json::from_slice(bytes).map_err(|e| Error::malformed(path, e.to_string()))?;
        let bad = |msg: String| Error::malformed(path, format!("{msg}; it cannot be merged"));
        for site in &s.sites {
            let id = &site.result.id;
            check_id(id).map_err(|e| bad(format!("site {e}")))?;
            check_report(&site.result).map_err(&bad)?;
            site.area
                .check()
                .map_err(|e| bad(format!("site '{id}': {e}")))?;
        }
        if !s.mosaics.iter().all(valid_box) {
            return Err(bad(
                "a mosaic's box is not four finite numbers, min ≤ max".into()
            ));
        }
        if !(s.seconds.is_finite() && s.seconds >= 0.0) {
            return Err(bad(format!("seconds {} is not a duration", s.seconds)));
        }
        Ok(s)
    }

    /// Sites that failed.
    pub fn failed(&self) -> usize {
        self.sites
            .iter()
            .filter(|s| s.result.status == "failed")
            .count()
    }

    /// Sites measured whose figure is unreliable.
    pub fn unreliable(&self) -> usize {
        self.sites
            .iter()
            .filter(|s| s.result.status == "unreliable")
            .count()
    }

    /// `summary.csv`.
    pub fn to_csv(&self) -> String {
        let mut s = String::from(
            "id,name,status,damage_percent,damage_lo,damage_hi,volume_m3,reference_volume_m3,report,error,x,y\n",
        );
        let num = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.4}"));
        for site in &self.sites {
            let r = &site.result;
            let [lo, hi] = r.damage_percent_interval.map_or([None; 2], |i| i.map(Some));
            let [x, y] = site.area.center();
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{},{},{x:.3},{y:.3}",
                csv_field(&r.id),
                csv_field(&site.name),
                r.status,
                num(r.damage_percent),
                num(lo),
                num(hi),
                num(r.volume_m3),
                num(r.reference_volume_m3),
                csv_field(r.report.as_deref().unwrap_or("")),
                csv_field(r.error.as_deref().unwrap_or(""))
            );
        }
        s
    }

    /// `index.html`: self-contained (inline SVG and CSS, no script, no network).
    pub fn to_html(&self, title: &str) -> String {
        let mut s = String::new();
        let ok = self.sites.len() - self.failed();
        let _ = write!(
            s,
            "<!doctype html><html lang=en><meta charset=utf-8><title>zedi survey: {t}</title>\
<style>body{{font:15px/1.45 system-ui,sans-serif;margin:2em auto;max-width:1100px;color:#222}}\
table{{border-collapse:collapse}}td,th{{padding:.2em .7em;border-bottom:1px solid #ddd;text-align:right}}\
th:nth-child(-n+3),td:nth-child(-n+3){{text-align:left}}.failed{{color:#a00}}\
.sw{{display:inline-block;width:.9em;height:.9em;vertical-align:middle;border:1px solid #555}}</style><body>\
<h1>zedi survey: {t}</h1><p>{} sites: {ok} measured, {} failed. zedi {}.</p>",
            self.sites.len(),
            self.failed(),
            escape(&self.zedi_version),
            t = escape(title)
        );
        s += &self.top_view();
        s += "<h2>Sites by damage</h2><table><tr><th>site</th><th>name</th><th>status</th>\
<th>damage %</th><th>interval %</th><th>remaining m³</th><th>reference m³</th></tr>";
        let mut order: Vec<&SummarySite> = self.sites.iter().collect();
        // Most damaged first; failed sites last, by id.
        order.sort_by(|a, b| {
            let d = |s: &SummarySite| s.result.damage_percent.unwrap_or(f64::NEG_INFINITY);
            d(b).total_cmp(&d(a)).then(a.result.id.cmp(&b.result.id))
        });
        for site in order {
            let r = &site.result;
            let link = match &r.report {
                Some(rep) => format!(
                    "<a href='{}'>{}</a>",
                    escape(&rep.replace("report.json", "report.html")),
                    escape(&r.id)
                ),
                None => escape(&r.id),
            };
            let f = |v: Option<f64>, d: usize| v.map_or("–".into(), |v| format!("{v:.d$}"));
            let interval = r
                .damage_percent_interval
                .map_or("–".into(), |i| format!("{:.2} – {:.2}", i[0], i[1]));
            let status = match &r.error {
                Some(e) => format!("<span class=failed>{}: {}</span>", r.status, escape(e)),
                None => r.status.clone(),
            };
            let _ = write!(
                s,
                "<tr><td><span class=sw style='background:{}'></span> {link}</td><td>{}</td><td>{status}</td>\
<td>{}</td><td>{interval}</td><td>{}</td><td>{}</td></tr>",
                colour(r.damage_percent),
                escape(&site.name),
                f(r.damage_percent, 2),
                f(r.volume_m3, 1),
                f(r.reference_volume_m3, 1)
            );
        }
        s += "</table></body></html>\n";
        s
    }

    /// An SVG top view: the mosaics' extents, and each site's area coloured by its damage
    /// (grey and dashed when it failed), north up.
    fn top_view(&self) -> String {
        let boxes: Vec<[f64; 4]> = self
            .sites
            .iter()
            .map(|s| s.area.bbox())
            .chain(self.mosaics.iter().copied())
            .collect();
        if boxes.is_empty() {
            return String::new();
        }
        let b = union(boxes.iter().copied());
        let margin = 0.04 * (b[2] - b[0]).max(b[3] - b[1]).max(1.0);
        let (x0, y1) = (b[0] - margin, b[3] + margin);
        let (w, h) = (b[2] - b[0] + 2.0 * margin, b[3] - b[1] + 2.0 * margin);
        let scale = 900.0 / w.max(h);
        let px = |x: f64| (x - x0) * scale;
        let py = |y: f64| (y1 - y) * scale;
        let mut s = format!(
            "<h2>Map</h2><svg xmlns='http://www.w3.org/2000/svg' width='{:.0}' height='{:.0}' \
style='background:#f7f5ef;border:1px solid #ccc'>",
            w * scale,
            h * scale
        );
        for m in &self.mosaics {
            let _ = write!(
                s,
                "<rect x='{:.1}' y='{:.1}' width='{:.1}' height='{:.1}' fill='#e8e2d0' stroke='#bba'/>",
                px(m[0]),
                py(m[3]),
                (m[2] - m[0]) * scale,
                (m[3] - m[1]) * scale
            );
        }
        for site in &self.sites {
            let r = &site.result;
            let style = format!(
                "fill='{}' fill-opacity='0.8' stroke='#333'{}",
                colour(r.damage_percent),
                if r.status == "ok" {
                    ""
                } else {
                    " stroke-dasharray='4 3'"
                }
            );
            let tip = format!(
                "<title>{} ({}): {}</title>",
                escape(&r.id),
                escape(&site.name),
                r.damage_percent
                    .map_or_else(|| r.status.clone(), |d| format!("{d:.2} %"))
            );
            let (cx, cy) = match &site.area {
                Area::Circle { center, radius_m } => {
                    let _ = write!(
                        s,
                        "<circle cx='{:.1}' cy='{:.1}' r='{:.1}' {style}>{tip}</circle>",
                        px(center[0]),
                        py(center[1]),
                        (radius_m * scale).max(2.0)
                    );
                    (px(center[0]), py(center[1]))
                }
                Area::Polygon { roi } => {
                    let pts: Vec<String> = roi
                        .iter()
                        .map(|p| format!("{:.1},{:.1}", px(p[0]), py(p[1])))
                        .collect();
                    let _ = write!(
                        s,
                        "<polygon points='{}' {style}>{tip}</polygon>",
                        pts.join(" ")
                    );
                    let n = roi.len() as f64;
                    (
                        px(roi.iter().map(|p| p[0]).sum::<f64>() / n),
                        py(roi.iter().map(|p| p[1]).sum::<f64>() / n),
                    )
                }
            };
            let _ = write!(
                s,
                "<text x='{cx:.1}' y='{cy:.1}' font-size='11' text-anchor='middle'>{}</text>",
                escape(&r.id)
            );
        }
        let frame = Frame {
            x: [x0, x0 + w],
            y: [y1 - h, y1],
            px: [0.0, 0.0, w * scale, h * scale],
        };
        s += &scale_bar(&frame);
        s += &north_arrow(w * scale - 28.0, 36.0, 0.0);
        s += "</svg><p>Each site where it stands (its area), coloured by damage: ";
        for d in [0.0, 10.0, 25.0, 50.0] {
            let _ = write!(
                s,
                "<span class=sw style='background:{}'></span> {}{d:.0} % ",
                colour(Some(d)),
                if d >= 50.0 { "≥ " } else { "" }
            );
        }
        let _ = write!(
            s,
            "<span class=sw style='background:#999'></span> failed (dashed: not ok). \
Shaded rectangles: the mosaics' extents. North up; coordinates: {}. \
<code>summary.geojson</code> beside this page opens in QGIS as a layer of the sites.</p>",
            escape(&self.srs_name())
        );
        s
    }
}

impl Summary {
    /// The coordinate system in a few words.
    pub fn srs_name(&self) -> String {
        let Some(v) = &self.srs else {
            return "not stated by the mosaics' files".into();
        };
        match (v["name"].as_str(), v["epsg"].as_u64()) {
            (Some(n), Some(e)) => format!("{n} (EPSG:{e})"),
            (Some(n), None) => n.to_string(),
            (None, Some(e)) => format!("EPSG:{e}"),
            (None, None) => "stated, unnamed".into(),
        }
    }

    /// `summary.geojson`: one point per site at its position with the summary's fields. The
    /// coordinates are the mosaics' own (GeoJSON's RFC 7946 expects WGS 84 longitude and
    /// latitude; zedi has no projection library), so when the CRS's EPSG code is known the
    /// legacy `crs` member of GeoJSON 2008 names it, which QGIS and GDAL read.
    pub fn to_geojson(&self) -> serde_json::Value {
        let features: Vec<serde_json::Value> = self
            .sites
            .iter()
            .map(|site| {
                let r = &site.result;
                let [x, y] = site.area.center();
                let [lo, hi] = r.damage_percent_interval.map_or([None; 2], |i| i.map(Some));
                serde_json::json!({
                    "type": "Feature",
                    "id": r.id,
                    "geometry": {"type": "Point", "coordinates": [x, y]},
                    "properties": {
                        "id": r.id,
                        "name": site.name,
                        "status": r.status,
                        "damage_percent": r.damage_percent,
                        "damage_lo": lo,
                        "damage_hi": hi,
                        "volume_m3": r.volume_m3,
                        "reference_volume_m3": r.reference_volume_m3,
                        "report": r.report.as_ref().map(|p| p.replace("report.json", "report.html")),
                        "error": r.error,
                        "x": x,
                        "y": y,
                    },
                })
            })
            .collect();
        let mut g = serde_json::json!({
            "type": "FeatureCollection",
            "name": "zedi_sites",
            "features": features,
        });
        if let Some(e) = self.srs.as_ref().and_then(|v| v["epsg"].as_u64()) {
            g["crs"] = serde_json::json!({
                "type": "name",
                "properties": {"name": format!("urn:ogc:def:crs:EPSG::{e}")},
            });
        }
        g
    }
}

/// Green at 0 % damage to red at 50 % and more; grey when unknown.
fn colour(d: Option<f64>) -> String {
    match d {
        Some(d) => format!(
            "hsl({:.0},70%,45%)",
            120.0 * (1.0 - (d / 50.0).clamp(0.0, 1.0))
        ),
        None => "#999".into(),
    }
}

/// A CSV field, quoted when it holds a comma, a quote or a line break.
fn csv_field(s: &str) -> String {
    // A field a spreadsheet would take for a formula is prefixed with a quote.
    let s = &if s.starts_with(['=', '+', '-', '@', '\t', '\r']) {
        format!("'{s}")
    } else {
        s.to_string()
    };
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}
