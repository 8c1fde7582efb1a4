//! The 3-D Hough baseline of the published study: lines in the cloud (the iterative Hough
//! transform of Dalitz, Schramke & Jeltsch, IPOL 2017), the apex of the spire where the lines
//! along its flanks meet, the intact height it implies, and the damage the rebuilt silhouette
//! shows (the study's eq. 5.2).
//!
//! [`hough`] runs everything on points in memory. It is bounded by design: the caller passes at
//! most a sample of the cloud (`zedi hough` keeps a [`Reservoir`] of `--max-points`), and the
//! accumulator's size is checked against [`HoughParams::memory_bytes`] before it is allocated.
//!
//! Two transforms run. The first, on the whole structure, is the paper's transform with the
//! paper's defaults and gives [`HoughResult::lines`]. Its default tolerance (diagonal/64, about
//! half a metre on a 24 m pagoda) is wider than a spire's radius near its top, so its lines
//! there average across the spire rather than follow a flank. The second transform runs on the
//! apex band (the top [`HoughParams::apex_band`] of the structure's height) with the same rule
//! scaled to the band (its diagonal/64, a few centimetres), and its steep lines leaning towards
//! the axis are the flank lines intersected for the apex (docs/hough.md).

mod accumulator;
mod apex;
mod axis;
mod directions;
mod fit;
mod silhouette;
mod transform;

use std::time::Instant;

use serde::Serialize;

pub use crate::reservoir::Reservoir;
pub use apex::{closest_point_lines, closest_point_two_lines};
pub use directions::{count as direction_count, directions, MAX_GRANULARITY};

use crate::error::{Error, Result};
use axis::Axis;
use transform::{bounds, detect, Settings};

/// Default `--max-points`: the transform costs one vote per point and direction (1.3·10⁹ votes
/// for a million points at granularity 4, about a second per core here), and its working memory
/// is ≈ 41 bytes per point; a uniform million-point sample of a monument still has hundreds of
/// points per square metre of surface, far more than a line at the default tolerance needs.
pub const DEFAULT_MAX_POINTS: usize = 1_000_000;

/// Settings of [`hough`]. `Default` gives the documented defaults (docs/hough.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoughParams {
    /// Subdivisions of the icosahedron of directions: 4 gives the paper's 1281 directions.
    pub granularity: u32,
    /// Anchor spacing and line tolerance, m; 0 means the paper's default, the bounding box's
    /// diagonal / 64.
    pub dx: f64,
    /// Points a line needs (the paper raises anything below 2 to 2).
    pub min_votes: usize,
    /// Most lines to find in the whole structure; 0 means until no line has `min_votes` points.
    pub max_lines: usize,
    /// Height of the ground under the structure; `None` takes the lowest point.
    pub base_z: Option<f64>,
    /// Budget for each transform's accumulator and working copies of the points, bytes.
    pub memory_bytes: u64,
    /// The apex band: the top fraction of the structure's measured height searched for flank
    /// lines.
    pub apex_band: f64,
    /// Steepest tilt from vertical of a flank line, degrees.
    pub max_tilt_deg: f64,
    /// Most lines found in the apex band.
    pub apex_max_lines: usize,
    /// Points an apex-band line needs.
    pub apex_min_votes: usize,
    /// Pixel side of the elevation silhouette, m.
    pub pixel_m: f64,
}

impl Default for HoughParams {
    fn default() -> Self {
        HoughParams {
            granularity: 4,
            dx: 0.0,
            min_votes: 100,
            max_lines: 100,
            base_z: None,
            memory_bytes: 1 << 30,
            apex_band: 0.10,
            max_tilt_deg: 30.0,
            apex_max_lines: 60,
            apex_min_votes: 20,
            pixel_m: 0.05,
        }
    }
}

/// A line found by the transform, in the cloud's coordinates.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Line {
    /// Points within the tolerance of the line that were fitted and then removed.
    pub npoints: usize,
    /// Anchor: the centroid of those points (a point of the line).
    pub a: [f64; 3],
    /// Unit direction, b_z ≥ 0.
    pub b: [f64; 3],
    /// The segment the points cover: their extreme projections onto the line.
    pub ends: [[f64; 3]; 2],
}

/// What [`hough`] found. Field names are the JSON interface of `zedi hough --json`.
#[derive(Debug, Clone, Serialize)]
pub struct HoughResult {
    /// Lines of the whole structure, strongest first.
    pub lines: Vec<Line>,
    /// Points the transform ran on.
    pub points: usize,
    /// Tolerance of the structure's transform, m.
    pub dx_m: f64,
    /// Directions of the transform.
    pub directions: usize,
    /// Bytes of the structure's accumulator.
    pub accumulator_bytes: u64,
    /// Peaks whose points were coincident rather than spread along a line, removed unreported.
    pub blobs: usize,
    /// Points on no line when the transform stopped.
    pub unassigned_points: usize,
    /// The apex: the point nearest the flank lines; `None` when they do not define one.
    pub apex: Option<[f64; 3]>,
    /// RMS distance of the apex from the flank lines, m.
    pub apex_residual_m: Option<f64>,
    /// The flank lines the apex was computed from (from the apex band's transform).
    pub apex_lines: Vec<Line>,
    /// Tolerance the flank lines start from: the first apex band's diagonal / 64, m.
    pub apex_dx_m: f64,
    /// Bottom of the apex band, m (absolute): the band whose lines gave the apex (the first, or
    /// a widened one).
    pub apex_band_z: f64,
    /// The spire's axis's lean from vertical, degrees (circles fitted along the spire).
    pub axis_lean_deg: Option<f64>,
    /// Ground height under the structure (given, or the lowest point).
    pub base_z: f64,
    /// Highest point.
    pub top_z: f64,
    /// Height of what stands: top − base, m.
    pub measured_height_m: f64,
    /// Height of the intact structure: apex − base, m.
    pub intact_height_m: Option<f64>,
    /// What is missing from the top: apex − top (0 when the apex is not above the top), m.
    pub missing_height_m: Option<f64>,
    /// Damage of the elevation silhouette, missing / intact pixels × 100 (eq. 5.2).
    pub damage_percent: Option<f64>,
    /// Pixels of the rebuilt (intact) silhouette.
    pub silhouette_pixels: Option<u64>,
    /// Pixels missing from the measured silhouette.
    pub missing_pixels: Option<u64>,
    /// Why something is absent, or what was unusual.
    pub notes: Vec<String>,
    /// Run time of [`hough`], s.
    pub seconds: f64,
}

/// Runs the baseline on `points` (a cleaned structure, absolute coordinates).
pub fn hough(points: &[[f64; 3]], p: &HoughParams) -> Result<HoughResult> {
    let started = Instant::now();
    p.validate().map_err(Error::Invalid)?;
    if points.is_empty() {
        return Err(Error::Invalid("the cloud holds no point".into()));
    }
    let found = detect(
        points,
        &Settings {
            granularity: p.granularity,
            dx: p.dx,
            min_votes: p.min_votes,
            max_lines: p.max_lines,
            memory_bytes: p.memory_bytes,
        },
    )?;
    let mut notes = Vec::new();
    if found.blobs > 0 {
        notes.push(format!(
            "{} peak(s) held coincident points rather than a line (duplicated points?) and were \
             removed without a line",
            found.blobs
        ));
    }
    let (lo, hi) = bounds(points);
    let base_z = p.base_z.unwrap_or(lo[2]);
    let top_z = hi[2];
    let measured = top_z - base_z;
    let band_z = top_z - p.apex_band * measured.max(0.0);
    let mut r = HoughResult {
        lines: found.lines,
        points: points.len(),
        dx_m: found.dx,
        directions: found.directions,
        accumulator_bytes: found.accumulator_bytes,
        blobs: found.blobs,
        unassigned_points: found.unassigned,
        apex: None,
        apex_residual_m: None,
        apex_lines: Vec::new(),
        apex_dx_m: 0.0,
        apex_band_z: band_z,
        axis_lean_deg: None,
        base_z,
        top_z,
        measured_height_m: measured,
        intact_height_m: None,
        missing_height_m: None,
        damage_percent: None,
        silhouette_pixels: None,
        missing_pixels: None,
        notes,
        seconds: 0.0,
    };
    if measured <= 0.0 {
        r.notes.push(format!(
            "no apex: the base height {base_z} is not below the top {top_z}"
        ));
    } else {
        apex_and_damage(points, p, &mut r)?;
    }
    r.seconds = started.elapsed().as_secs_f64();
    Ok(r)
}

/// Widest apex band [`apex_and_damage`] widens to, as a fraction of the measured height.
const WIDEST_BAND: f64 = 0.4;

/// The flank search in one apex band: its transform's lines, the axis and the candidate flank
/// lines (indices into the lines).
struct Flanks {
    found: transform::Detected,
    axis: Axis,
    chosen: Vec<usize>,
}

/// The transform on the points above `band_z`; `None` when the band holds fewer than two
/// points or only coincident ones (an answer, "no apex", not a failure; the transform's other
/// refusals, the memory budget, are failures).
fn flanks(points: &[[f64; 3]], band_z: f64, top_z: f64, p: &HoughParams) -> Result<Option<Flanks>> {
    let band: Vec<[f64; 3]> = points.iter().copied().filter(|q| q[2] >= band_z).collect();
    let (lo, hi) = bounds(&band);
    if band.len() < 2 || (0..3).all(|k| hi[k] - lo[k] <= 0.0) {
        return Ok(None);
    }
    let settings = Settings {
        granularity: p.granularity,
        dx: 0.0,
        min_votes: p.apex_min_votes,
        max_lines: p.apex_max_lines,
        memory_bytes: p.memory_bytes,
    };
    let found = detect(&band, &settings)?;
    // Circles through eight slabs of the band below its top two tolerances (a fracture surface),
    // each at least two tolerances wide; the vertical through the band's centroid when none fits.
    // Vertical: over a band a tenth of the height the circles' centres are too close together to
    // tell a lean from their bias (a one-sided scan's band leaned 0.7–2.5°).
    let axis = axis::axis(
        &band,
        band_z,
        top_z - 2.0 * found.dx,
        8,
        2.0 * found.dx,
        false,
    )
    .unwrap_or_else(|| {
        let n = band.len() as f64;
        Axis::vertical([0, 1].map(|a| band.iter().map(|q| q[a]).sum::<f64>() / n))
    });
    let local: Vec<Line> = found.lines.iter().map(|l| axis.line_to_local(l)).collect();
    let chosen = apex::candidates(&local, [0.0; 2], p.max_tilt_deg.to_radians(), found.dx);
    Ok(Some(Flanks {
        found,
        axis,
        chosen,
    }))
}

/// The apex band's transform, the flank lines, the apex and the silhouette damage.
///
/// A band with fewer than two flank lines is doubled, up to [`WIDEST_BAND`] of the height: in a
/// sparse cloud the top tenth of a spire holds too few points for a line of `apex_min_votes`
/// (1 M synthetic scene points: ≈ 175 in the band, no apex in 6 of 8 seeds). The flank lines are
/// refitted at the first band's tolerance and the silhouette rebuilt from the first band's foot,
/// whatever band found them.
fn apex_and_damage(points: &[[f64; 3]], p: &HoughParams, r: &mut HoughResult) -> Result<()> {
    let measured = r.measured_height_m;
    let first_band_z = r.top_z - p.apex_band * measured;
    let Some((
        Flanks {
            found,
            axis,
            chosen,
        },
        dx,
    )) = widening_band(points, p, r)?
    else {
        return Ok(());
    };
    r.apex_dx_m = dx;
    let flanks: Vec<Line> = found
        .lines
        .iter()
        .map(|l| apex::meridian(&axis.line_to_local(l), [0.0; 2]))
        .collect();
    let Some(fit) = apex::fit(&flanks, &chosen, found.dx / 2.0) else {
        r.notes.push(format!(
            "no apex: the {} flank lines of the apex band do not meet (they are parallel)",
            chosen.len()
        ));
        return Ok(());
    };
    let generators = Generators {
        points,
        local: points.iter().map(|q| axis.to_local(*q)).collect(),
        axis,
        fit,
        used: flanks.clone(),
        current: chosen.iter().map(|&i| flanks[i].clone()).collect(),
    };
    let (axis, fit, used) = generators.refine(p, dx, r.apex_band_z, r.top_z);
    r.apex_lines = fit
        .used
        .iter()
        .map(|&i| axis.line_to_global(&used[i]))
        .collect();
    r.axis_lean_deg = Some(axis.lean_deg());
    let apex = axis.to_global(fit.point);
    if let Some(note) = implausible(apex, r.apex_band_z, r.top_z, measured) {
        r.notes.push(note);
        return Ok(());
    }
    r.apex = Some(apex);
    r.apex_residual_m = Some(fit.residual_m);
    r.intact_height_m = Some(apex[2] - r.base_z);
    r.missing_height_m = Some((apex[2] - r.top_z).max(0.0));
    let counts = silhouette::damage(
        points,
        axis.at(first_band_z)[0],
        r.base_z,
        first_band_z.max(r.apex_band_z),
        apex,
        p.pixel_m,
    );
    r.damage_percent = Some(counts.percent());
    r.silhouette_pixels = Some(counts.intact_pixels);
    r.missing_pixels = Some(counts.missing_pixels);
    Ok(())
}

/// The flank search in the apex band, widened until it holds two flank lines, and the first
/// band's tolerance; `None` (with a note) when even the widest band holds fewer. Each band
/// tried is noted and `r.apex_band_z` set to the last one that held points.
fn widening_band(
    points: &[[f64; 3]],
    p: &HoughParams,
    r: &mut HoughResult,
) -> Result<Option<(Flanks, f64)>> {
    let measured = r.measured_height_m;
    let mut fraction = p.apex_band;
    let mut first_dx = None;
    let found = loop {
        let band_z = r.top_z - fraction * measured;
        let f = flanks(points, band_z, r.top_z, p)?;
        if let Some(f) = &f {
            first_dx.get_or_insert(f.found.dx);
            r.apex_band_z = band_z;
        }
        let lines = f.as_ref().map_or(0, |f| f.chosen.len());
        match f {
            Some(f) if lines >= 2 => break f,
            _ if fraction >= WIDEST_BAND => {
                r.notes.push(format!(
                    "no apex: the apex band (the top {} of the height) holds {lines} steep flank \
                     line(s) leaning in; two are needed",
                    percent(fraction)
                ));
                return Ok(None);
            }
            _ => {
                let wider = (fraction * 2.0).min(WIDEST_BAND);
                r.notes.push(format!(
                    "the top {} of the height holds {lines} flank line(s): the apex band is \
                     widened to the top {}",
                    percent(fraction),
                    percent(wider)
                ));
                fraction = wider;
            }
        }
    };
    let dx = first_dx.unwrap_or(found.found.dx);
    Ok(Some((found, dx)))
}

/// The flank lines refitted as generators of the spire, in the frame of its axis.
struct Generators<'a> {
    points: &'a [[f64; 3]],
    /// `points` in the frame of `axis`.
    local: Vec<[f64; 3]>,
    axis: Axis,
    fit: apex::ApexFit,
    /// The lines `fit.used` indexes.
    used: Vec<Line>,
    /// The lines the next round refits.
    current: Vec<Line>,
}

impl Generators<'_> {
    /// Refits the flank lines as generators, without the tip where it is measured (an intact
    /// spire), from each new apex: three rounds settle it to well under a millimetre here. After
    /// the first, the axis is fitted again along the stretch of the spire the lines followed.
    /// Returns the axis, the apex fit and the lines it indexes.
    fn refine(
        mut self,
        p: &HoughParams,
        dx: f64,
        band_z: f64,
        top_z: f64,
    ) -> (Axis, apex::ApexFit, Vec<Line>) {
        for round in 0..3 {
            if !self.refit(p, dx, band_z, top_z) {
                break;
            }
            if round == 0 {
                self.walk_axis(dx, top_z);
            }
        }
        (self.axis, self.fit, self.used)
    }

    /// One round: the current lines refitted from the current apex, and the apex fitted to
    /// them; false (nothing changed) when fewer than two refit or they do not meet.
    fn refit(&mut self, p: &HoughParams, dx: f64, band_z: f64, top_z: f64) -> bool {
        let refitted: Vec<Line> = self
            .current
            .iter()
            .filter_map(|l| {
                apex::refit(
                    &self.local,
                    l,
                    self.fit.point,
                    dx,
                    band_z,
                    top_z,
                    p.apex_min_votes / 2,
                )
            })
            .collect();
        let all: Vec<usize> = (0..refitted.len()).collect();
        match apex::fit(&refitted, &all, dx / 2.0) {
            Some(f) if refitted.len() >= 2 => {
                self.fit = f;
                self.used = refitted.clone();
                self.current = refitted;
                true
            }
            _ => false,
        }
    }

    /// Moves everything into the frame of the axis fitted along the lines, when it fits.
    fn walk_axis(&mut self, dx: f64, top_z: f64) {
        let axis = self.axis;
        let Some(better) = walked_axis(&self.local, &self.current, &self.fit, axis, dx, top_z)
        else {
            return;
        };
        let move_line = |l: &Line| better.line_to_local(&axis.line_to_global(l));
        self.current = self.current.iter().map(move_line).collect();
        self.used = self.used.iter().map(move_line).collect();
        self.fit.point = better.to_local(axis.to_global(self.fit.point));
        self.axis = better;
        self.local = self.points.iter().map(|q| better.to_local(*q)).collect();
    }
}

/// Why an apex is not one: below the band its lines came from, or further above the top than
/// the measured height (lines too nearly parallel to the axis).
fn implausible(apex: [f64; 3], band_z: f64, top_z: f64, measured: f64) -> Option<String> {
    if apex[2] < band_z {
        return Some(format!(
            "no apex: the flank lines meet at z = {:.3}, below the apex band ({:.3})",
            apex[2], band_z
        ));
    }
    if apex[2] - top_z > measured {
        return Some(format!(
            "no apex: the flank lines meet at z = {:.3}, more than the measured height ({measured:.3}) \
             above the top: they are too nearly parallel to the axis to define one",
            apex[2]
        ));
    }
    None
}

/// A fraction as a percentage for a note: "10 %", "0.1 %".
fn percent(f: f64) -> String {
    let v = f * 100.0;
    if v >= 1.0 {
        format!("{v:.0} %")
    } else {
        format!("{v:.2} %")
    }
}

/// The axis fitted again, in the current axis frame's points `local`, over the stretch of the
/// spire the flank lines followed: circles through eight slabs from the median of the lines'
/// lowest ends (plus a slab, the foot where the flank meets what is below) to the top less two
/// tolerances, taking only points within four tolerances of the cone the lines describe (their
/// mean distance from the axis at each height). Returned in global coordinates; `None` when it
/// does not fit.
///
/// The circles' axis is then refined by one cone fitted to the same points ([`axis::cone`]).
///
/// Why: the band's circles are small (radius 5–33 cm on the synthetic spire), and a circle
/// through a noisy arc seen from one side is biased by about noise²/radius; lower down the
/// spire is wider and the bias smaller, and one cone through all the slabs is pinned by all of
/// them. A one-sided scan's axis error moves the apex by it times 1/tan of the flank's angle (7
/// on the synthetic spire): a cone seen over ±72° was 3–26 cm off with the circles' axis, 0.9–5.8
/// cm with the cone's.
fn walked_axis(
    local: &[[f64; 3]],
    lines: &[Line],
    fit: &apex::ApexFit,
    axis: Axis,
    dx: f64,
    top_z: f64,
) -> Option<Axis> {
    let mut lows: Vec<f64> = lines
        .iter()
        .map(|l| l.ends[0][2].min(l.ends[1][2]))
        .collect();
    let mid = lows.len() / 2;
    let low = *lows.select_nth_unstable_by(mid, f64::total_cmp).1;
    let z_hi = top_z - 2.0 * dx;
    let z_lo = low + (z_hi - low) / 8.0;
    // Mean horizontal distance from the axis per unit depth below the apex.
    let k = lines
        .iter()
        .map(|l| l.b[0].hypot(l.b[1]) / l.b[2])
        .sum::<f64>()
        / lines.len() as f64;
    let apex_z = fit.point[2];
    let near_cone = |q: &[f64; 3]| {
        let r = q[0].hypot(q[1]);
        (r - k * (apex_z - q[2])).abs() <= 4.0 * dx
    };
    let stretch: Vec<[f64; 3]> = local
        .iter()
        .copied()
        .filter(|q| q[2] >= z_lo && q[2] < z_hi && near_cone(q))
        .collect();
    let found = axis::axis(&stretch, z_lo, z_hi, 8, 2.0 * dx, true)?;
    let found = axis::cone(&stretch, found, k, apex_z).unwrap_or(found);
    // Back to global coordinates: the frame's axis is the old axis plus the found offset.
    let (c0, c1) = (axis.at(found.z0), found.at(found.z0));
    Some(Axis {
        z0: found.z0,
        c: [c0[0] + c1[0], c0[1] + c1[1]],
        lean: [axis.lean[0] + found.lean[0], axis.lean[1] + found.lean[1]],
    })
}

impl HoughParams {
    /// Checks settings that cannot work; the message names the setting.
    pub fn validate(&self) -> std::result::Result<(), String> {
        let rules = [
            (
                self.granularity <= MAX_GRANULARITY,
                format!(
                    "granularity {} is above the maximum {MAX_GRANULARITY} ({} directions)",
                    self.granularity,
                    direction_count(MAX_GRANULARITY)
                ),
            ),
            (
                self.dx.is_finite() && self.dx >= 0.0,
                format!("dx must be 0 (automatic) or positive, not {}", self.dx),
            ),
            (
                self.apex_band > 0.0 && self.apex_band <= 1.0,
                format!("the apex band must be in (0, 1], not {}", self.apex_band),
            ),
            (
                self.pixel_m.is_finite() && self.pixel_m > 0.0,
                format!("the pixel size must be positive, not {}", self.pixel_m),
            ),
            (
                self.max_tilt_deg > 0.0 && self.max_tilt_deg <= 90.0,
                format!(
                    "the maximum tilt must be in (0°, 90°], not {}",
                    self.max_tilt_deg
                ),
            ),
            (
                self.base_z.is_none_or(f64::is_finite),
                "the base height must be finite".to_string(),
            ),
        ];
        match rules.into_iter().find(|(ok, _)| !ok) {
            Some((_, msg)) => Err(msg),
            None => Ok(()),
        }
    }
}
