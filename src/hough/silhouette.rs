//! Damage from the Hough reconstruction, as the published study estimates it (its eq. 5.2):
//! rebuild the intact silhouette up to the apex, rasterise it in the elevation projection and
//! count pixels, damage % = missing pixels / all pixels of the intact silhouette × 100.
//!
//! The elevation projection is the x–z plane after centring on the structure's vertical axis;
//! each row of pixels (one pixel tall) is filled between its outermost occupied pixels, which
//! fills the silhouette of a shape whose rows are single runs, as a pagoda's elevation is. The
//! rebuilt part is the triangle from the measured row at the foot of the apex band to the apex:
//! the straight flanks the apex lines describe. Damage elsewhere (a missing corner of a terrace)
//! is not rebuilt by this baseline and so is not counted.

/// Pixel counts of the elevation silhouette.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Counts {
    pub(crate) intact_pixels: u64,
    pub(crate) missing_pixels: u64,
}

impl Counts {
    pub(crate) fn percent(&self) -> f64 {
        if self.intact_pixels == 0 {
            0.0
        } else {
            100.0 * self.missing_pixels as f64 / self.intact_pixels as f64
        }
    }
}

/// Counts the measured and rebuilt silhouettes of `points`: rows from `base_z` up, pixels of
/// `pixel` metres, u = x − `axis_x`; the rebuilt flanks rise from the row at `break_z` to `apex`.
pub(crate) fn damage(
    points: &[[f64; 3]],
    axis_x: f64,
    base_z: f64,
    break_z: f64,
    apex: [f64; 3],
    pixel: f64,
) -> Counts {
    let top = points.iter().map(|p| p[2]).fold(apex[2], f64::max);
    let rows = ((top - base_z) / pixel).ceil().max(1.0) as usize;
    // Per row, the extreme u of its points (an empty row has lo > hi).
    let mut span = vec![(f64::INFINITY, f64::NEG_INFINITY); rows];
    for p in points {
        let v = p[2] - base_z;
        if v < 0.0 {
            continue;
        }
        let r = ((v / pixel) as usize).min(rows - 1);
        let u = p[0] - axis_x;
        span[r] = (span[r].0.min(u), span[r].1.max(u));
    }
    let width = |(lo, hi): (f64, f64)| -> u64 {
        if lo > hi {
            0
        } else {
            ((hi / pixel).floor() - (lo / pixel).floor()) as u64 + 1
        }
    };
    // The foot of the rebuilt flanks: the row at break_z, or the nearest occupied row below.
    let vb = (break_z - base_z).max(0.0);
    let rb = ((vb / pixel) as usize).min(rows - 1);
    let foot = (0..=rb).rev().map(|r| span[r]).find(|s| s.0 <= s.1);
    let (ua, va) = (apex[0] - axis_x, apex[2] - base_z);
    let mut counts = Counts {
        intact_pixels: 0,
        missing_pixels: 0,
    };
    for (r, &measured) in span.iter().enumerate() {
        let v = (r as f64 + 0.5) * pixel;
        let mut intact = measured;
        if let Some((lb, hb)) = foot {
            if v >= vb && v <= va && va > vb {
                let f = (v - vb) / (va - vb);
                let (tl, tr) = (lb + f * (ua - lb), hb + f * (ua - hb));
                intact = (intact.0.min(tl), intact.1.max(tr));
            }
        }
        let (wi, wm) = (width(intact), width(measured));
        counts.intact_pixels += wi;
        counts.missing_pixels += wi - wm.min(wi);
    }
    counts
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points filling a triangle of base 2·w at z = 0 and apex at height h, cut at `cut`.
    fn triangle(w: f64, h: f64, cut: f64) -> Vec<[f64; 3]> {
        // Rows of points closer than the test's pixels, so that no pixel row is empty.
        let mut pts = Vec::new();
        let (rows, n) = (2000, 400);
        for i in 0..=rows {
            let z = h * i as f64 / rows as f64;
            if z > cut {
                break;
            }
            let half = w * (1.0 - z / h);
            for j in 0..=n {
                pts.push([-half + 2.0 * half * j as f64 / n as f64, 0.0, z]);
            }
        }
        pts
    }

    #[test]
    fn an_intact_shape_has_almost_nothing_missing() {
        let pts = triangle(4.0, 10.0, 10.0);
        let c = damage(&pts, 0.0, 0.0, 8.0, [0.0, 0.0, 10.0], 0.05);
        assert!(c.percent() < 0.5, "{c:?}");
    }

    #[test]
    fn a_cut_triangle_misses_the_area_of_its_tip() {
        // Cut at 70 % of the height: the tip is 0.3² = 9 % of the triangle's area.
        let pts = triangle(4.0, 10.0, 7.0);
        let c = damage(&pts, 0.0, 0.0, 6.0, [0.0, 0.0, 10.0], 0.02);
        assert!((c.percent() - 9.0).abs() < 0.5, "{}", c.percent());
    }
}
