//! Which cells of a lattice row have their centres inside a placed reference section, found
//! from the row's crossing of the section's outline instead of a test per cell.
//!
//! Along a row the section (convex: a square, an octagon, a circle) holds one run of cells.
//! The run's ends are computed twice, for the section shrunk and grown by a margin far above
//! the rounding of the per-cell test: the cells of the shrunk run are inside, the cells
//! outside the grown one are outside, and only the few between (a cell centre within the
//! margin of the outline) are given the per-cell test. Every cell is thus decided as the test
//! decides it, and the sums over the cells keep their order and their bits.

use std::ops::Range;

use super::Placement;
use crate::profile::Shape;
use crate::volume::lattice::Lattice;

/// A section placed on a lattice's plane.
pub(super) struct Placed<'a> {
    l: &'a Lattice,
    shape: Shape,
    width: f64,
    centre: [f64; 2],
    sin: f64,
    cos: f64,
    /// Distance from the outline within which a cell centre is tested cell by cell: a
    /// billionth of the coordinates' magnitude, where the test's rounding is a few 1e-16 of it.
    margin: f64,
}

/// One row's cells (column indices): those surely inside, and those that may be (a superset:
/// the cells of `maybe` outside `sure` need the per-cell test; the rest of the row is outside).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) struct RowSpan {
    pub(super) sure: Range<usize>,
    pub(super) maybe: Range<usize>,
}

impl RowSpan {
    /// Whether column `i` is inside, `exact` deciding the cells near the outline.
    pub(super) fn holds(&self, i: usize, exact: impl FnOnce() -> bool) -> bool {
        self.sure.contains(&i) || (self.maybe.contains(&i) && exact())
    }
}

/// Slopes under this count as a row parallel to a side of the section.
const FLAT: f64 = 1e-12;

impl<'a> Placed<'a> {
    /// The section `shape` of `width` placed at `pl` on `l`'s plane, tested as
    /// `shape.contains(width, ..)` in the frame of `pl` (`frame_of`).
    pub(super) fn new(l: &'a Lattice, pl: &Placement, shape: Shape, width: f64) -> Placed<'a> {
        let (sin, cos) = pl.yaw_deg.to_radians().sin_cos();
        let c = pl.center;
        let extent = (l.nx + l.ny) as f64 * l.cell;
        let scale = 1.0 + c[0].abs() + c[1].abs() + l.origin[0].abs() + l.origin[1].abs();
        Placed {
            l,
            shape,
            width,
            centre: c,
            sin,
            cos,
            margin: 1e-9 * (scale + extent + width.abs()),
        }
    }

    /// Row `j`'s cells within columns `i0 ..= i1`.
    pub(super) fn row(&self, j: usize, (i0, i1): (usize, usize)) -> RowSpan {
        let l = self.l;
        // As `l.centre(c)` and `frame_of` give them.
        let y = l.origin[1] + (j as f64 + 0.5) * l.cell;
        let dy = y - self.centre[1];
        let half = self.width / 2.0;
        let sure = self.across(dy, half - self.margin);
        let maybe = self.across(dy, half + self.margin);
        RowSpan {
            sure: self.columns(sure, (i0, i1)),
            maybe: self.columns(maybe, (i0, i1)),
        }
    }

    /// The offsets `dx` from the centre of the points (dx, dy) inside the section of half-width
    /// `half` (an interval, empty when its start exceeds its end).
    fn across(&self, dy: f64, half: f64) -> (f64, f64) {
        const EMPTY: (f64, f64) = (f64::INFINITY, f64::NEG_INFINITY);
        if half.is_nan() || half <= 0.0 {
            return EMPTY;
        }
        let (sin, cos) = (self.sin, self.cos);
        // |a·dx + b| ≤ lim: a band between two parallel lines, in dx.
        let band = |a: f64, b: f64, lim: f64| {
            if a.abs() < FLAT {
                return if b.abs() <= lim {
                    (f64::NEG_INFINITY, f64::INFINITY)
                } else {
                    EMPTY
                };
            }
            let (p, q) = ((-lim - b) / a, (lim - b) / a);
            (p.min(q), p.max(q))
        };
        let meet = |x: (f64, f64), y: (f64, f64)| (x.0.max(y.0), x.1.min(y.1));
        // u = cos·dx + sin·dy, v = −sin·dx + cos·dy.
        let square = || meet(band(cos, sin * dy, half), band(-sin, cos * dy, half));
        match self.shape {
            Shape::Circle => {
                let q = half * half - dy * dy;
                if q < 0.0 {
                    return EMPTY;
                }
                let r = q.sqrt();
                (-r, r)
            }
            Shape::Square => square(),
            Shape::Octagon => {
                // |u| + |v| ≤ h√2 is |u + v| ≤ h√2 and |u − v| ≤ h√2.
                let lim = half * std::f64::consts::SQRT_2;
                let diagonals = meet(
                    band(cos - sin, (sin + cos) * dy, lim),
                    band(cos + sin, (sin - cos) * dy, lim),
                );
                meet(square(), diagonals)
            }
        }
    }

    /// The columns within `i0 ..= i1` whose centres' offsets from the centre lie in `[a, b]`
    /// (the offsets rise with the column, as rounded too: the search from the estimate is
    /// exact).
    fn columns(&self, (a, b): (f64, f64), (i0, i1): (usize, usize)) -> Range<usize> {
        // An empty interval, or one with an end that is not a number.
        if a.partial_cmp(&b).is_none_or(|o| o.is_gt()) {
            return i0..i0;
        }
        let l = self.l;
        let dx = |i: usize| (l.origin[0] + (i as f64 + 0.5) * l.cell) - self.centre[0];
        // Within a cell of the column sought (the conversion of a value ≥ 0 is its floor, and
        // the baseline target calls libm's `floor`).
        let guess = |x: f64| {
            let g = (x + self.centre[0] - l.origin[0]) / l.cell - 0.5;
            g.clamp(i0 as f64, (i1 + 1) as f64) as usize
        };
        // The first column at or after a, and the first after b.
        let first = |x: f64, after: bool| {
            let inside = |i: usize| if after { dx(i) <= x } else { dx(i) < x };
            let mut g = guess(x);
            while g > i0 && !inside(g - 1) {
                g -= 1;
            }
            while g <= i1 && inside(g) {
                g += 1;
            }
            g
        };
        let (lo, hi) = (first(a, false), first(b, true));
        lo..hi.max(lo)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::damage::frame_of;
    use crate::damage::place::PlacementHow;

    fn placement(center: [f64; 2], yaw_deg: f64) -> Placement {
        Placement {
            center,
            base_z: 0.0,
            yaw_deg,
            how: PlacementHow {
                center: "given",
                base_z: "given",
                yaw_deg: "given",
            },
            fit_band_m: [0.0, 0.0],
            width_residual_m: 0.0,
        }
    }

    /// Every cell of every row is decided as the per-cell test decides it: random placements
    /// of the three shapes, near the origin and at UTM magnitudes, at yaws that put the sides
    /// along the rows, on them to a few ulps, and anywhere; widths down to under a cell.
    #[test]
    fn the_spans_decide_every_cell_as_the_cell_test() {
        let mut rng = crate::rng::Rng::new(11, 3);
        let (mut tested, mut cells) = (0usize, 0usize);
        for case in 0..600 {
            let far = if case % 3 == 0 { 4.0e6 } else { 0.0 };
            let cell = rng.range(0.02, 0.5);
            let (nx, ny) = (
                (rng.range(5.0, 90.0)) as usize,
                (rng.range(5.0, 90.0)) as usize,
            );
            let origin = [
                far + rng.range(-50.0, 50.0),
                far + rng.range(-50.0, 50.0),
                0.0,
            ];
            let l = Lattice {
                origin,
                cell,
                slice: cell,
                nx,
                ny,
                nz: 1,
            };
            let shape = [Shape::Square, Shape::Octagon, Shape::Circle][case % 3];
            let yaw = match case % 5 {
                0 => 0.0,
                1 => 90.0 * (case % 4) as f64,
                2 => 45.0 + 1e-13 * rng.range(-1.0, 1.0),
                _ => rng.range(0.0, 360.0),
            };
            // Centres on cell centres and on cell edges too, where a side passes through them.
            let snap = |x: f64, o: f64| match case % 7 {
                0 => o + ((x - o) / cell).round() * cell,
                1 => o + ((x - o) / cell).round() * cell + 0.5 * cell,
                _ => x,
            };
            let c = [
                snap(origin[0] + rng.range(0.0, nx as f64 * cell), origin[0]),
                snap(origin[1] + rng.range(0.0, ny as f64 * cell), origin[1]),
            ];
            let width = match case % 4 {
                0 => cell * (rng.range(1.0, 20.0)).round(),
                1 => rng.range(0.1, 1.5) * cell,
                _ => rng.range(0.5, 1.2) * (nx.max(ny) as f64) * cell,
            };
            let pl = placement(c, yaw);
            let placed = Placed::new(&l, &pl, shape, width);
            let to_frame = frame_of(&pl);
            let (i0, i1) = (case % 3, nx - 1 - case % 2);
            for j in 0..ny {
                let span = placed.row(j, (i0, i1));
                let (sure, maybe) = (&span.sure, &span.maybe);
                assert!(sure.is_empty() || (sure.start >= maybe.start && sure.end <= maybe.end));
                for i in i0..=i1 {
                    let [x, y] = l.centre(j * nx + i);
                    let (u, v) = to_frame(x, y);
                    let want = shape.contains(width, u, v);
                    let got = span.holds(i, || {
                        tested += 1;
                        want
                    });
                    assert_eq!(got, want, "case {case} {shape:?} row {j} column {i}");
                    cells += 1;
                }
            }
        }
        // The margin leaves all but a few cells to the spans.
        assert!(tested * 20 < cells, "{tested} of {cells} tested");
    }
}
