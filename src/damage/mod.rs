//! Damage: the measured sections compared with the placed reference, slab by slab.
//!
//! In each slab the measured solid share of every cell (see `volume::section`) counts as
//! remaining where the cell lies inside the reference section grown by `tolerance` (noise and
//! placement error); debris and scaffolding outside do not count. The reference volume of the
//! slab is exact (frustum formulas). Below `guard` above the base — where the ground removal cut
//! the outline — a slab keeps the remaining share of the first slabs above it.
//!
//! `damage % = 100 × (V_ref − V_remaining) / V_ref`, per tier and in total, with two published
//! simpler figures beside it: the pixel fill of the elevation silhouette (eq. 5.2 of the study)
//! and the rectangle model (L × W × H of the bounding box).

pub mod place;
mod span;
pub mod uncertainty;
pub mod verdict;

use rayon::prelude::*;
use serde::Serialize;

use crate::profile::{Profile, Shape};
use crate::volume::lattice::Lattice;
use crate::volume::section::Saved;
use crate::volume::{self, Measured};
pub use place::{place, plane_height, Overrides, Placement};
use span::{Placed, RowSpan};

/// Parameters of the comparison.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct DamageParams {
    /// Measured area this far outside the reference section still counts, cloud units.
    pub tolerance_m: f64,
    /// Height above the base below which slabs are extrapolated, cloud units.
    pub guard_m: f64,
}

/// One slab of the comparison (a row of slices.csv).
#[derive(Debug, Clone, Serialize)]
pub struct SlabRow {
    /// Bottom of the slab above the base.
    pub from_m: f64,
    /// Top of the slab above the base.
    pub to_m: f64,
    /// Reference section area at the slab's middle.
    pub reference_area_m2: f64,
    /// Measured section area (all of it).
    pub measured_area_m2: f64,
    /// Measured area inside the (grown) reference section.
    pub inside_area_m2: f64,
    /// Exact reference volume of the slab.
    pub reference_volume_m3: f64,
    /// Remaining volume credited to the slab.
    pub remaining_volume_m3: f64,
    /// Whether the slab was extrapolated (below the guard).
    pub extrapolated: bool,
    /// Whether the slab's outline stayed open (`Sections::is_open`): its missing share may be
    /// a hole in the scan wider than the bridge rather than missing material.
    pub open: bool,
}

/// Volumes of one tier.
#[derive(Debug, Clone, Serialize)]
pub struct TierRow {
    /// 1-based, from the bottom.
    pub tier: usize,
    /// Shape.
    pub shape: Shape,
    /// Bottom height above the base.
    pub from_m: f64,
    /// Top height.
    pub to_m: f64,
    /// Reference volume.
    pub reference_volume_m3: f64,
    /// Remaining volume.
    pub remaining_volume_m3: f64,
    /// 100 × missing / reference.
    pub damage_percent: f64,
}

/// Missing volume seen from above and from the side, on coarse grids (for the report's views).
#[derive(Debug, Clone, Serialize)]
pub struct Views {
    /// Cell side of the top view, cloud units; rows along y from `origin`.
    pub top_cell_m: f64,
    /// Lower corner of the top view (absolute x, y).
    pub top_origin: [f64; 2],
    /// Columns of the top view.
    pub top_nx: usize,
    /// Missing height per top-view cell (row-major, rows along y).
    pub top_missing_m: Vec<f32>,
    /// Reference height per top-view cell (0 outside the footprint).
    pub top_reference_m: Vec<f32>,
    /// Elevation view: columns along the yaw direction u from `elev_u0`, rows = slabs.
    pub elev_cell_m: f64,
    /// u of the first column, relative to the centre.
    pub elev_u0: f64,
    /// Columns of the elevation view.
    pub elev_nx: usize,
    /// Missing share (0..1) per elevation pixel, slab rows from the bottom.
    pub elev_missing: Vec<f32>,
    /// Whether the pixel is inside the reference silhouette.
    pub elev_reference: Vec<bool>,
}

/// The pixel-fill figure (eq. 5.2): silhouette pixels of the elevation drawing with no point.
#[derive(Debug, Clone, Serialize)]
pub struct PixelFill {
    /// Pixels inside the reference silhouette (above the guard).
    pub silhouette_pixels: u64,
    /// Of those, pixels no point projects into.
    pub missing_pixels: u64,
    /// 100 × missing / silhouette.
    pub damage_percent: f64,
}

/// The rectangle model: L × W × H of the bounding box in the monument's frame.
#[derive(Debug, Clone, Serialize)]
pub struct Rectangle {
    /// Length along the yaw direction.
    pub length_m: f64,
    /// Width across it.
    pub width_m: f64,
    /// Height above the base.
    pub height_m: f64,
    /// L × W × H.
    pub volume_m3: f64,
    /// The reference's own box: widest width² × height.
    pub reference_volume_m3: f64,
    /// 100 × (1 − volume / reference box).
    pub damage_percent: f64,
}

/// The comparison.
#[derive(Debug, Clone, Serialize)]
pub struct Damage {
    /// Where the reference stands.
    pub placement: Placement,
    /// Parameters.
    pub params: DamageParams,
    /// Exact reference volume.
    pub reference_volume_m3: f64,
    /// Remaining volume.
    pub remaining_volume_m3: f64,
    /// Reference − remaining.
    pub damaged_volume_m3: f64,
    /// 100 × damaged / reference.
    pub damage_percent: f64,
    /// Height of the highest measured section above the base.
    pub height_m: f64,
    /// Per tier.
    pub tiers: Vec<TierRow>,
    /// Per slab.
    pub slabs: Vec<SlabRow>,
    /// Volume taken as present where the scan saw no surface and the reference's outline closed
    /// a section (`close_along`): a break without a scanned fracture would hide here.
    pub along_m3: f64,
    /// Eq. 5.2.
    pub pixel_fill: PixelFill,
    /// L × W × H.
    pub rectangle: Rectangle,
    /// Where the missing volume is.
    #[serde(skip)]
    pub views: Views,
}

impl Damage {
    /// The damage, percentage points, found in slabs whose outline stayed open (measured
    /// slabs only: the guard's are extrapolated). An open slab counts only its band, so a hole
    /// wider than the bridge reads as missing material: this much of the figure may be holes.
    pub fn open_pp(&self) -> f64 {
        let missing: f64 = self
            .slabs
            .iter()
            .filter(|s| s.open && !s.extrapolated)
            .map(|s| (s.reference_volume_m3 - s.remaining_volume_m3).max(0.0))
            .sum();
        100.0 * missing / self.reference_volume_m3.max(f64::MIN_POSITIVE)
    }
}

/// Closes the sections of `m` along the reference placed at `pl` (`volume::along`): unseen
/// surface is taken where the reference puts it; scanned surface more than a cell and the
/// placement's width residual inside the reference's outline is a fracture face, and keeps its
/// notch open. Slabs under `from_m` above the base (extrapolated by the guard) are left alone.
/// Returns the volume this added, and the closed slabs' labels as they were.
pub fn close_along(
    m: &mut Measured,
    profile: &Profile,
    pl: &Placement,
    from_m: f64,
) -> (f64, Saved) {
    // `--bridge 0` turns the bridging off, this step with it (the published method); without
    // a width residual the placement was not fitted to the outline, and nothing is known of it.
    let residual = pl.width_residual_m;
    if m.bridge.0 <= 0.0 || !residual.is_finite() {
        return (0.0, Saved::default());
    }
    let l = m.voxels.lattice;
    let near = 1
        + (residual.max(0.0) / l.cell)
            .ceil()
            .min(l.nx.max(l.ny) as f64) as usize;
    let sections: Vec<Option<[(Shape, f64); 2]>> = (0..l.nz)
        .map(|k| {
            let a = l.bottom(k) - pl.base_z;
            if a + l.slice <= from_m {
                return None;
            }
            let (a, b) = (a.max(0.0), (a + l.slice).min(profile.height()));
            let wide = widest(profile, a, b)?;
            Some([wide, narrowest(profile, a, b).unwrap_or(wide)])
        })
        .collect();
    let masks = SectionMasks::of(&l, pl, &sections);
    let reference = |k: usize| masks.at(k);
    let cover = |k: usize, c: usize| reference_share(&l, pl, profile, (k, c));
    let (added, saved) =
        volume::along::close_along(&mut m.sections, &m.voxels, near, &reference, &cover);
    (added.iter().sum::<f64>() * l.cell * l.cell * l.slice, saved)
}

/// Points per side of a cell, and per slab's height, at which [`reference_share`] tests the
/// reference: a share to 1/16 in plan, and a roof's height to 1/16 of the slab.
const SHARE_SAMPLES: [usize; 2] = [4, 16];

/// The share of voxel `c` of slab `k` of `l` that the reference placed at `pl` fills: the
/// share of a grid of points through it that its sections hold.
fn reference_share(l: &Lattice, pl: &Placement, profile: &Profile, (k, c): (usize, usize)) -> f32 {
    let to_frame = frame_of(pl);
    let [cx, cy] = l.centre(c);
    let [across, up] = SHARE_SAMPLES;
    let at = |s: usize, n: usize| (s as f64 + 0.5) / n as f64;
    let mut held = 0usize;
    for sz in 0..up {
        let z = l.bottom(k) + at(sz, up) * l.slice - pl.base_z;
        let Some((shape, width)) = profile.section_at(z) else {
            continue;
        };
        for sy in 0..across {
            for sx in 0..across {
                let x = cx + (at(sx, across) - 0.5) * l.cell;
                let (u, v) = to_frame(x, cy + (at(sy, across) - 0.5) * l.cell);
                held += usize::from(shape.contains(width, u, v));
            }
        }
    }
    held as f32 / (across * across * up) as f32
}

/// The lattice columns and rows (first and last, inclusive) of the bounding box of a section
/// `width` wide placed at `pl`, a cell beyond its reach in every direction.
fn footprint_box(l: &Lattice, pl: &Placement, width: f64) -> ((usize, usize), (usize, usize)) {
    let r = width * std::f64::consts::FRAC_1_SQRT_2 + l.cell;
    let index =
        |x: f64, n: usize, o: f64| (((x - o) / l.cell).floor().max(0.0) as usize).min(n - 1);
    let span = |c: f64, n: usize, o: f64| (index(c - r, n, o), index(c + r, n, o));
    (
        span(pl.center[0], l.nx, l.origin[0]),
        span(pl.center[1], l.ny, l.origin[1]),
    )
}

/// The cells of a slab of `l` whose centres lie inside `section` placed at `pl`, as a bit mask
/// of the plane.
fn section_mask(l: &Lattice, pl: &Placement, (shape, width): (Shape, f64)) -> Vec<u64> {
    let to_frame = frame_of(pl);
    let ((i0, i1), (j0, j1)) = footprint_box(l, pl, width);
    let mut mask = vec![0u64; l.plane().div_ceil(64)];
    for j in j0..=j1 {
        let y = l.origin[1] + (j as f64 + 0.5) * l.cell;
        for i in i0..=i1 {
            let x = l.origin[0] + (i as f64 + 0.5) * l.cell;
            let (u, v) = to_frame(x, y);
            if shape.contains(width, u, v) {
                let c = j * l.nx + i;
                mask[c / 64] |= 1 << (c % 64);
            }
        }
    }
    mask
}

/// The masks (`section_mask`) of the slabs' widest and narrowest sections, each pair drawn
/// once: a prism tier gives all its slabs the same pair, and drawing one is a test per cell
/// of the footprint (an eighth of the damage stage, drawn per slab).
struct SectionMasks {
    /// Per slab, which pair is its own.
    index: Vec<Option<usize>>,
    masks: Vec<[Vec<u64>; 2]>,
}

impl SectionMasks {
    /// The masks of each slab's `sections` placed at `pl`.
    fn of(l: &Lattice, pl: &Placement, sections: &[Option<[(Shape, f64); 2]>]) -> SectionMasks {
        let mut distinct: Vec<[(Shape, f64); 2]> = Vec::new();
        let index = sections
            .iter()
            .map(|s| {
                let s = (*s)?;
                Some(distinct.iter().position(|d| *d == s).unwrap_or_else(|| {
                    distinct.push(s);
                    distinct.len() - 1
                }))
            })
            .collect();
        let masks = distinct
            .into_par_iter()
            .map(|s| s.map(|s| section_mask(l, pl, s)))
            .collect();
        SectionMasks { index, masks }
    }

    /// Slab `k`'s masks, if it has a reference.
    fn at(&self, k: usize) -> Option<&[Vec<u64>; 2]> {
        self.index[k].map(|i| &self.masks[i])
    }
}

/// The sections of `profile`'s tiers between heights `a` and `b`: each tier's shape with its
/// narrower and its wider width over that span.
fn sections_between(
    profile: &Profile,
    a: f64,
    b: f64,
) -> impl Iterator<Item = (Shape, f64, f64)> + '_ {
    profile
        .tiers
        .iter()
        .filter(move |t| t.to_m > a && t.from_m < b)
        .map(move |t| {
            let (lo, hi) = (t.width_at(a.max(t.from_m)), t.width_at(b.min(t.to_m)));
            (t.shape, lo.min(hi), lo.max(hi))
        })
}

/// The narrowest section of `profile` between heights `a` and `b`, if the monument exists
/// there (across a tier's step: the upper tier's).
fn narrowest(profile: &Profile, a: f64, b: f64) -> Option<(Shape, f64)> {
    sections_between(profile, a, b)
        .map(|(shape, lo, _)| (shape, lo))
        .min_by(|x, y| (x.0.area(x.1)).total_cmp(&y.0.area(y.1)))
}

/// The widest section of `profile` between heights `a` and `b` (the slab's reference
/// silhouette), if the monument exists there.
fn widest(profile: &Profile, a: f64, b: f64) -> Option<(Shape, f64)> {
    sections_between(profile, a, b)
        .map(|(shape, _, hi)| (shape, hi))
        .max_by(|x, y| (x.0.area(x.1)).total_cmp(&y.0.area(y.1)))
}

/// Reference sections narrower than this many cells are not resolved by the lattice: their
/// cells are band, each straddling the surface, with at most a cell or two of interior, so
/// the measured area only says that the monument is there, and over-counts (a 0.5 m spire on
/// 0.6 m cells read 2.8 times its volume, 0.65 points of an intact stupa's figure). Measured
/// on the 96-scene sweep: 3 and 4 cells catch the same failures, 4 brings the intact
/// 0.2 M-point scenes of three families within 0.25 points (docs/accuracy.md).
const UNRESOLVED_CELLS: f64 = 4.0;

/// Whether the reference between heights `a` and `b` is narrower than the lattice resolves:
/// its slab is credited at most its reference volume.
fn unresolved(profile: &Profile, a: f64, b: f64, cell: f64) -> bool {
    widest(profile, a, b).is_none_or(|(_, w)| w < UNRESOLVED_CELLS * cell)
}

/// Reference volume of `profile` between heights `a` and `b`, per tier.
fn volume_by_tier(profile: &Profile, a: f64, b: f64) -> Vec<f64> {
    profile
        .tiers
        .iter()
        .map(|t| t.volume_between(a, b))
        .collect()
}

/// Where the reference stands and how far outside it measured area still counts: what the
/// per-slab sums depend on (the guard only changes how they are added up).
#[derive(Debug, Clone, Copy)]
struct Frame {
    placement: Placement,
    tolerance_m: f64,
}

impl PartialEq for Frame {
    fn eq(&self, o: &Frame) -> bool {
        let (a, b) = (&self.placement, &o.placement);
        a.center == b.center
            && a.yaw_deg == b.yaw_deg
            && a.base_z == b.base_z
            && self.tolerance_m == o.tolerance_m
    }
}

/// One slab's sums for one frame.
#[derive(Debug, Clone, Copy, Default)]
struct SlabSum {
    /// Measured section area (all of it).
    measured: f64,
    /// Measured area inside the grown reference section.
    inside: f64,
}

/// What one slab adds to the views and the pixel fill (the first frame only).
struct SlabViews {
    /// Per cell inside the reference section: its top-view cell and its missing height
    /// there (scaled by area).
    top: Vec<(u32, f32)>,
    /// The slab's row of the elevation drawing: each column's missing share.
    elev: Vec<f32>,
    silhouette: Vec<bool>,
    present: Vec<bool>,
}

/// The views' geometry for a frame.
#[derive(Debug, Clone, Copy)]
struct ViewGeometry {
    elev_cell: f64,
    elev_nx: usize,
    elev_u0: f64,
    /// The top view: about 200 cells across the reach, none finer than the lattice's.
    top_cell: f64,
    top_nx: usize,
    top_origin: [f64; 2],
    /// Top-view cells per lattice cell, by area.
    area_scale: f32,
}

impl ViewGeometry {
    fn of(m: &Measured, profile: &Profile, f: &Frame) -> ViewGeometry {
        let l = m.voxels.lattice;
        let reach = profile.max_width() * std::f64::consts::FRAC_1_SQRT_2 + f.tolerance_m + l.cell;
        let top_cell = (2.0 * reach / 200.0).max(l.cell);
        let c = f.placement.center;
        ViewGeometry {
            elev_cell: l.cell,
            elev_nx: (2.0 * reach / l.cell).ceil() as usize + 1,
            elev_u0: -reach,
            top_cell,
            top_nx: (2.0 * reach / top_cell).ceil() as usize,
            top_origin: [c[0] - reach, c[1] - reach],
            area_scale: (l.cell * l.cell / (top_cell * top_cell)) as f32,
        }
    }

    /// The top-view cell of the lattice cell centred at (x, y), if inside the view.
    fn top_of(&self, [x, y]: [f64; 2]) -> Option<usize> {
        let ti = cell_index((x - self.top_origin[0]) / self.top_cell, self.top_nx)?;
        let tj = cell_index((y - self.top_origin[1]) / self.top_cell, self.top_nx)?;
        Some(tj * self.top_nx + ti)
    }

    /// The elevation drawing's column at u, if inside it.
    fn column(&self, u: f64) -> Option<usize> {
        cell_index((u - self.elev_u0) / self.elev_cell, self.elev_nx)
    }
}

/// (u, v) in the frame of placement `pl`: u along its yaw.
fn frame_of(pl: &Placement) -> impl Fn(f64, f64) -> (f64, f64) + Copy {
    let (sin, cos) = pl.yaw_deg.to_radians().sin_cos();
    let c = pl.center;
    move |x: f64, y: f64| {
        let (dx, dy) = (x - c[0], y - c[1]);
        (cos * dx + sin * dy, -sin * dx + cos * dy)
    }
}

/// Slabs whose cells' shares are worked on at once: the views' cell lists are bounded by them.
const SLAB_BATCH: usize = 64;

/// Per slab and per frame, the measured and the inside areas, the cells' solid shares computed
/// once per slab for all frames; `views`, when given, receives the first frame's view sums of
/// every slab, in slab order.
fn slab_sums(
    m: &Measured,
    profile: &Profile,
    frames: &[Frame],
    mut views: Option<&mut dyn FnMut(usize, SlabViews)>,
) -> Vec<Vec<SlabSum>> {
    let l = m.voxels.lattice;
    let cell2 = l.cell * l.cell;
    let geometry = frames.first().map(|f| ViewGeometry::of(m, profile, f));
    // With views, the first frame is summed by the pass that fills them.
    let viewed = usize::from(views.is_some() && !frames.is_empty());
    let mut out = vec![vec![SlabSum::default(); l.nz]; frames.len()];
    for first in (0..l.nz).step_by(SLAB_BATCH) {
        let last = (first + SLAB_BATCH).min(l.nz);
        let batch: Vec<(f64, Vec<f64>, Option<SlabViews>)> = (first..last)
            .into_par_iter()
            .map_init(Vec::new, |w, k| {
                let area = m.sections.weights(&m.voxels, k, w) * cell2;
                let mut inside = Vec::with_capacity(frames.len());
                let mut sv = None;
                if viewed == 1 {
                    let g = geometry.expect("invariant: there is a first frame");
                    let (s, v) = first_frame_views(m, profile, &frames[0], &g, k, w);
                    inside.push(s);
                    sv = Some(v);
                }
                inside.extend(inside_areas(&l, profile, &frames[viewed..], k, w));
                (area, inside, sv)
            })
            .collect();
        for (k, (measured, inside, sv)) in (first..last).zip(batch) {
            for (f, inside) in inside.into_iter().enumerate() {
                out[f][k] = SlabSum { measured, inside };
            }
            if let (Some(cb), Some(sv)) = (views.as_mut(), sv) {
                cb(k, sv);
            }
        }
    }
    out
}

/// Slab k's measured area (solid shares `w`) inside `frame`'s grown reference section, with
/// what the slab adds to the views.
fn first_frame_views(
    m: &Measured,
    profile: &Profile,
    frame: &Frame,
    g: &ViewGeometry,
    k: usize,
    w: &[f32],
) -> (f64, SlabViews) {
    let l = m.voxels.lattice;
    let cell2 = l.cell * l.cell;
    let pl = &frame.placement;
    let to_frame = frame_of(pl);
    let a = l.bottom(k) - pl.base_z;
    let b = a + l.slice;
    let mut inside = 0.0;
    let mut v = SlabViews {
        top: Vec::new(),
        elev: vec![0.0; g.elev_nx],
        silhouette: vec![false; g.elev_nx],
        present: vec![false; g.elev_nx],
    };
    let Some((shape, width)) = widest(profile, a.max(0.0), b.min(profile.height())) else {
        return (inside, v);
    };
    let grown = width + 2.0 * frame.tolerance_m;
    let half = width / 2.0;
    for (col, sil) in v.silhouette.iter_mut().enumerate() {
        let u = g.elev_u0 + (col as f64 + 0.5) * g.elev_cell;
        *sil = u.abs() <= half;
    }
    // Per column of the elevation drawing: the reference's cells, and their missing shares.
    let mut col_ref = vec![0f32; g.elev_nx];
    let mut col_miss = vec![0f32; g.elev_nx];
    // Only cells near the footprint: its bounding box in absolute coordinates, and in each of
    // its rows the cells that may lie inside the grown section.
    let ((i0, i1), (j0, j1)) = footprint_box(&l, pl, grown);
    let (grown_at, own_at) = (
        Placed::new(&l, pl, shape, grown),
        Placed::new(&l, pl, shape, width),
    );
    for j in j0..=j1 {
        // As `l.centre(c)` gives it, without a division per cell.
        let y = l.origin[1] + (j as f64 + 0.5) * l.cell;
        let (in_grown, in_own) = (grown_at.row(j, (i0, i1)), own_at.row(j, (i0, i1)));
        for i in in_grown.maybe.clone() {
            let c = j * l.nx + i;
            let x = l.origin[0] + (i as f64 + 0.5) * l.cell;
            let (u, vv) = to_frame(x, y);
            if !in_grown.holds(i, || shape.contains(grown, u, vv)) {
                continue;
            }
            // A cell without material adds nothing to the sums; the views count it as
            // missing.
            let share = w[c];
            inside += f64::from(share) * cell2;
            if !in_own.holds(i, || shape.contains(width, u, vv)) {
                continue;
            }
            let gone = 1.0 - share.min(1.0);
            if let Some(t) = g.top_of([x, y]) {
                v.top.push((t as u32, gone * l.slice as f32 * g.area_scale));
            }
            if let Some(col) = g.column(u) {
                col_ref[col] += 1.0;
                col_miss[col] += gone;
            }
        }
    }
    for (col, e) in v.elev.iter_mut().enumerate() {
        if col_ref[col] > 0.0 {
            *e = col_miss[col] / col_ref[col];
        }
    }
    for vox in m.voxels.slab(k) {
        let [x, y] = l.centre(l.split(vox.key).1);
        let (u, _) = to_frame(x, y);
        if let Some(col) = g.column(u) {
            v.present[col] = true;
        }
    }
    (inside, v)
}

/// Slab k's measured area (solid shares `w`) inside each frame's grown reference section, in
/// one pass over the cells for all frames (the uncertainty's variants): each frame adds its own
/// cells in the order a loop of its own would (rows, then columns, within its footprint box),
/// so every sum is the same to the bit, and the frames' sums are independent chains of
/// additions that the core overlaps instead of one frame's chain after another's. Which cells
/// of a row lie inside a frame's section comes from the row's span (`span`), the cells near
/// its outline tested one by one.
fn inside_areas(l: &Lattice, profile: &Profile, frames: &[Frame], k: usize, w: &[f32]) -> Vec<f64> {
    let cell2 = l.cell * l.cell;
    let height = profile.height();
    // Per frame with a reference at this slab: its transform, section and footprint box.
    let tests: Vec<_> = frames
        .iter()
        .enumerate()
        .filter_map(|(f, frame)| {
            let pl = &frame.placement;
            let a = l.bottom(k) - pl.base_z;
            let (shape, width) = widest(profile, a.max(0.0), (a + l.slice).min(height))?;
            let grown = width + 2.0 * frame.tolerance_m;
            let (ib, jb) = footprint_box(l, pl, grown);
            let placed = Placed::new(l, pl, shape, grown);
            Some((f, frame_of(pl), shape, grown, ib, jb, placed))
        })
        .collect();
    let mut inside = vec![0.0; frames.len()];
    let (Some(j0), Some(j1)) = (
        tests.iter().map(|t| t.5 .0).min(),
        tests.iter().map(|t| t.5 .1).max(),
    ) else {
        return inside;
    };
    let none = RowSpan {
        sure: 0..0,
        maybe: 0..0,
    };
    let mut spans = vec![none.clone(); tests.len()];
    for j in j0..=j1 {
        let y = l.origin[1] + (j as f64 + 0.5) * l.cell;
        // Each frame's cells of the row (none outside its box's rows).
        for (span, t) in spans.iter_mut().zip(&tests) {
            let (ja, jb) = t.5;
            *span = if (ja..=jb).contains(&j) {
                t.6.row(j, t.4)
            } else {
                none.clone()
            };
        }
        let (Some(i0), Some(i1)) = (
            spans
                .iter()
                .filter(|s| !s.maybe.is_empty())
                .map(|s| s.maybe.start)
                .min(),
            spans.iter().map(|s| s.maybe.end).max(),
        ) else {
            continue;
        };
        for i in i0..i1 {
            let share = w[j * l.nx + i];
            // A cell without material adds nothing.
            if share == 0.0 {
                continue;
            }
            let x = l.origin[0] + (i as f64 + 0.5) * l.cell;
            for ((f, to_frame, shape, grown, ..), span) in tests.iter().zip(&spans) {
                let exact = || {
                    let (u, v) = to_frame(x, y);
                    shape.contains(*grown, u, v)
                };
                if span.holds(i, exact) {
                    inside[*f] += f64::from(share) * cell2;
                }
            }
        }
    }
    inside
}

/// `floor(v)` as a cell index along an axis of `n` cells, if inside: for v ≥ 0 the conversion
/// is the floor (the baseline x86-64 target calls libm's `floor`, a tenth of the views' time).
fn cell_index(v: f64, n: usize) -> Option<usize> {
    (v >= 0.0 && (v as usize) < n).then_some(v as usize)
}

/// The volumes of a comparison: the slab rows and the tiers' sums.
struct Tally {
    slabs: Vec<SlabRow>,
    tier_ref: Vec<f64>,
    tier_rem: Vec<f64>,
}

impl Tally {
    fn reference(&self) -> f64 {
        self.tier_ref.iter().sum()
    }

    fn remaining(&self) -> f64 {
        self.tier_rem.iter().sum()
    }
}

/// Adds up the slabs' sums; the guard's slabs take the remaining share of the three lowest
/// slabs above it that lie within one tier, at most 1.
fn tally(m: &Measured, profile: &Profile, base_z: f64, guard_m: f64, sums: &[SlabSum]) -> Tally {
    let l = m.voxels.lattice;
    let height = profile.height();
    let mut slabs: Vec<SlabRow> = Vec::new();
    let mut tier_ref = vec![0.0; profile.tiers.len()];
    let mut tier_rem = vec![0.0; profile.tiers.len()];
    let rows: Vec<(usize, f64, f64, f64)> = (0..l.nz)
        .filter_map(|k| {
            let a = l.bottom(k) - base_z;
            let b = a + l.slice;
            let vref: f64 = volume_by_tier(profile, a, b).iter().sum();
            (vref > 0.0).then_some((k, a, b, vref))
        })
        .collect();
    // The three lowest slabs above the guard within one tier each: a slab across a tier's step
    // holds a roof, integrated less closely than a wall (1.5 % short on a terrace's step).
    let above = || rows.iter().filter(|(_, a, _, _)| *a >= guard_m);
    let within_tier = |(_, a, b, _): &&(usize, f64, f64, f64)| {
        volume_by_tier(profile, *a, *b)
            .iter()
            .filter(|v| **v > 0.0)
            .count()
            == 1
    };
    let mut lowest: Vec<_> = above().filter(within_tier).take(3).collect();
    if lowest.len() < 3 {
        lowest = above().take(3).collect();
    }
    let trusted: Vec<f64> = lowest
        .iter()
        .map(|(k, _, _, vref)| sums[*k].inside * l.slice / vref)
        .collect();
    let low_share = if trusted.is_empty() {
        1.0
    } else {
        // At most whole: the guard's slabs were not seen, and a share over 1 (a sparse
        // lattice's over-count) would multiply that bias by the guard's height.
        (trusted.iter().sum::<f64>() / trusted.len() as f64).min(1.0)
    };
    for (k, a, b, vref) in &rows {
        let s = &sums[*k];
        let extrapolated = *a < guard_m;
        let remaining = if extrapolated {
            vref * low_share
        } else if unresolved(profile, *a, *b, l.cell) {
            (s.inside * l.slice).min(*vref)
        } else {
            s.inside * l.slice
        };
        let by_tier = volume_by_tier(profile, *a, *b);
        for (t, v) in by_tier.iter().enumerate() {
            tier_ref[t] += v;
            tier_rem[t] += remaining * v / vref;
        }
        let mid = ((a + b) / 2.0).clamp(0.0, height);
        slabs.push(SlabRow {
            from_m: *a,
            to_m: *b,
            reference_area_m2: profile.section_at(mid).map_or(0.0, |(sh, w)| sh.area(w)),
            measured_area_m2: s.measured,
            inside_area_m2: s.inside,
            reference_volume_m3: *vref,
            remaining_volume_m3: remaining,
            extrapolated,
            open: m.sections.is_open(*k),
        });
    }
    Tally {
        slabs,
        tier_ref,
        tier_rem,
    }
}

/// The frames of `variants` (the per-slab sums depend on no more), each once and after
/// `frames`, and which frame each variant is.
fn add_frames(frames: &mut Vec<Frame>, variants: &[(Placement, DamageParams)]) -> Vec<usize> {
    variants
        .iter()
        .map(|(pl, p)| {
            let f = Frame {
                placement: *pl,
                tolerance_m: p.tolerance_m,
            };
            frames.iter().position(|g| *g == f).unwrap_or_else(|| {
                frames.push(f);
                frames.len() - 1
            })
        })
        .collect()
}

/// The damage figure of each of `variants` (frame `which`) from the slabs' sums per frame.
fn figures_of(
    m: &Measured,
    profile: &Profile,
    variants: &[(Placement, DamageParams)],
    which: &[usize],
    sums: &[Vec<SlabSum>],
) -> Vec<f64> {
    variants
        .iter()
        .zip(which)
        .map(|((pl, p), f)| {
            let t = tally(m, profile, pl.base_z, p.guard_m, &sums[*f]);
            percent(t.reference(), t.remaining())
        })
        .collect()
}

/// The damage figures of `m` against `profile` for each (placement, parameters): the cells'
/// shares are computed once per slab for all of them, the sums once per placement and
/// tolerance, and only the adding up per guard.
pub fn figures(
    m: &Measured,
    profile: &Profile,
    variants: &[(Placement, DamageParams)],
) -> Vec<f64> {
    let mut frames = Vec::new();
    let which = add_frames(&mut frames, variants);
    let sums = slab_sums(m, profile, &frames, None);
    figures_of(m, profile, variants, &which, &sums)
}

/// What a comparison's pass over the slabs gives besides the damage.
pub struct Pass {
    /// The damage figure of each variation asked for (`figures` of them).
    pub figures: Vec<f64>,
    /// Every slab's measured section area (`Sections::areas`).
    pub areas: Vec<f64>,
}

/// Compares `m` with `profile` placed at `pl`: the figure and the tiers from the slabs' sums,
/// the published figures, and the report's views filled as the sums come. The same pass gives
/// the figures of `variants` (the uncertainty's): the cells' shares, the costly part, are
/// computed once for all.
pub fn compare(
    m: &Measured,
    profile: &Profile,
    pl: &Placement,
    p: &DamageParams,
    variants: &[(Placement, DamageParams)],
) -> (Damage, Pass) {
    let frame = Frame {
        placement: *pl,
        tolerance_m: p.tolerance_m,
    };
    let mut frames = vec![frame];
    let which = add_frames(&mut frames, variants);
    let mut fill = ViewFill::new(m, &ViewGeometry::of(m, profile, &frame), pl, p.guard_m);
    let mut add_views = |k: usize, s: SlabViews| fill.add(k, s);
    let sums = slab_sums(m, profile, &frames, Some(&mut add_views));
    let pass = Pass {
        figures: figures_of(m, profile, variants, &which, &sums),
        areas: sums[0].iter().map(|s| s.measured).collect(),
    };
    (damage_of(m, profile, (pl, p), &sums[0], fill), pass)
}

/// The comparison at `pl` with `p`, from the slabs' sums and the views filled.
fn damage_of(
    m: &Measured,
    profile: &Profile,
    (pl, p): (&Placement, &DamageParams),
    sums: &[SlabSum],
    fill: ViewFill,
) -> Damage {
    let (views, pixel_fill) = fill.finish();
    let Tally {
        slabs,
        tier_ref,
        tier_rem,
    } = tally(m, profile, pl.base_z, p.guard_m, sums);
    let reference: f64 = tier_ref.iter().sum();
    let remaining: f64 = tier_rem.iter().sum();
    let top = slabs
        .iter()
        .filter(|r| r.measured_area_m2 > 0.0)
        .map(|r| r.to_m)
        .fold(0.0, f64::max);
    Damage {
        placement: *pl,
        params: *p,
        reference_volume_m3: reference,
        remaining_volume_m3: remaining,
        damaged_volume_m3: reference - remaining,
        damage_percent: percent(reference, remaining),
        height_m: top,
        tiers: tier_rows(profile, &tier_ref, &tier_rem),
        slabs,
        along_m3: 0.0,
        pixel_fill,
        rectangle: rectangle(m, pl, &frame_of(pl), profile),
        views,
    }
}

/// One row per tier of `profile`, from its reference and remaining volumes.
fn tier_rows(profile: &Profile, reference: &[f64], remaining: &[f64]) -> Vec<TierRow> {
    profile
        .tiers
        .iter()
        .enumerate()
        .map(|(i, t)| TierRow {
            tier: i + 1,
            shape: t.shape,
            from_m: t.from_m,
            to_m: t.to_m,
            reference_volume_m3: reference[i],
            remaining_volume_m3: remaining[i],
            damage_percent: percent(reference[i], remaining[i]),
        })
        .collect()
}

/// The report's views and the pixel-fill count, filled slab by slab: the elevation drawing
/// (columns along the placement's yaw, a row per slab) and the top view (about 200 cells
/// across the reference's reach), each cell's missing share of the reference. What a slab
/// adds is found with its sums (`first_frame_views`, in parallel); here it is only added, in
/// slab order.
struct ViewFill {
    lattice: crate::volume::lattice::Lattice,
    placement: Placement,
    guard_m: f64,
    /// Top-view cells per lattice cell, by area.
    area_scale: f32,
    views: Views,
    /// Silhouette pixels above the guard, and those with no point (eq. 5.2).
    silhouette: u64,
    missing: u64,
}

impl ViewFill {
    fn new(m: &Measured, g: &ViewGeometry, pl: &Placement, guard_m: f64) -> ViewFill {
        let l = m.voxels.lattice;
        let top_nx = g.top_nx;
        ViewFill {
            lattice: l,
            placement: *pl,
            guard_m,
            area_scale: g.area_scale,
            views: Views {
                top_cell_m: g.top_cell,
                top_origin: g.top_origin,
                top_nx,
                top_missing_m: vec![0.0; top_nx * top_nx],
                top_reference_m: vec![0.0; top_nx * top_nx],
                elev_cell_m: g.elev_cell,
                elev_u0: g.elev_u0,
                elev_nx: g.elev_nx,
                elev_missing: vec![0.0; g.elev_nx * l.nz],
                elev_reference: vec![false; g.elev_nx * l.nz],
            },
            silhouette: 0,
            missing: 0,
        }
    }

    /// Adds slab `k`'s silhouette and cells.
    fn add(&mut self, k: usize, s: SlabViews) {
        let l = self.lattice;
        let nx = self.views.elev_nx;
        let above = l.bottom(k) - self.placement.base_z >= self.guard_m;
        for col in 0..nx {
            if !s.silhouette[col] {
                continue;
            }
            self.views.elev_reference[k * nx + col] = true;
            if above {
                self.silhouette += 1;
                self.missing += u64::from(!s.present[col]);
            }
        }
        if !above {
            return;
        }
        let height = l.slice as f32 * self.area_scale;
        for (t, gone) in s.top {
            self.views.top_missing_m[t as usize] += gone;
            self.views.top_reference_m[t as usize] += height;
        }
        self.views.elev_missing[k * nx..(k + 1) * nx].copy_from_slice(&s.elev);
    }

    /// The views, and the pixel-fill figure.
    fn finish(self) -> (Views, PixelFill) {
        let (sil, miss) = (self.silhouette, self.missing);
        let pixel_fill = PixelFill {
            silhouette_pixels: sil,
            missing_pixels: miss,
            damage_percent: if sil > 0 {
                100.0 * miss as f64 / sil as f64
            } else {
                0.0
            },
        };
        (self.views, pixel_fill)
    }
}

fn percent(reference: f64, remaining: f64) -> f64 {
    if reference > 0.0 {
        100.0 * (reference - remaining) / reference
    } else {
        0.0
    }
}

/// The rectangle model on the occupied voxels above the base (0.5 % and 99.5 % quantiles of
/// the frame coordinates, so a stray point does not set the box).
fn rectangle(
    m: &Measured,
    pl: &Placement,
    to_frame: &dyn Fn(f64, f64) -> (f64, f64),
    profile: &Profile,
) -> Rectangle {
    let l = m.voxels.lattice;
    let (mut us, mut vs, mut zs) = (Vec::new(), Vec::new(), Vec::new());
    for v in m.voxels.all() {
        let (k, c) = l.split(v.key);
        let z = l.bottom(k) + v.mean()[2];
        if z < pl.base_z {
            continue;
        }
        let [x, y] = l.centre(c);
        let (u, w) = to_frame(x, y);
        us.push(u);
        vs.push(w);
        zs.push(z - pl.base_z);
    }
    let span = place::quantiles;
    let (u0, u1) = span(&mut us, 0.005, 0.995);
    let (v0, v1) = span(&mut vs, 0.005, 0.995);
    let (_, h) = span(&mut zs, 0.0, 0.999);
    let volume = (u1 - u0) * (v1 - v0) * h;
    let wmax = profile.max_width();
    let reference = wmax * wmax * profile.height();
    Rectangle {
        length_m: u1 - u0,
        width_m: v1 - v0,
        height_m: h,
        volume_m3: volume,
        reference_volume_m3: reference,
        damage_percent: percent(reference, volume),
    }
}
