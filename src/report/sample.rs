//! The monument's points as the report draws them: a bounded uniform sample of the points the
//! cleaning kept, with their colours.
//!
//! [`monument_sample`] draws them from the points the cleaning kept (the pipeline hands them
//! over: the input is not read again).

use crate::error::Result;
use crate::hough::Reservoir;
use crate::stream::PointSet;

/// Points the report's 3-D view keeps by default: the page stays under 5 MB (docs/report.md).
pub const DEFAULT_VIEW_POINTS: usize = 250_000;
/// The most `--view-points` accepts (a page of about 13 MB).
pub const MAX_VIEW_POINTS: usize = 1_000_000;

/// A uniform sample of the monument's points.
#[derive(Debug, Clone, Default)]
pub struct ViewSample {
    /// Absolute coordinates.
    pub points: Vec<[f64; 3]>,
    /// 8-bit colours, one per point, when the source has colour.
    pub rgb: Option<Vec<[u8; 3]>>,
    /// Monument points the sample was drawn from.
    pub seen: u64,
}

/// A uniform sample of at most `capacity` of the monument's `points` (what the cleaning kept),
/// with their colours when `has_rgb`.
pub fn monument_sample(
    points: &dyn PointSet,
    has_rgb: bool,
    capacity: usize,
) -> Result<ViewSample> {
    let mut sample: Reservoir<([f64; 3], [u8; 3])> = Reservoir::new(capacity.max(1));
    points.for_each(&mut |c| {
        for i in 0..c.len() {
            let rgb = c.rgb.get(i).map_or([0; 3], |v| v.map(|x| (x >> 8) as u8));
            sample.push((c.absolute(i), rgb));
        }
        Ok(())
    })?;
    let seen = sample.seen();
    let (points, rgb): (Vec<_>, Vec<_>) = sample.into_points().into_iter().unzip();
    Ok(ViewSample {
        points,
        rgb: has_rgb.then_some(rgb),
        seen,
    })
}
