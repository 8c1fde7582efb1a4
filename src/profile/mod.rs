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

/// Most tiers of a profile.
pub const MAX_TIERS: usize = 10_000;
/// Largest height or width of a tier (a monument of 100 m in millimetres fits).
pub const MAX_EXTENT: f64 = 1e6;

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
        crate::io::guard::note_input(path);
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
        if self.tiers.len() > MAX_TIERS {
            return Err(Error::malformed(
                path,
                format!(
                    "{} tiers; at most {MAX_TIERS} (every slab of a run looks through them): merge tiers, or draw the elevation at a coarser scale",
                    self.tiers.len()
                ),
            ));
        }
        for (i, t) in self.tiers.iter().enumerate() {
            let nums = [t.from_m, t.to_m, t.width_bottom_m, t.width_top_m];
            if nums.iter().any(|v| !v.is_finite()) {
                return bad(i, "heights and widths must be finite numbers".into());
            }
            if let Some(v) = nums.iter().find(|v| v.abs() > MAX_EXTENT) {
                return bad(
                    i,
                    format!(
                        "{} is beyond {}: heights and widths are the monument's, in the cloud's units",
                        crate::limits::num(*v),
                        crate::limits::num(MAX_EXTENT)
                    ),
                );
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

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Profile> {
        Profile::parse(text, Path::new("p.toml"), Path::new("."))
    }

    #[test]
    fn frustum_volumes_match_hand_computed_values() {
        let t = |shape, w0: f64, w1: f64, h: f64| Tier {
            shape,
            from_m: 0.0,
            to_m: h,
            width_bottom_m: w0,
            width_top_m: w1,
        };
        // Prism 18 × 18 × 3.
        assert!((t(Shape::Square, 18.0, 18.0, 3.0).volume() - 972.0).abs() < 1e-9);
        // Square frustum 10 → 8, 9 high: 9·(100 + 80 + 64)/3 = 732.
        assert!((t(Shape::Square, 10.0, 8.0, 9.0).volume() - 732.0).abs() < 1e-9);
        // Cone of base diameter 6, height 12: π·3²·12/3 = 36π.
        assert!(
            (t(Shape::Circle, 6.0, 0.0, 12.0).volume() - 36.0 * std::f64::consts::PI).abs() < 1e-9
        );
        // Octagon prism across flats 2, height 1: area 2(√2−1)·4 = 8(√2−1).
        assert!(
            (t(Shape::Octagon, 2.0, 2.0, 1.0).volume() - 8.0 * (2f64.sqrt() - 1.0)).abs() < 1e-12
        );
        // Cylinder: π r² h.
        assert!(
            (t(Shape::Circle, 4.0, 4.0, 5.0).volume() - std::f64::consts::PI * 4.0 * 5.0).abs()
                < 1e-9
        );
        // A part of a frustum plus the rest is the whole.
        let f = t(Shape::Square, 10.0, 2.0, 6.0);
        assert!(
            (f.volume_between(0.0, 2.5) + f.volume_between(2.5, 6.0) - f.volume()).abs() < 1e-9
        );
    }

    #[test]
    fn octagon_area_matches_its_membership_test() {
        // Count a fine grid of the octagon's square and compare with k·w².
        let (w, n) = (2.0, 2000);
        let inside = (0..n * n)
            .filter(|i| {
                let x = -1.0 + 2.0 * ((i % n) as f64 + 0.5) / n as f64;
                let y = -1.0 + 2.0 * ((i / n) as f64 + 0.5) / n as f64;
                Shape::Octagon.contains(w, x, y)
            })
            .count() as f64;
        let area = 4.0 * inside / (n * n) as f64;
        assert!((area - Shape::Octagon.area(w)).abs() < 2e-3, "{area}");
    }

    #[test]
    fn the_issue_example_parses() {
        let p = parse(
            r#"name = "Sula Ma Ni (example)"
[[tier]]
shape = "square"
from_m = 0.0
to_m = 3.0
width_bottom_m = 18.0
width_top_m = 18.0
[[tier]]
shape = "circle"
from_m = 12.0
to_m = 24.0
width_bottom_m = 6.0
width_top_m = 0.0
gap_ok = true
"#,
        );
        // `gap_ok` sits inside the last [[tier]] table there, which is not where it belongs.
        assert!(p.unwrap_err().to_string().contains("gap_ok"));
        let p = parse(
            "name = \"x\"\ngap_ok = true\n[[tier]]\nshape = \"square\"\nfrom_m = 0.0\nto_m = 3.0\nwidth_bottom_m = 18.0\nwidth_top_m = 18.0\n[[tier]]\nshape = \"circle\"\nfrom_m = 12.0\nto_m = 24.0\nwidth_bottom_m = 6.0\nwidth_top_m = 0.0\n",
        )
        .unwrap();
        assert!((p.volume() - (972.0 + 36.0 * std::f64::consts::PI)).abs() < 1e-9);
        assert_eq!(p.height(), 24.0);
        assert_eq!(p.section_at(13.0), Some((Shape::Circle, 5.5)));
        assert_eq!(p.section_at(6.0), None);
    }

    #[test]
    fn bad_profiles_are_explained() {
        let tier = |shape: &str, a: f64, b: f64, w0: f64, w1: f64| {
            format!("[[tier]]\nshape = \"{shape}\"\nfrom_m = {a:?}\nto_m = {b:?}\nwidth_bottom_m = {w0:?}\nwidth_top_m = {w1:?}\n")
        };
        for (text, msg) in [
            (tier("hexagon", 0.0, 1.0, 1.0, 1.0), "hexagon"),
            (tier("square", 0.0, 1.0, -1.0, 1.0), "negative width"),
            (
                tier("square", 0.0, 2.0, 1.0, 1.0) + &tier("circle", 1.0, 3.0, 1.0, 1.0),
                "overlaps tier 1",
            ),
            (
                tier("square", 0.0, 1.0, 1.0, 1.0) + &tier("circle", 2.0, 3.0, 1.0, 1.0),
                "leaves a gap",
            ),
            (tier("square", 2.0, 1.0, 1.0, 1.0), "must be above from_m"),
            (String::from("name = \"empty\"\n"), "no [[tier]]"),
            (
                tier("square", 0.0, 1.0, 1.0, 1.0) + "colour = 3\n",
                "colour",
            ),
        ] {
            let err = parse(&text).unwrap_err().to_string();
            assert!(
                err.contains(msg) && err.starts_with("p.toml: "),
                "{msg}: {err}"
            );
        }
    }

    #[test]
    fn toml_round_trip() {
        let p = crate::synth::example_profile();
        let back = parse(&p.to_toml()).unwrap();
        assert_eq!(back, p);
    }

    #[test]
    fn elevation_drawing_gives_the_profile_volume() {
        let p = crate::synth::example_profile();
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("e.png"), render_elevation(&p, 40.0, 12)).unwrap();
        let text = "name = \"drawn\"\n[image]\npath = \"e.png\"\nheight_m = 24.0\nsections = [ { to_m = 7.5, shape = \"square\" }, { to_m = 9.0, shape = \"octagon\" }, { to_m = 24.0, shape = \"circle\" } ]\n";
        let drawn = Profile::parse(text, &dir.path().join("p.toml"), dir.path()).unwrap();
        let (got, want) = (drawn.volume(), p.volume());
        eprintln!(
            "elevation drawing: {got} m³ vs profile {want} m³ ({:+.3} %)",
            100.0 * (got - want) / want
        );
        assert!(
            (got - want).abs() / want < 0.01,
            "drawing {got} vs profile {want}"
        );
        assert!((drawn.height() - 24.0).abs() < 1e-9);
    }

    #[test]
    fn drawing_without_silhouette_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        // An all-white image.
        let mut png_bytes = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut png_bytes, 10, 10);
            enc.set_color(png::ColorType::Grayscale);
            let mut w = enc.write_header().unwrap();
            w.write_image_data(&[255u8; 100]).unwrap();
        }
        std::fs::write(dir.path().join("white.png"), png_bytes).unwrap();
        let text = "[image]\npath = \"white.png\"\nheight_m = 10.0\nsections = [ { to_m = 10.0, shape = \"square\" } ]\n";
        let err = Profile::parse(text, &dir.path().join("p.toml"), dir.path())
            .unwrap_err()
            .to_string();
        assert!(err.contains("no dark silhouette"), "{err}");
        let text = "[image]\npath = \"missing.png\"\nheight_m = 10.0\nsections = [ { to_m = 10.0, shape = \"square\" } ]\n";
        let err = Profile::parse(text, &dir.path().join("p.toml"), dir.path())
            .unwrap_err()
            .to_string();
        assert!(err.contains("missing.png"), "{err}");
        let text = "[image]\npath = \"white.png\"\nheight_m = 10.0\nsections = [ { to_m = 5.0, shape = \"square\" } ]\n";
        let err = Profile::parse(text, &dir.path().join("p.toml"), dir.path())
            .unwrap_err()
            .to_string();
        assert!(err.contains("sections end at 5"), "{err}");
    }
}
