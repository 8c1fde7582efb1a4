//! The monument's points as the report draws them: a bounded uniform sample of the points the
//! cleaning kept, with their colours.
//!
//! The pipeline does not keep the monument's points after cleaning, so [`monument_sample`]
//! reads the input once more, picking the points by their class. It is the one place the
//! report's points come from: a pipeline that keeps a sample of its own can hand it over here.

use crate::clean::CLASS_MONUMENT;
use crate::cloud::Columns;
use crate::error::Result;
use crate::hough::Reservoir;
use crate::io::Source;
use crate::stream::{for_each_chunk, StreamOptions};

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

/// Reads `source` again and keeps a uniform sample of at most `capacity` of the points whose
/// class in `classes` (one per input point, from the cleaning) is the monument's.
pub fn monument_sample(
    source: &dyn Source,
    opts: &StreamOptions,
    classes: &[u8],
    capacity: usize,
) -> Result<ViewSample> {
    let has_rgb = source.meta().schema.rgb_bits.is_some();
    let mut o = opts.clone();
    o.columns = Columns {
        rgb: has_rgb,
        ..Columns::XYZ
    };
    let mut sample: Reservoir<([f64; 3], [u8; 3])> = Reservoir::new(capacity.max(1));
    let mut pid = 0usize;
    for_each_chunk(source, &o, |c| {
        for i in 0..c.len() {
            if classes.get(pid + i) == Some(&CLASS_MONUMENT) {
                let rgb = c.rgb.get(i).map_or([0; 3], |v| v.map(|x| (x >> 8) as u8));
                sample.push((c.absolute(i), rgb));
            }
        }
        pid += c.len();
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
