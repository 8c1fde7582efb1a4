//! Monument families: the built-in pagoda and three other kinds of stupa and temple, each with
//! its own proportions and sizes drawn from the seed, so that zedi can be tested on monuments
//! it was not tuned on. Every family is a stack of the profile model's frusta (square, octagon,
//! circle); a curved outline (the bulb) is several stacked frusta.

use serde::Serialize;

use crate::profile::{Profile, Shape, Tier};
use crate::rng::Rng;

/// The stream of a scene's seed that the family's sizes are drawn from (independent of the
/// layout and the sampling, so the built-in pagoda's scenes are unchanged by it).
const STREAM: u64 = u64::MAX - 16;

/// A kind of monument.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// The built-in 24 m Bagan-style pagoda (fixed sizes: `example_profile`).
    Pagoda,
    /// A wide three-terrace stupa: three square terraces, an octagonal drum, a circular bell
    /// and a cone spire; 20–32 m wide, 22–32 m tall.
    Stupa,
    /// A temple block: a square base 12–18 m wide, three receding square terraces and a
    /// square-pyramid sikhara.
    Temple,
    /// A bulbous stupa on a square or octagonal plinth: a bell that widens then narrows, and a
    /// spire.
    Bulbous,
}

/// What the truth file says about the monument's family and the sizes drawn for it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FamilyTruth {
    /// `pagoda`, `stupa`, `temple`, `bulbous`, or `profile` (a profile file was given).
    pub name: String,
    /// Widest section, m.
    pub width_m: f64,
    /// Intact height, m.
    pub height_m: f64,
    /// Width of the bottom tier at its base, m.
    pub base_width_m: f64,
    /// Number of tiers (frusta) of the profile.
    pub tiers: usize,
}

impl FamilyTruth {
    /// The family `name` and the sizes of `profile`.
    pub fn of(name: &str, profile: &Profile) -> FamilyTruth {
        FamilyTruth {
            name: name.into(),
            width_m: profile.max_width(),
            height_m: profile.height(),
            base_width_m: profile.tiers.first().map_or(0.0, |t| t.width_bottom_m),
            tiers: profile.tiers.len(),
        }
    }
}

impl Family {
    /// Every family, in the order `--family mixed` cycles through them.
    pub const ALL: [Family; 4] = [
        Family::Pagoda,
        Family::Stupa,
        Family::Temple,
        Family::Bulbous,
    ];

    /// Name on the command line and in the truth file.
    pub fn name(self) -> &'static str {
        match self {
            Family::Pagoda => "pagoda",
            Family::Stupa => "stupa",
            Family::Temple => "temple",
            Family::Bulbous => "bulbous",
        }
    }

    /// The intact monument of this family for `seed` (the pagoda's does not depend on it).
    pub fn profile(self, seed: u64) -> Profile {
        let mut r = Rng::new(seed, STREAM);
        let mut s = Stack::default();
        match self {
            Family::Pagoda => return super::example_profile(),
            Family::Stupa => {
                let (w, h) = (r.range(20.0, 32.0), r.range(22.0, 32.0));
                let step = h * r.range(0.07, 0.10);
                let mut width = w;
                for _ in 0..3 {
                    s.prism(Shape::Square, step, width);
                    width *= r.range(0.76, 0.84);
                }
                let drum = width * r.range(0.74, 0.82);
                s.frustum(Shape::Octagon, h * r.range(0.05, 0.08), drum, drum * 0.93);
                let bell = drum * 0.93 * r.range(0.86, 0.94);
                let bell_top = bell * r.range(0.5, 0.62);
                s.frustum(Shape::Circle, h * r.range(0.22, 0.30), bell, bell_top);
                let rest = h - s.top;
                s.frustum(Shape::Circle, rest, bell_top * r.range(0.45, 0.6), 0.0);
            }
            Family::Temple => {
                let b = r.range(12.0, 18.0);
                s.prism(Shape::Square, b * r.range(0.3, 0.45), b);
                let mut width = b;
                for _ in 0..3 {
                    width *= r.range(0.84, 0.9);
                    s.prism(Shape::Square, r.range(0.8, 1.4), width);
                }
                let base = width * r.range(0.7, 0.8);
                let top = base * r.range(0.0, 0.15);
                s.frustum(Shape::Square, b * r.range(0.7, 1.0), base, top);
            }
            Family::Bulbous => {
                let shape = if r.f64() < 0.5 {
                    Shape::Square
                } else {
                    Shape::Octagon
                };
                let p = r.range(10.0, 18.0);
                s.prism(shape, r.range(1.2, 2.5), p);
                let top = p * r.range(0.8, 0.86);
                s.prism(shape, r.range(0.8, 1.5), top);
                // The bulb: radius r0 at the bottom, widest (rm) at a fraction tm of its height,
                // narrowing to rt at the top; two frusta below the widest section, four above.
                let (r0, rm) = (top * 0.31, top * r.range(0.39, 0.45));
                let rt = rm * r.range(0.25, 0.35);
                let hb = 2.0 * rm * r.range(0.9, 1.2);
                let tm = r.range(0.3, 0.4);
                let radius = |t: f64| {
                    use std::f64::consts::FRAC_PI_2;
                    if t <= tm {
                        r0 + (rm - r0) * (FRAC_PI_2 * t / tm).sin()
                    } else {
                        rt + (rm - rt) * (FRAC_PI_2 * (t - tm) / (1.0 - tm)).cos()
                    }
                };
                let ts = [0.0, tm / 2.0, tm]
                    .into_iter()
                    .chain((1..=4).map(|k| tm + (1.0 - tm) * f64::from(k) / 4.0));
                let ts: Vec<f64> = ts.collect();
                for w in ts.windows(2) {
                    s.frustum(
                        Shape::Circle,
                        hb * (w[1] - w[0]),
                        2.0 * radius(w[0]),
                        2.0 * radius(w[1]),
                    );
                }
                s.frustum(Shape::Circle, hb * r.range(0.8, 1.3), 1.6 * rt, 0.0);
            }
        }
        Profile {
            name: format!("zedi synthetic {} (seed {seed})", self.name()),
            tiers: s.tiers,
        }
    }
}

/// Tiers stacked from the ground up.
#[derive(Default)]
struct Stack {
    tiers: Vec<Tier>,
    top: f64,
}

impl Stack {
    fn frustum(&mut self, shape: Shape, height: f64, bottom: f64, top: f64) {
        self.tiers.push(Tier {
            shape,
            from_m: self.top,
            to_m: self.top + height,
            width_bottom_m: bottom,
            width_top_m: top,
        });
        self.top += height;
    }

    fn prism(&mut self, shape: Shape, height: f64, width: f64) {
        self.frustum(shape, height, width, width);
    }
}

/// A small stupa for a monument's neighbour, 3–6 m tall: a square plinth, a bell and a cone.
pub(crate) fn small_stupa(r: &mut Rng) -> Profile {
    let h = r.range(3.0, 6.0);
    let w = h * r.range(0.5, 0.7);
    let mut s = Stack::default();
    s.prism(Shape::Square, h * 0.2, w);
    let bell = w * r.range(0.75, 0.85);
    s.frustum(Shape::Circle, h * 0.4, bell, bell * 0.6);
    s.frustum(Shape::Circle, h * 0.4, bell * 0.35, 0.0);
    Profile {
        name: "neighbouring small stupa".into(),
        tiers: s.tiers,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn families_have_their_sizes_and_valid_profiles() {
        for seed in 0..40 {
            for f in Family::ALL {
                let p = f.profile(seed);
                let back = Profile::parse(
                    &p.to_toml(),
                    std::path::Path::new("f.toml"),
                    std::path::Path::new("."),
                )
                .unwrap();
                assert_eq!(back, p, "{f:?} {seed}");
                let (w, h) = (p.max_width(), p.height());
                match f {
                    Family::Pagoda => assert_eq!((w, h), (20.0, 24.0)),
                    Family::Stupa => {
                        assert!(
                            (20.0..32.0).contains(&w) && (22.0..32.0).contains(&h),
                            "{w} {h}"
                        )
                    }
                    Family::Temple => assert!((12.0..18.0).contains(&w), "{w}"),
                    Family::Bulbous => assert!((10.0..18.0).contains(&w), "{w}"),
                }
                // Every tier fits inside the bottom one (the footprint).
                assert_eq!(w, p.tiers[0].width_bottom_m, "{f:?} {seed}");
            }
        }
        assert_ne!(Family::Stupa.profile(1), Family::Stupa.profile(2));
    }
}
