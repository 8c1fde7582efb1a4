//! The site catalog (`sites.toml`): which monuments a survey measures, where they stand, their
//! reference profiles and their own run parameters. Format in docs/formats.md.
//!
//! Loading checks everything that can be checked without the mosaics, and names the file and
//! the site in every error, so that a nightly job fails at once on a bad catalog rather than
//! hours later on one site.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Where a site is: the points of the mosaics inside it feed the site's measurement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Area {
    /// A circle.
    Circle {
        /// Centre, the mosaic's x, y.
        center: [f64; 2],
        /// Radius, the mosaic's units.
        radius_m: f64,
    },
    /// A simple polygon (even-odd rule), at least three vertices, not closed explicitly.
    Polygon {
        /// Vertices, the mosaic's x, y.
        roi: Vec<[f64; 2]>,
    },
}

impl Area {
    /// The bounding box `[xmin, ymin, xmax, ymax]`.
    pub fn bbox(&self) -> [f64; 4] {
        match self {
            Area::Circle { center, radius_m } => [
                center[0] - radius_m,
                center[1] - radius_m,
                center[0] + radius_m,
                center[1] + radius_m,
            ],
            Area::Polygon { roi } => union(roi.iter().map(|p| [p[0], p[1], p[0], p[1]])),
        }
    }

    /// The site's position: a circle's centre, a polygon's vertex mean.
    pub fn center(&self) -> [f64; 2] {
        match self {
            Area::Circle { center, .. } => *center,
            Area::Polygon { roi } => {
                let n = roi.len().max(1) as f64;
                [
                    roi.iter().map(|p| p[0]).sum::<f64>() / n,
                    roi.iter().map(|p| p[1]).sum::<f64>() / n,
                ]
            }
        }
    }

    /// True when (x, y) is inside (the boundary of a circle counts as inside).
    pub fn contains(&self, x: f64, y: f64) -> bool {
        match self {
            Area::Circle { center, radius_m } => {
                let (dx, dy) = (x - center[0], y - center[1]);
                dx * dx + dy * dy <= radius_m * radius_m
            }
            Area::Polygon { roi } => {
                // Even-odd rule: count the edges a ray towards +x crosses.
                let mut inside = false;
                let mut j = roi.len() - 1;
                for i in 0..roi.len() {
                    let (a, b) = (roi[i], roi[j]);
                    if (a[1] > y) != (b[1] > y)
                        && x < (b[0] - a[0]) * (y - a[1]) / (b[1] - a[1]) + a[0]
                    {
                        inside = !inside;
                    }
                    j = i;
                }
                inside
            }
        }
    }
}

impl Area {
    /// Checks the numbers of an area wherever one is read (a catalog, a shard's summary.json):
    /// finite, within ±[`MAX_COORD`], a radius above 0 and at most [`MAX_RADIUS`], a polygon of
    /// 3 to [`MAX_ROI_VERTICES`] vertices.
    pub fn check(&self) -> std::result::Result<(), String> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        match self {
            Area::Circle { center, radius_m } => {
                if !finite(center) {
                    return Err("`center` must be two finite numbers".into());
                }
                if !finite_coords(center) {
                    return Err(format!(
                        "`center` must be two numbers from {} to {}",
                        crate::limits::num(-MAX_COORD),
                        crate::limits::num(MAX_COORD)
                    ));
                }
                let r = *radius_m;
                if !(r.is_finite() && r > 0.0 && r <= MAX_RADIUS) {
                    return Err(format!(
                        "`radius_m` must be a number above 0 and at most {}, not {}",
                        crate::limits::num(MAX_RADIUS),
                        crate::limits::num(r)
                    ));
                }
            }
            Area::Polygon { roi } => {
                if roi.len() < 3 || !roi.iter().all(|p| finite(p)) {
                    return Err(
                        "`roi` must be at least three [x, y] points of finite numbers".into(),
                    );
                }
                if roi.len() > MAX_ROI_VERTICES || !roi.iter().all(finite_coords) {
                    return Err(format!(
                        "`roi` must have at most {MAX_ROI_VERTICES} vertices, each coordinate from {} to {}",
                        crate::limits::num(-MAX_COORD),
                        crate::limits::num(MAX_COORD)
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The bounding box `[xmin, ymin, xmax, ymax]` of `boxes` (inverted, min > max, when empty).
pub fn union(boxes: impl IntoIterator<Item = [f64; 4]>) -> [f64; 4] {
    boxes.into_iter().fold(
        [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ],
        |a, b| {
            [
                a[0].min(b[0]),
                a[1].min(b[1]),
                a[2].max(b[2]),
                a[3].max(b[3]),
            ]
        },
    )
}

/// A site's own values of run parameters; each `None` takes the survey's command-line value.
/// The names are `zedi run`'s options with `_` for `-`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct SiteParams {
    pub plane_distance: Option<f64>,
    pub plane_max_angle: Option<f64>,
    pub sor_k: Option<usize>,
    pub sor_std_ratio: Option<f64>,
    pub cluster_distance: Option<f64>,
    pub min_cluster_points: Option<usize>,
    pub roi_margin: Option<f64>,
    pub voxel: Option<f64>,
    pub seed: Option<u64>,
    pub slice: Option<f64>,
    pub cell: Option<f64>,
    pub closing: Option<usize>,
    pub tolerance: Option<f64>,
    /// Absolute height of the monument's base.
    pub base_z: Option<f64>,
    /// Rotation of the monument's faces, degrees.
    pub yaw: Option<f64>,
    /// Units of the mosaics' coordinates, as `--units`: `auto`, `m`, `ft`, `us-ft` or metres
    /// per unit.
    pub units: Option<String>,
}

impl SiteParams {
    /// Checks every value against its range ([`crate::limits`], the same as the command
    /// line's), naming the key: one absurd entry must not take down a whole survey at run time.
    pub fn check(&self) -> std::result::Result<(), String> {
        use crate::limits::{self as l, Range};
        let f = |v: Option<usize>| v.map(|v| v as f64);
        let values: [(Range, Option<f64>); 14] = [
            (l::PLANE_DISTANCE, self.plane_distance),
            (l::PLANE_MAX_ANGLE, self.plane_max_angle),
            (l::SOR_K, f(self.sor_k)),
            (l::SOR_STD_RATIO, self.sor_std_ratio),
            (l::CLUSTER_DISTANCE, self.cluster_distance),
            (l::MIN_CLUSTER_POINTS, f(self.min_cluster_points)),
            (l::ROI_MARGIN, self.roi_margin),
            (l::VOXEL, self.voxel),
            (l::SLICE, self.slice),
            (l::CELL, self.cell),
            (l::CLOSING, f(self.closing)),
            (l::TOLERANCE, self.tolerance),
            (l::BASE_Z, self.base_z),
            (l::YAW, self.yaw),
        ];
        for (range, v) in values {
            if let Some(v) = v {
                range.check(range.key, v)?;
            }
        }
        if let Some(u) = &self.units {
            crate::io::units::UnitsOption::parse(u)
                .map_err(|e| e.replacen("--units", "units", 1))?;
        }
        Ok(())
    }
}

/// One monument of the catalog.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Site {
    /// Unique; names the output folder.
    pub id: String,
    /// For people.
    pub name: String,
    /// Where it is.
    pub area: Area,
    /// The reference profile as written in the catalog.
    pub reference: String,
    /// The reference profile, resolved against the catalog's folder (not part of the content
    /// key: the same catalog named from another folder is the same catalog).
    #[serde(skip)]
    pub reference_path: PathBuf,
    /// Its own run parameters.
    pub params: SiteParams,
}

/// A loaded catalog.
#[derive(Debug, Clone)]
pub struct Catalog {
    /// The file.
    pub path: PathBuf,
    /// The sites, in file order.
    pub sites: Vec<Site>,
}

/// A `[[site]]` table as written (every key optional, so missing ones get a clear message).
/// Unknown keys land in `params`, whose own type rejects them by name.
#[derive(Debug, Deserialize)]
struct RawSite {
    id: Option<String>,
    name: Option<String>,
    center: Option<[f64; 2]>,
    radius_m: Option<f64>,
    roi: Option<Vec<[f64; 2]>>,
    reference: Option<String>,
    #[serde(flatten)]
    params: toml::Table,
}

impl Catalog {
    /// Loads and checks `path`.
    pub fn load(path: &Path) -> Result<Catalog> {
        crate::io::guard::note_input(path);
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        Catalog::parse(&text, path, &dir)
    }

    /// Parses a catalog from `text`; `path` names it in errors, references resolve against `dir`.
    pub fn parse(text: &str, path: &Path, dir: &Path) -> Result<Catalog> {
        let bad = |msg: String| Error::malformed(path, msg);
        let mut table: toml::Table = toml::from_str(text).map_err(|e| {
            bad(format!(
                "not valid TOML: {}",
                e.to_string().lines().next().unwrap_or("")
            ))
        })?;
        let entries = match table.remove("site") {
            Some(toml::Value::Array(a)) => a,
            Some(_) => return Err(bad("`site` must be an array of tables: [[site]]".into())),
            None => return Err(bad("no site: add [[site]] tables".into())),
        };
        if let Some(k) = table.keys().next() {
            return Err(bad(format!(
                "unknown top-level key `{k}` (only [[site]] tables)"
            )));
        }
        let mut sites: Vec<Site> = Vec::with_capacity(entries.len());
        let mut first: HashMap<String, usize> = HashMap::new();
        for (i, entry) in entries.into_iter().enumerate() {
            let n = i + 1;
            // Before the id is known, a site is named by its position.
            let id_hint = entry
                .get("id")
                .and_then(|v| v.as_str())
                .map_or(format!("site {n}"), |id| format!("site '{id}' (entry {n})"));
            let at = |msg: String| bad(format!("{id_hint}: {msg}"));
            let raw: RawSite = entry
                .try_into()
                .map_err(|e: toml::de::Error| at(e.message().to_string()))?;
            let site = check(raw, dir).map_err(&at)?;
            if let Some(prev) = first.insert(site.id.clone(), n) {
                return Err(at(format!("duplicate id, first used by entry {prev}")));
            }
            sites.push(site);
        }
        Ok(Catalog {
            path: path.to_path_buf(),
            sites,
        })
    }
}

/// The longest site id: it names a folder, and a path of a few of them must stay well within the
/// system's limits (255 bytes a name).
pub const MAX_ID_LEN: usize = 100;

/// The names of a survey folder's own files, which no site id may take.
pub const RESERVED_IDS: [&str; 5] = [
    "state.json",
    "summary.json",
    "summary.csv",
    "summary.geojson",
    "index.html",
];

/// Checks a site id wherever one is read (a catalog, a shard's summary.json): it names a folder
/// in the survey's output, so it must be a plain name, not a path, nor one of the folder's own
/// files.
pub fn check_id(id: &str) -> std::result::Result<(), String> {
    let id_ok = !id.is_empty()
        && !id.starts_with('.')
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
    if !id_ok {
        return Err(format!(
            "id '{id}' must be letters, digits, '-', '_' or '.' (not first): it names a folder"
        ));
    }
    if id.len() > MAX_ID_LEN {
        return Err(format!(
            "id '{}…' is {} characters long; at most {MAX_ID_LEN}: it names a folder",
            &id[..20],
            id.len()
        ));
    }
    if RESERVED_IDS.iter().any(|r| r.eq_ignore_ascii_case(id)) {
        return Err(format!(
            "id '{id}' is the name of one of the survey's own files ({}); choose another",
            RESERVED_IDS.join(", ")
        ));
    }
    Ok(())
}

/// Largest coordinate of a site's area (as `--center`'s).
const MAX_COORD: f64 = crate::limits::CENTER.max;
/// Largest radius of a circle site.
const MAX_RADIUS: f64 = 1e5;
/// Most vertices of a polygon site (each point of the mosaics is tested against every edge).
const MAX_ROI_VERTICES: usize = 10_000;

/// Whether both coordinates are within ±[`MAX_COORD`].
fn finite_coords(p: &[f64; 2]) -> bool {
    p.iter().all(|v| v.is_finite() && v.abs() <= MAX_COORD)
}

/// Turns a raw table into a site, or says what is wrong with it.
fn check(raw: RawSite, dir: &Path) -> std::result::Result<Site, String> {
    let id = raw.id.ok_or("missing `id`")?;
    check_id(&id)?;
    let area = match (raw.center, raw.radius_m, raw.roi) {
        (Some(center), Some(radius_m), None) => Area::Circle { center, radius_m },
        (None, None, Some(roi)) => Area::Polygon { roi },
        (None, None, None) => return Err("give `center` and `radius_m`, or `roi`".into()),
        (_, _, Some(_)) => {
            return Err("give either `center` and `radius_m`, or `roi`, not both".into())
        }
        (Some(_), None, _) => return Err("`center` needs `radius_m`".into()),
        (None, Some(_), _) => return Err("`radius_m` needs `center`".into()),
    };
    area.check()?;
    let reference = raw.reference.ok_or("missing `reference`")?;
    let reference_path = dir.join(&reference);
    if !reference_path.is_file() {
        return Err(format!(
            "reference '{reference}' not found (looked for {})",
            reference_path.display()
        ));
    }
    let params: SiteParams = toml::Value::Table(raw.params)
        .try_into()
        .map_err(|e: toml::de::Error| e.message().to_string())?;
    params.check()?;
    Ok(Site {
        name: raw.name.unwrap_or_else(|| id.clone()),
        id,
        area,
        reference,
        reference_path,
        params,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polygon_contains_by_even_odd_rule() {
        // An L shape: the notch at the top right is outside.
        let a = Area::Polygon {
            roi: vec![
                [0.0, 0.0],
                [2.0, 0.0],
                [2.0, 1.0],
                [1.0, 1.0],
                [1.0, 2.0],
                [0.0, 2.0],
            ],
        };
        assert!(a.contains(0.5, 0.5));
        assert!(a.contains(1.5, 0.5));
        assert!(a.contains(0.5, 1.5));
        assert!(!a.contains(1.5, 1.5));
        assert!(!a.contains(-0.1, 0.5));
        assert_eq!(a.bbox(), [0.0, 0.0, 2.0, 2.0]);
    }

    #[test]
    fn circle_contains_its_disc() {
        let a = Area::Circle {
            center: [10.0, 20.0],
            radius_m: 5.0,
        };
        assert!(a.contains(13.0, 24.0));
        assert!(!a.contains(13.1, 24.0));
        assert_eq!(a.bbox(), [5.0, 15.0, 15.0, 25.0]);
    }
}
