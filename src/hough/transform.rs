//! The iterative Hough transform for lines (Dalitz, Schramke & Jeltsch, IPOL 2017, Algorithm 1):
//! every point votes once per direction; the strongest cell gives a line, which is refined by
//! orthogonal least squares on the points within `dx` of it; those points are removed (their
//! votes withdrawn) and the search repeats.

use rayon::prelude::*;

use super::accumulator::{self, Accumulator, Columns};
use super::directions;
use super::fit::{distance2, fit_line, Fitted};
use super::Line;
use crate::error::{Error, Result};

/// Settings of one transform.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Settings {
    pub(crate) granularity: u32,
    /// Anchor grid spacing and line tolerance; 0 means the paper's default, diagonal / 64.
    pub(crate) dx: f64,
    /// A line needs at least this many points (raised to 2, as the paper does).
    pub(crate) min_votes: usize,
    /// Stop after this many lines; 0 means no limit.
    pub(crate) max_lines: usize,
    /// Budget for the accumulator and the working copies of the points, bytes.
    pub(crate) memory_bytes: u64,
}

/// What a transform found.
#[derive(Debug, Clone)]
pub(crate) struct Detected {
    pub(crate) lines: Vec<Line>,
    pub(crate) dx: f64,
    pub(crate) directions: usize,
    pub(crate) accumulator_bytes: u64,
    /// Peaks whose points did not spread along a line (coincident or near-coincident points,
    /// the paper's "many identical points" case): removed without reporting a line.
    pub(crate) blobs: usize,
    /// Points not on any reported line or blob when the transform stopped.
    pub(crate) unassigned: usize,
}

/// Bytes per point of the transform: the caller's f64 points, their centred f64 copy, f32
/// columns for voting, the index of remaining points and a removal flag.
pub(crate) const BYTES_PER_POINT: u64 = 24 + 24 + 12 + 4 + 1;

/// Runs the transform on `points` (absolute coordinates; the lines come back in the same frame).
pub(crate) fn detect(points: &[[f64; 3]], s: &Settings) -> Result<Detected> {
    check_count(points.len())?;
    let frame = Frame::of(points)?;
    let dx = if s.dx > 0.0 {
        s.dx
    } else {
        frame.diagonal / 64.0
    };
    check_budget(points.len(), frame.radius, dx, s)?;
    let dirs = directions::directions(s.granularity);
    let accumulator_bytes =
        accumulator::bytes(dirs.len(), accumulator::cells_per_axis(frame.radius, dx));
    let mut acc = Accumulator::new(dirs, frame.radius, dx);
    vote(&mut acc, frame.centred.iter(), true);

    let min_votes = s.min_votes.max(2);
    let mut search = Search::new(&frame.centred, dx);
    let mut lines = Vec::new();
    let mut blobs = 0;
    while search.remaining.len() > 1 && (s.max_lines == 0 || lines.len() < s.max_lines) {
        let Some((ys, fit)) = search.strongest(&acc, min_votes) else {
            break;
        };
        // A peak whose points mostly sit within one cell along the "line" is a pile of (near-)
        // identical points, the paper's failure case: every direction through the pile gets its
        // votes, so the "line" is the pile joined to whatever lies beyond it. Remove the pile
        // only (the points within dx of its median point) and report no line.
        let ys = match pile(&frame.centred, &ys, &fit, dx) {
            Some(p) => {
                blobs += 1;
                p
            }
            None => {
                lines.push(line(&frame.centred, &ys, &fit, frame.centre));
                ys
            }
        };
        search.remove(&mut acc, &ys);
    }
    Ok(Detected {
        lines,
        dx,
        directions: directions::count(s.granularity),
        accumulator_bytes,
        blobs,
        unassigned: search.remaining.len(),
    })
}

/// Refuses clouds too small for a line or too large for the vote counters.
fn check_count(n: usize) -> Result<()> {
    if n < 2 {
        return Err(Error::Invalid(format!(
            "the cloud holds {n} point(s): a line needs at least two"
        )));
    }
    // Each cell gets at most one vote per point, so this bound is what keeps u32 counters from
    // overflowing (the paper's third failure case).
    if n as u64 > u64::from(u32::MAX) {
        return Err(Error::Invalid(format!(
            "{n} points exceed the 32-bit vote counters ({} at most): subsample the cloud",
            u32::MAX
        )));
    }
    Ok(())
}

/// The points centred on their bounding box, where the transform works.
struct Frame {
    /// The bounding box's centre (absolute).
    centre: [f64; 3],
    /// The bounding box's diagonal.
    diagonal: f64,
    /// The points minus `centre`.
    centred: Vec<[f64; 3]>,
    /// The largest distance of a centred point from the origin.
    radius: f64,
}

impl Frame {
    /// The frame of `points`, or an error when they are all one point.
    fn of(points: &[[f64; 3]]) -> Result<Frame> {
        let n = points.len();
        let (lo, hi) = bounds(points);
        let centre = [0, 1, 2].map(|k| (lo[k] + hi[k]) / 2.0);
        let diagonal = (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>().sqrt();
        let scale = centre.iter().fold(1.0f64, |m, c| m.max(c.abs()));
        if diagonal <= 1e-12 * scale {
            return Err(Error::Invalid(format!(
                "all {n} points are identical: they define no line"
            )));
        }
        let centred: Vec<[f64; 3]> = points
            .iter()
            .map(|p| [p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]])
            .collect();
        let radius = centred
            .iter()
            .map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt())
            .fold(0.0, f64::max);
        Ok(Frame {
            centre,
            diagonal,
            centred,
            radius,
        })
    }
}

/// The accumulator's size is known before anything is allocated: refuse one whose indices
/// overflow or that, with the working copies of `n` points, exceeds the budget (in f64, since a
/// tiny dx would overflow the integer product).
fn check_budget(n: usize, radius: f64, dx: f64, s: &Settings) -> Result<()> {
    let ndirs = directions::count(s.granularity);
    let cells = 2.0 * radius / dx + 1.0;
    let need = ndirs as f64 * cells * cells * 4.0;
    let working = n as f64 * BYTES_PER_POINT as f64;
    // Cell indices are u32 within one direction's grid.
    if cells * cells > f64::from(u32::MAX) {
        return Err(Error::Invalid(format!(
            "dx = {dx} is too fine for a radius of {radius:.2}: the anchor grid would have \
             {:.0} cells per direction (at most {} fit the accumulator's indices); coarsen --dx",
            cells * cells,
            u32::MAX
        )));
    }
    if need + working > s.memory_bytes as f64 {
        return Err(Error::Invalid(format!(
            "the accumulator needs {} ({ndirs} directions × {c}² anchor cells × 4 bytes, for \
             dx = {dx:.4} over a radius of {radius:.2}) plus {} for {n} points, above the \
             memory budget of {}: raise --memory, coarsen --dx or lower --granularity",
            mib(need),
            mib(working),
            mib(s.memory_bytes as f64),
            c = cells.round()
        )));
    }
    Ok(())
}

/// Adds (`add`) or withdraws the votes of `points`, given to the accumulator as f32 columns.
fn vote<'a>(acc: &mut Accumulator, points: impl Iterator<Item = &'a [f64; 3]> + Clone, add: bool) {
    let col = |k: usize| points.clone().map(|p| p[k] as f32).collect::<Vec<f32>>();
    let (x, y, z) = (col(0), col(1), col(2));
    acc.vote(
        &Columns {
            x: &x,
            y: &y,
            z: &z,
        },
        add,
    );
}

/// The points not yet taken by a line or a pile.
struct Search<'a> {
    centred: &'a [[f64; 3]],
    /// Indices of the points left, in increasing order.
    remaining: Vec<u32>,
    removed: Vec<bool>,
    /// The line tolerance squared.
    tol2: f64,
}

impl<'a> Search<'a> {
    fn new(centred: &'a [[f64; 3]], dx: f64) -> Self {
        let n = centred.len();
        Search {
            centred,
            remaining: (0..n as u32).collect(),
            removed: vec![false; n],
            tol2: dx * dx,
        }
    }

    /// The points left within the tolerance of the line through `a` along `b`.
    fn near(&self, a: [f64; 3], b: [f64; 3]) -> Vec<u32> {
        self.remaining
            .par_iter()
            .copied()
            .filter(|&i| distance2(self.centred[i as usize], a, b) <= self.tol2)
            .collect()
    }

    /// The points of the accumulator's strongest line and their fit; `None` when no peak is
    /// left, or it has fewer than `min_votes` points or no fit.
    fn strongest(&self, acc: &Accumulator, min_votes: usize) -> Option<(Vec<u32>, Fitted)> {
        let peak = acc.peak();
        if peak.votes == 0 {
            return None;
        }
        // Refine the cell's line on the points near it, then take the points near the refined
        // line: the cell's anchor and direction are only as fine as dx and the direction set.
        let first = self.near(peak.anchor, peak.dir);
        let refined = fit_line(self.centred, &first, peak.dir)
            .map_or((peak.anchor, peak.dir), |f| (f.a, f.b));
        let ys = self.near(refined.0, refined.1);
        if ys.len() < min_votes {
            return None;
        }
        let fit = fit_line(self.centred, &ys, refined.1)?;
        Some((ys, fit))
    }

    /// Withdraws the votes of the points `ys` and drops them.
    fn remove(&mut self, acc: &mut Accumulator, ys: &[u32]) {
        vote(acc, ys.iter().map(|&i| &self.centred[i as usize]), false);
        for &i in ys {
            self.removed[i as usize] = true;
        }
        let removed = &self.removed;
        self.remaining.retain(|&i| !removed[i as usize]);
    }
}

/// The pile of points of a peak whose positions along the line have an interquartile range
/// below `dx`, or `None` for a genuine line.
fn pile(centred: &[[f64; 3]], ys: &[u32], f: &Fitted, dx: f64) -> Option<Vec<u32>> {
    let mut t: Vec<(f64, u32)> = ys
        .iter()
        .map(|&i| {
            let p = centred[i as usize];
            ((0..3).map(|k| (p[k] - f.a[k]) * f.b[k]).sum::<f64>(), i)
        })
        .collect();
    t.sort_by(|a, b| a.0.total_cmp(&b.0));
    let q = |f: f64| t[((t.len() - 1) as f64 * f).round() as usize];
    if q(0.75).0 - q(0.25).0 >= dx {
        return None;
    }
    let m = centred[q(0.5).1 as usize];
    let near = |i: &&u32| {
        let p = centred[**i as usize];
        (0..3).map(|k| (p[k] - m[k]).powi(2)).sum::<f64>() <= dx * dx
    };
    Some(ys.iter().filter(near).copied().collect())
}

/// The reported line: anchor = centroid of its points, ends = its extreme points' projections.
fn line(centred: &[[f64; 3]], ys: &[u32], f: &Fitted, centre: [f64; 3]) -> Line {
    let t = |i: &u32| {
        let p = centred[*i as usize];
        (0..3).map(|k| (p[k] - f.a[k]) * f.b[k]).sum::<f64>()
    };
    let (t0, t1) = ys
        .iter()
        .map(t)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    let at = |s: f64| [0, 1, 2].map(|k| f.a[k] + s * f.b[k] + centre[k]);
    Line {
        npoints: ys.len(),
        a: at(0.0),
        b: f.b,
        ends: [at(t0), at(t1)],
    }
}

/// Bounding box of `points` (which are not empty).
pub(crate) fn bounds(points: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    points.iter().fold(
        ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
        |(lo, hi), p| {
            (
                [0, 1, 2].map(|k| lo[k].min(p[k])),
                [0, 1, 2].map(|k| hi[k].max(p[k])),
            )
        },
    )
}

fn mib(bytes: f64) -> String {
    if bytes >= 1e15 {
        format!("{bytes:.3e} bytes")
    } else {
        format!("{:.1} MiB", bytes / (1u64 << 20) as f64)
    }
}
