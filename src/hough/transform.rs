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
    let n = points.len();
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
    let (lo, hi) = bounds(points);
    let centre = [0, 1, 2].map(|k| (lo[k] + hi[k]) / 2.0);
    let diagonal = (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>().sqrt();
    let scale = centre.iter().fold(1.0f64, |m, c| m.max(c.abs()));
    if diagonal <= 1e-12 * scale {
        return Err(Error::Invalid(format!(
            "all {n} points are identical: they define no line"
        )));
    }
    let dx = if s.dx > 0.0 { s.dx } else { diagonal / 64.0 };
    let centred: Vec<[f64; 3]> = points
        .iter()
        .map(|p| [p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]])
        .collect();
    let radius = centred
        .iter()
        .map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt())
        .fold(0.0, f64::max);

    // The accumulator's size is known before anything is allocated: check it (in f64, since a
    // tiny dx would overflow the integer product).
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
    let dirs = directions::directions(s.granularity);
    let accumulator_bytes = accumulator::bytes(dirs.len(), accumulator::cells_per_axis(radius, dx));
    let mut acc = Accumulator::new(dirs, radius, dx);
    let col = |k: usize| centred.iter().map(|p| p[k] as f32).collect::<Vec<f32>>();
    let (x, y, z) = (col(0), col(1), col(2));
    acc.vote(
        &Columns {
            x: &x,
            y: &y,
            z: &z,
        },
        true,
    );

    let min_votes = s.min_votes.max(2);
    let tol2 = dx * dx;
    let mut remaining: Vec<u32> = (0..n as u32).collect();
    let mut removed = vec![false; n];
    let mut lines = Vec::new();
    let mut blobs = 0;
    while remaining.len() > 1 && (s.max_lines == 0 || lines.len() < s.max_lines) {
        let peak = acc.peak();
        if peak.votes == 0 {
            break;
        }
        let near = |a: [f64; 3], b: [f64; 3]| -> Vec<u32> {
            remaining
                .par_iter()
                .copied()
                .filter(|&i| distance2(centred[i as usize], a, b) <= tol2)
                .collect()
        };
        // Refine the cell's line on the points near it, then take the points near the refined
        // line: the cell's anchor and direction are only as fine as dx and the direction set.
        let first = near(peak.anchor, peak.dir);
        let refined =
            fit_line(&centred, &first, peak.dir).map_or((peak.anchor, peak.dir), |f| (f.a, f.b));
        let ys = near(refined.0, refined.1);
        if ys.len() < min_votes {
            break;
        }
        let Some(fit) = fit_line(&centred, &ys, refined.1) else {
            break;
        };
        // A peak whose points mostly sit within one cell along the "line" is a pile of (near-)
        // identical points, the paper's failure case: every direction through the pile gets its
        // votes, so the "line" is the pile joined to whatever lies beyond it. Remove the pile
        // only (the points within dx of its median point) and report no line.
        let ys = match pile(&centred, &ys, &fit, dx) {
            Some(p) => {
                blobs += 1;
                p
            }
            None => {
                lines.push(line(&centred, &ys, &fit, centre));
                ys
            }
        };
        // Withdraw the votes of the removed points and drop them.
        let gather = |k: usize| {
            ys.iter()
                .map(|&i| centred[i as usize][k] as f32)
                .collect::<Vec<f32>>()
        };
        let (gx, gy, gz) = (gather(0), gather(1), gather(2));
        acc.vote(
            &Columns {
                x: &gx,
                y: &gy,
                z: &gz,
            },
            false,
        );
        for &i in &ys {
            removed[i as usize] = true;
        }
        remaining.retain(|&i| !removed[i as usize]);
    }
    Ok(Detected {
        lines,
        dx,
        directions: directions::count(s.granularity),
        accumulator_bytes,
        blobs,
        unassigned: remaining.len(),
    })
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
