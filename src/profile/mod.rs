//! The reference profile: the intact monument as a stack of tiers, from a TOML file users write by
//! hand, either as explicit tiers or as an elevation drawing (see `docs/formats.md`).
//!
//! ```text
//!  z ▲        ╱╲         tier 2: circle, 12 → 24 m, 6 m → 0 m   (a cone)
//!    │       ╱  ╲
//!    │     ┌──────┐      tier 1: square,  3 → 12 m, 10 m → 8 m (a frustum)
//!    │   ┌─┴──────┴─┐    tier 0: square,  0 →  3 m, 18 m        (a prism)
//!    └───┴──────────┴──> heights from the monument's base; widths across flats
//! ```
//!
//! Height 0 is the ground at the base centre. On tilted ground the bottom tier continues down to
//! the ground and the volume that counts is the volume above the real ground; for a prism as the
//! bottom tier on planar ground, what the uphill side buries the downhill side adds, so that
//! volume equals the profile's.

mod image;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The horizontal cross-section of a tier.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    /// A square; width is its side.
    Square,
    /// A circle; width is its diameter.
    Circle,
    /// A regular octagon; width is across flats.
    Octagon,
}

impl Shape {
    /// Area of a section of width `w` is `k · w²`.
    pub fn k(self) -> f64 {
        match self {
            Shape::Square => 1.0,
            Shape::Circle => std::f64::consts::PI / 4.0,
            Shape::Octagon => 2.0 * (std::f64::consts::SQRT_2 - 1.0),
        }
    }

    /// Area of a section of width `w`.
    pub fn area(self, w: f64) -> f64 {
        self.k() * w * w
    }

    /// Whether the point (`x`, `y`), in the monument's own frame, lies inside a section of width
    /// `w` centred on the origin.
    pub fn contains(self, w: f64, x: f64, y: f64) -> bool {
        let h = w / 2.0;
        match self {
            Shape::Square => x.abs() <= h && y.abs() <= h,
            Shape::Circle => x * x + y * y <= h * h,
            Shape::Octagon => {
                let (ax, ay) = (x.abs(), y.abs());
                ax <= h && ay <= h && (ax + ay) <= h * std::f64::consts::SQRT_2
            }
        }
    }
}

/// One tier: a prism or frustum with a linear taper between bottom and top.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tier {
    /// Cross-section shape.
    pub shape: Shape,
    /// Height of the tier's bottom above the monument's base, metres.
    pub from_m: f64,
    /// Height of the tier's top, metres.
    pub to_m: f64,
    /// Width at the bottom, metres.
    pub width_bottom_m: f64,
    /// Width at the top, metres.
    pub width_top_m: f64,
}

impl Tier {
    /// Height of the tier.
    pub fn height(&self) -> f64 {
        self.to_m - self.from_m
    }

    /// Width at height `z` (linear between bottom and top).
    pub fn width_at(&self, z: f64) -> f64 {
        let h = self.height();
        if h <= 0.0 {
            return self.width_bottom_m;
        }
        let t = ((z - self.from_m) / h).clamp(0.0, 1.0);
        self.width_bottom_m + (self.width_top_m - self.width_bottom_m) * t
    }

    /// Exact volume: `k·h·(w0² + w0·w1 + w1²)/3`.
    pub fn volume(&self) -> f64 {
        let (w0, w1) = (self.width_bottom_m, self.width_top_m);
        self.shape.k() * self.height() * (w0 * w0 + w0 * w1 + w1 * w1) / 3.0
    }

    /// Exact volume of the part of the tier between heights `a` and `b` (clamped to the tier).
    pub fn volume_between(&self, a: f64, b: f64) -> f64 {
        let (a, b) = (a.max(self.from_m), b.min(self.to_m));
        if b <= a {
            return 0.0;
        }
        Tier {
            from_m: a,
            to_m: b,
            width_bottom_m: self.width_at(a),
            width_top_m: self.width_at(b),
            ..*self
        }
        .volume()
    }
}

/// The intact monument.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Profile {
    /// A name for reports.
    pub name: String,
    /// Tiers from the bottom up, stacked without overlap.
    #[serde(rename = "tier")]
    pub tiers: Vec<Tier>,
}

/// The TOML document, before validation: tiers, or an image.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ProfileFile {
    name: Option<String>,
    #[serde(default)]
    gap_ok: bool,
    #[serde(default)]
    tier: Vec<Tier>,
    image: Option<image::ImageSpec>,
}

impl Profile {
    /// Reads and validates a profile file. Image paths are relative to the file.
    pub fn load(path: &Path) -> Result<Profile> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let dir = path
            .parent()
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        Profile::parse(&text, path, &dir)
    }

    /// Parses a profile from TOML `text`; `path` names it in errors, `dir` resolves image paths.
    pub fn parse(text: &str, path: &Path, dir: &Path) -> Result<Profile> {
        let file: ProfileFile = toml::from_str(text).map_err(|e| {
            Error::malformed(path, format!("bad profile: {}", flat(&e.to_string())))
        })?;
        let name = file.name.unwrap_or_else(|| "unnamed".into());
        let tiers = match (file.image, file.tier.is_empty()) {
            (Some(_), false) => {
                return Err(Error::malformed(
                    path,
                    "a profile has either [[tier]] tables or an [image], not both",
                ))
            }
            (Some(img), true) => image::tiers_from_image(&img, path, dir)?,
            (None, false) => file.tier,
            (None, true) => {
                return Err(Error::malformed(
                    path,
                    "the profile has no [[tier]] and no [image]",
                ))
            }
        };
        let p = Profile { name, tiers };
        p.validate(path, file.gap_ok)?;
        Ok(p)
    }

    fn validate(&self, path: &Path, gap_ok: bool) -> Result<()> {
        let bad =
            |i: usize, msg: String| Err(Error::malformed(path, format!("tier {}: {msg}", i + 1)));
        for (i, t) in self.tiers.iter().enumerate() {
            let nums = [t.from_m, t.to_m, t.width_bottom_m, t.width_top_m];
            if nums.iter().any(|v| !v.is_finite()) {
                return bad(i, "heights and widths must be finite numbers".into());
            }
            if t.width_bottom_m < 0.0 || t.width_top_m < 0.0 {
                return bad(
                    i,
                    format!(
                        "negative width ({} m, {} m)",
                        t.width_bottom_m, t.width_top_m
                    ),
                );
            }
            if t.to_m <= t.from_m {
                return bad(
                    i,
                    format!("to_m ({}) must be above from_m ({})", t.to_m, t.from_m),
                );
            }
            if i == 0 && t.from_m < 0.0 {
                return bad(i, format!("from_m ({}) is below the base (0)", t.from_m));
            }
            if i > 0 {
                let prev = &self.tiers[i - 1];
                if t.from_m < prev.to_m - 1e-9 {
                    return bad(
                        i,
                        format!(
                            "overlaps tier {} (starts at {} m, below its top at {} m)",
                            i, t.from_m, prev.to_m
                        ),
                    );
                }
                if t.from_m > prev.to_m + 1e-9 && !gap_ok {
                    return bad(i, format!("leaves a gap above tier {} ({} m to {} m); set gap_ok = true if intended", i, prev.to_m, t.from_m));
                }
            }
        }
        if self.tiers.iter().map(Tier::volume).sum::<f64>() <= 0.0 {
            return Err(Error::malformed(path, "the profile encloses no volume"));
        }
        Ok(())
    }

    /// Exact intact volume, m³.
    pub fn volume(&self) -> f64 {
        self.tiers.iter().map(Tier::volume).sum()
    }

    /// Height of the top of the highest tier.
    pub fn height(&self) -> f64 {
        self.tiers.last().map_or(0.0, |t| t.to_m)
    }

    /// The tier whose height range holds `z` (the lower one at a shared boundary), if any.
    pub fn tier_at(&self, z: f64) -> Option<&Tier> {
        self.tiers.iter().find(|t| z >= t.from_m && z <= t.to_m)
    }

    /// Shape and width of the section at height `z`, if the monument exists there.
    pub fn section_at(&self, z: f64) -> Option<(Shape, f64)> {
        self.tier_at(z).map(|t| (t.shape, t.width_at(z)))
    }

    /// Widest section anywhere, metres (the footprint's bound).
    pub fn max_width(&self) -> f64 {
        self.tiers
            .iter()
            .map(|t| t.width_bottom_m.max(t.width_top_m))
            .fold(0.0, f64::max)
    }

    /// The profile as TOML, in the tier form.
    pub fn to_toml(&self) -> String {
        let mut s = format!("name = {}\n", toml_string(&self.name));
        for t in &self.tiers {
            let shape = match t.shape {
                Shape::Square => "square",
                Shape::Circle => "circle",
                Shape::Octagon => "octagon",
            };
            s += &format!(
                "\n[[tier]]\nshape = \"{shape}\"\nfrom_m = {:?}\nto_m = {:?}\nwidth_bottom_m = {:?}\nwidth_top_m = {:?}\n",
                t.from_m, t.to_m, t.width_bottom_m, t.width_top_m
            );
        }
        s
    }
}

fn toml_string(s: &str) -> String {
    serde_json::to_string(s).expect("invariant: a string serialises")
}

fn flat(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

pub use image::render_elevation;
