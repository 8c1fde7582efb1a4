//! Damage as the 2016 Bagan earthquake left it: a spire broken off at a height, a corner of a
//! terrace fallen away, a wedge missing from the bell; several at once. Each kind is a region of
//! the monument's own frame (u, v along the tier faces, z up from the base) that is removed, with
//! its removed volume computed exactly and its fracture faces known, so a drone-like sampling can
//! put points on them.
//!
//! Spec strings (`--damage`, repeatable; tiers count from 1 at the bottom):
//!
//! ```text
//! spire:H            everything above height H metres is gone (or spire:70% of the height)
//! corner:T:D[:Q]     the corner of square tier T is gone, D metres deep along both faces, through
//!                    the tier's full height; Q = 1..4 picks the quadrant (+u+v, −u+v, −u−v, +u−v)
//! wedge:T:A[:B[:Z]]  a sector of A degrees, centred on azimuth B (degrees from +u, default 0), is
//!                    gone from circle tier T, from height Z (default the tier's bottom) to its top,
//!                    outside the footprint of the tier above (which it must not undercut)
//! ```

use crate::profile::{Profile, Shape};

/// One parsed damage.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Damage {
    /// Everything above `at_m` is gone.
    Spire {
        /// Break height above the base.
        at_m: f64,
    },
    /// A corner of a square tier.
    Corner {
        /// Tier number, 1 at the bottom.
        tier: usize,
        /// Depth along both faces.
        depth_m: f64,
        /// Quadrant 0..4.
        quadrant: u8,
    },
    /// A sector of a circular tier.
    Wedge {
        /// Tier number, 1 at the bottom.
        tier: usize,
        /// Opening angle.
        degrees: f64,
        /// Direction of the sector's middle, degrees from +u.
        azimuth_deg: f64,
        /// Height the sector starts at.
        from_m: f64,
    },
}

/// The ground under the monument, in its frame: z = slope · (u, v), lowest at `z_low` under the
/// footprint. A removed region on the bottom tier reaches down to it: what fell away is the
/// masonry above the real ground.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Ground {
    pub(crate) slope: [f64; 2],
    pub(crate) z_low: f64,
}

impl Ground {
    pub(crate) fn at(&self, u: f64, v: f64) -> f64 {
        self.slope[0] * u + self.slope[1] * v
    }
}

/// A removed region, resolved against the profile.
#[derive(Debug, Clone)]
pub(crate) enum Region {
    /// z > z0.
    Above { z0: f64 },
    /// In quadrant frame (u', v'): u' > c and v' > c, z0 < z ≤ z1 (above the ground instead of
    /// z0 when `floor` is set: the region reaches down to it).
    Corner {
        z0: f64,
        z1: f64,
        c: f64,
        rot: f64,
        half_width: f64,
        tier: usize,
        floor: Option<Ground>,
    },
    /// r > r_in, |angle − mid| < half, z0 < z ≤ z1 (or above the ground, as for corners).
    Wedge {
        z0: f64,
        z1: f64,
        r_in: f64,
        r_out: f64,
        mid: f64,
        half: f64,
        tier: usize,
        floor: Option<Ground>,
    },
}

/// A fracture face: a parallelogram `origin + s·e1 + t·e2` (s, t in [0, 1]) whose `normal`
/// points into the removed region, or a cylinder/sector given in polar form.
#[derive(Debug, Clone)]
pub(crate) enum Face {
    Plane {
        origin: [f64; 3],
        e1: [f64; 3],
        e2: [f64; 3],
        normal: [f64; 3],
    },
    /// r = radius, angles a0..a1, z0..z1; normal outward (+r).
    Cylinder {
        radius: f64,
        a0: f64,
        a1: f64,
        z0: f64,
        z1: f64,
    },
    /// z = z, r in r0..r1, angles a0..a1; normal +z.
    Sector {
        z: f64,
        r0: f64,
        r1: f64,
        a0: f64,
        a1: f64,
    },
}

impl Face {
    /// Area of the sampling domain (the face's bounding area).
    pub(crate) fn area(&self) -> f64 {
        match self {
            Face::Plane { e1, e2, .. } => norm(cross(*e1, *e2)),
            Face::Cylinder {
                radius,
                a0,
                a1,
                z0,
                z1,
            } => radius * (a1 - a0) * (z1 - z0),
            Face::Sector { r0, r1, a0, a1, .. } => 0.5 * (a1 - a0) * (r1 * r1 - r0 * r0),
        }
    }
}

/// Parses one `--damage` spec against the profile.
pub fn parse(spec: &str, profile: &Profile) -> Result<Damage, String> {
    let parts: Vec<&str> = spec.split(':').map(str::trim).collect();
    let num = |i: usize, what: &str| -> Result<f64, String> {
        let s = parts
            .get(i)
            .ok_or_else(|| format!("--damage '{spec}': missing {what}"))?;
        s.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("--damage '{spec}': {what} '{s}' is not a number"))
    };
    let tier = |i: usize| -> Result<usize, String> {
        let t = num(i, "tier number")?;
        let n = profile.tiers.len();
        if t.fract() != 0.0 || t < 1.0 || t > n as f64 {
            return Err(format!("--damage '{spec}': tier must be 1..{n}, not {t}"));
        }
        Ok(t as usize - 1)
    };
    let d = match parts[0] {
        "spire" => {
            let s = parts
                .get(1)
                .ok_or_else(|| format!("--damage '{spec}': missing height"))?;
            let at_m = match s.strip_suffix('%') {
                Some(p) => {
                    let p: f64 = p
                        .parse()
                        .map_err(|_| format!("--damage '{spec}': bad percentage"))?;
                    profile.height() * p / 100.0
                }
                None => num(1, "height")?,
            };
            if !(at_m > 0.0 && at_m < profile.height()) {
                return Err(format!(
                    "--damage '{spec}': the break must be between 0 and the top ({} m)",
                    profile.height()
                ));
            }
            Damage::Spire { at_m }
        }
        "corner" => {
            let t = tier(1)?;
            if profile.tiers[t].shape != Shape::Square {
                return Err(format!(
                    "--damage '{spec}': corners are for square tiers; tier {} is not",
                    t + 1
                ));
            }
            let depth_m = num(2, "depth")?;
            let q = if parts.len() > 3 {
                num(3, "quadrant")?
            } else {
                1.0
            };
            if !(1.0..=4.0).contains(&q) || q.fract() != 0.0 {
                return Err(format!("--damage '{spec}': quadrant must be 1, 2, 3 or 4"));
            }
            Damage::Corner {
                tier: t + 1,
                depth_m,
                quadrant: q as u8 - 1,
            }
        }
        "wedge" => {
            let t = tier(1)?;
            let tr = &profile.tiers[t];
            if tr.shape != Shape::Circle {
                return Err(format!(
                    "--damage '{spec}': wedges are for circle tiers; tier {} is not",
                    t + 1
                ));
            }
            let degrees = num(2, "angle")?;
            if !(degrees > 0.0 && degrees < 360.0) {
                return Err(format!(
                    "--damage '{spec}': the angle must be between 0 and 360 degrees"
                ));
            }
            let azimuth_deg = if parts.len() > 3 {
                num(3, "azimuth")?
            } else {
                0.0
            };
            let from_m = if parts.len() > 4 {
                num(4, "start height")?
            } else {
                tr.from_m
            };
            if !(from_m >= tr.from_m && from_m < tr.to_m) {
                return Err(format!(
                    "--damage '{spec}': the start height must lie in tier {} ({} to {} m)",
                    t + 1,
                    tr.from_m,
                    tr.to_m
                ));
            }
            Damage::Wedge {
                tier: t + 1,
                degrees,
                azimuth_deg,
                from_m,
            }
        }
        other => {
            return Err(format!(
                "--damage '{spec}': unknown kind '{other}' (spire, corner or wedge)"
            ))
        }
    };
    Ok(d)
}

/// The stream of a scene's seed that `--damage random` is drawn from.
const STREAM_RANDOM: u64 = u64::MAX - 20;

/// `--damage random`: a mix of a spire break, a corner of a square tier and a wedge of a circle
/// tier that `profile` can take, drawn from `seed`, removing at most 30 % of the volume (on level
/// ground; a bottom-tier corner on tilted ground differs by a little). One seed in six is intact
/// (the empty spec). Returns the spec, which `parse` reads back.
pub fn random_spec(seed: u64, profile: &Profile) -> String {
    let mut rng = crate::rng::Rng::new(seed, STREAM_RANDOM);
    if rng.f64() < 1.0 / 6.0 {
        return String::new();
    }
    let intact = profile.volume();
    let above = |z: f64| -> f64 {
        profile
            .tiers
            .iter()
            .map(|t| t.volume_between(z, t.to_m))
            .sum()
    };
    for _ in 0..64 {
        let mut specs = Vec::new();
        let mut top = profile.height();
        if rng.f64() < 0.7 {
            // The height above which a share of 0.5–26 % of the volume stands, by bisection.
            let want = intact * rng.range(0.005, 0.26);
            let (mut lo, mut hi) = (0.0, profile.height());
            for _ in 0..60 {
                let mid = (lo + hi) / 2.0;
                if above(mid) > want {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            top = (hi * 1000.0).floor() / 1000.0;
            specs.push(format!("spire:{top:.3}"));
        }
        // Tiers wholly below the break that can take a corner (and how deep) or a wedge.
        let contiguous_above = |i: usize| {
            profile
                .tiers
                .get(i + 1)
                .filter(|u| u.from_m <= profile.tiers[i].to_m + 1e-9)
        };
        let corners: Vec<(usize, f64)> = (0..profile.tiers.len())
            .filter(|&i| profile.tiers[i].shape == Shape::Square && profile.tiers[i].to_m <= top)
            .filter_map(|i| {
                let t = &profile.tiers[i];
                let half = t.width_bottom_m.min(t.width_top_m) / 2.0;
                let room =
                    half - contiguous_above(i).map_or(half * 0.4, |u| u.width_bottom_m / 2.0);
                (room > 0.3).then_some((i, room))
            })
            .collect();
        let wedges: Vec<usize> = (0..profile.tiers.len())
            .filter(|&i| profile.tiers[i].shape == Shape::Circle && profile.tiers[i].to_m <= top)
            .filter(|&i| {
                let r_in = contiguous_above(i).map_or(0.0, |u| u.width_bottom_m / 2.0);
                r_in < 0.85 * profile.tiers[i].width_bottom_m / 2.0
            })
            .collect();
        let pick =
            |rng: &mut crate::rng::Rng, n: usize| ((rng.f64() * n as f64) as usize).min(n - 1);
        if !corners.is_empty() && rng.f64() < 0.6 {
            let (i, room) = corners[pick(&mut rng, corners.len())];
            let depth = (rng.range(0.25, 0.85) * room * 100.0).floor() / 100.0;
            let q = 1 + pick(&mut rng, 4);
            specs.push(format!("corner:{}:{depth:.2}:{q}", i + 1));
        }
        if !wedges.is_empty() && rng.f64() < 0.5 {
            let i = wedges[pick(&mut rng, wedges.len())];
            let degrees = rng.range(30.0, 150.0).round();
            let azimuth = rng.range(0.0, 360.0).round();
            specs.push(format!("wedge:{}:{degrees}:{azimuth}", i + 1));
        }
        if specs.is_empty() {
            continue;
        }
        let spec = specs.join(",");
        let removed = specs
            .iter()
            .map(|s| parse(s, profile))
            .collect::<Result<Vec<_>, _>>()
            .and_then(|d| regions(&d, profile, Ground::default()))
            .map(|r| removed_volume_by_tier(&r, profile).iter().sum::<f64>());
        if removed.is_ok_and(|v| v > 0.0 && v <= 0.3 * intact) {
            return spec;
        }
    }
    String::new()
}

/// The damage of a mosaic's pagoda site, drawn from its seed: every fourth site intact, the
/// others a spire broken at 20–60 % of the height and a corner (1.5–1.9 m) of the first or
/// second terrace, of the kinds `zedi run` is tested on.
pub fn site_spec(seed: u64) -> String {
    let mut s = crate::rng::Rng::from_state(seed);
    if seed.is_multiple_of(4) {
        return String::new();
    }
    let spire = 20 + s.next_u64() % 41;
    let tier = 1 + s.next_u64() % 2;
    let depth = 1.5 + (s.next_u64() % 5) as f64 / 10.0;
    let quadrant = 1 + s.next_u64() % 4;
    format!("spire:{spire}%,corner:{tier}:{depth:.1}:{quadrant}")
}

/// Resolves damages into regions and checks that they are physically possible: a removed region
/// must not undercut the tier above, and one tier takes at most one corner or wedge.
pub(crate) fn regions(
    damages: &[Damage],
    profile: &Profile,
    ground: Ground,
) -> Result<Vec<Region>, String> {
    let mut used = vec![false; profile.tiers.len()];
    let mut out = Vec::new();
    for d in damages {
        match *d {
            Damage::Spire { at_m } => out.push(Region::Above { z0: at_m }),
            Damage::Corner {
                tier,
                depth_m,
                quadrant,
            } => {
                let tier = tier - 1;
                let t = &profile.tiers[tier];
                let half_width = t.width_bottom_m.max(t.width_top_m) / 2.0;
                let c = t.width_bottom_m.min(t.width_top_m) / 2.0 - depth_m;
                if !(depth_m > 0.0 && c > 0.0) {
                    return Err(format!(
                        "corner of tier {}: depth must be between 0 and half the tier's width",
                        tier + 1
                    ));
                }
                if let Some(above) = profile.tiers.get(tier + 1) {
                    if above.from_m <= t.to_m + 1e-9 && above.width_bottom_m / 2.0 > c {
                        return Err(format!(
                            "corner of tier {}: {depth_m} m deep would undercut tier {}",
                            tier + 1,
                            tier + 2
                        ));
                    }
                }
                if std::mem::replace(&mut used[tier], true) {
                    return Err(format!("tier {} has two corner or wedge damages", tier + 1));
                }
                let rot = f64::from(quadrant) * std::f64::consts::FRAC_PI_2;
                out.push(Region::Corner {
                    z0: t.from_m,
                    z1: t.to_m,
                    c,
                    rot,
                    half_width,
                    tier,
                    floor: (tier == 0).then_some(ground),
                });
            }
            Damage::Wedge {
                tier,
                degrees,
                azimuth_deg,
                from_m,
            } => {
                let tier = tier - 1;
                let t = &profile.tiers[tier];
                let r_in = match profile.tiers.get(tier + 1) {
                    Some(above) if above.from_m <= t.to_m + 1e-9 => above.width_bottom_m / 2.0,
                    _ => 0.0,
                };
                let r_out = t.width_bottom_m.max(t.width_top_m) / 2.0;
                if r_in >= t.width_at(from_m) / 2.0 {
                    return Err(format!(
                        "wedge of tier {}: the tier above covers the whole section",
                        tier + 1
                    ));
                }
                if std::mem::replace(&mut used[tier], true) {
                    return Err(format!("tier {} has two corner or wedge damages", tier + 1));
                }
                out.push(Region::Wedge {
                    z0: from_m,
                    z1: t.to_m,
                    r_in,
                    r_out,
                    mid: azimuth_deg.to_radians(),
                    half: degrees.to_radians() / 2.0,
                    tier,
                    floor: (tier == 0 && from_m <= t.from_m).then_some(ground),
                });
            }
        }
    }
    Ok(out)
}

impl Region {
    /// Whether (u, v, z) is removed by this region.
    pub(crate) fn contains(&self, u: f64, v: f64, z: f64) -> bool {
        match *self {
            Region::Above { z0 } => z > z0,
            Region::Corner {
                z0,
                z1,
                c,
                rot,
                floor,
                ..
            } => {
                let (a, b) = rotate(u, v, -rot);
                z > bottom(floor, z0, u, v) && z <= z1 && a > c && b > c
            }
            Region::Wedge {
                z0,
                z1,
                r_in,
                mid,
                half,
                floor,
                ..
            } => {
                z > bottom(floor, z0, u, v)
                    && z <= z1
                    && u * u + v * v > r_in * r_in
                    && angle_diff(v.atan2(u), mid).abs() < half
            }
        }
    }

    /// Removed area of the intact section at height `z` (of the tier this region is on).
    fn area_at(&self, profile: &Profile, z: f64) -> f64 {
        let Some((shape, w)) = profile.section_at(z) else {
            return 0.0;
        };
        match *self {
            Region::Above { z0 } => {
                if z > z0 {
                    shape.area(w)
                } else {
                    0.0
                }
            }
            Region::Corner { z0, z1, c, .. } => {
                if z > z0 && z <= z1 {
                    (w / 2.0 - c).max(0.0).powi(2)
                } else {
                    0.0
                }
            }
            Region::Wedge {
                z0, z1, r_in, half, ..
            } => {
                let r = w / 2.0;
                if z > z0 && z <= z1 && r > r_in {
                    half * (r * r - r_in * r_in)
                } else {
                    0.0
                }
            }
        }
    }

    /// The fracture faces this region leaves, with normals pointing into it.
    pub(crate) fn faces(&self, profile: &Profile) -> Vec<Face> {
        match *self {
            Region::Above { z0 } => {
                let m = profile.max_width() / 2.0;
                vec![Face::Plane {
                    origin: [-m, -m, z0],
                    e1: [2.0 * m, 0.0, 0.0],
                    e2: [0.0, 2.0 * m, 0.0],
                    normal: [0.0, 0.0, 1.0],
                }]
            }
            Region::Corner {
                z0,
                z1,
                c,
                rot,
                half_width,
                floor,
                ..
            } => {
                let r = |a: f64, b: f64, z: f64| {
                    let (x, y) = rotate(a, b, rot);
                    [x, y, z]
                };
                let span = half_width - c;
                // Down to the lowest ground when the region reaches it: no floor face then.
                let z0 = floor.map_or(z0, |g| g.z_low.min(z0));
                let mut faces = vec![
                    Face::Plane {
                        origin: r(c, c, z0),
                        e1: r(0.0, span, 0.0),
                        e2: [0.0, 0.0, z1 - z0],
                        normal: r(1.0, 0.0, 0.0),
                    },
                    Face::Plane {
                        origin: r(c, c, z0),
                        e1: r(span, 0.0, 0.0),
                        e2: [0.0, 0.0, z1 - z0],
                        normal: r(0.0, 1.0, 0.0),
                    },
                ];
                if floor.is_none() {
                    faces.push(Face::Plane {
                        origin: r(c, c, z0),
                        e1: r(span, 0.0, 0.0),
                        e2: r(0.0, span, 0.0),
                        normal: [0.0, 0.0, 1.0],
                    });
                }
                faces
            }
            Region::Wedge {
                z0,
                z1,
                r_in,
                r_out,
                mid,
                half,
                floor,
                ..
            } => {
                let (a0, a1) = (mid - half, mid + half);
                let floor_z = z0;
                let z0 = floor.map_or(z0, |g| g.z_low.min(z0));
                let radial = |a: f64, normal: [f64; 3]| Face::Plane {
                    origin: [r_in * a.cos(), r_in * a.sin(), z0],
                    e1: [(r_out - r_in) * a.cos(), (r_out - r_in) * a.sin(), 0.0],
                    e2: [0.0, 0.0, z1 - z0],
                    normal,
                };
                let mut f = vec![
                    radial(a0, [-a0.sin(), a0.cos(), 0.0]),
                    radial(a1, [a1.sin(), -a1.cos(), 0.0]),
                ];
                if floor.is_none() {
                    f.push(Face::Sector {
                        z: floor_z,
                        r0: r_in,
                        r1: r_out,
                        a0,
                        a1,
                    });
                }
                if r_in > 0.0 {
                    f.push(Face::Cylinder {
                        radius: r_in,
                        a0,
                        a1,
                        z0,
                        z1,
                    });
                }
                f
            }
        }
    }

    fn tier(&self) -> Option<usize> {
        match *self {
            Region::Above { .. } => None,
            Region::Corner { tier, .. } | Region::Wedge { tier, .. } => Some(tier),
        }
    }

    /// Heights where this region's removed area stops being one polynomial.
    fn breaks(&self, profile: &Profile) -> Vec<f64> {
        let t = self.tier().map(|i| profile.tiers[i]);
        let kink = |radius: f64| {
            // Where the tier's half width crosses `radius` (width is linear in z).
            let t = t?;
            let (h0, h1) = (t.width_bottom_m / 2.0, t.width_top_m / 2.0);
            ((h0 - radius) * (h1 - radius) < 0.0)
                .then(|| t.from_m + (radius - h0) / (h1 - h0) * t.height())
        };
        match *self {
            Region::Above { z0 } => vec![z0],
            Region::Corner { z0, z1, c, .. } => [Some(z0), Some(z1), kink(c)]
                .into_iter()
                .flatten()
                .collect(),
            Region::Wedge { z0, z1, r_in, .. } => [Some(z0), Some(z1), kink(r_in)]
                .into_iter()
                .flatten()
                .collect(),
        }
    }
}

/// The lower bound of a region: the ground when it reaches down to it, else its start height.
fn bottom(floor: Option<Ground>, z0: f64, u: f64, v: f64) -> f64 {
    floor.map_or(z0, |g| g.at(u, v))
}

impl Region {
    /// For a region that reaches the ground: ∫∫ (0 − ground) over its footprint, the volume it
    /// removes below height 0 (negative where the ground is above 0). The footprint is constant
    /// (the bottom tier is a prism whenever the ground is tilted), so this is −area · ground at
    /// the footprint's centroid, exactly.
    fn below_zero_volume(&self) -> f64 {
        match *self {
            Region::Corner {
                c,
                rot,
                half_width,
                floor: Some(g),
                ..
            } => {
                let side = (half_width - c).max(0.0);
                let m = (c + half_width) / 2.0;
                let (u, v) = rotate(m, m, rot);
                -side * side * g.at(u, v)
            }
            Region::Wedge {
                r_in,
                r_out,
                mid,
                half,
                floor: Some(g),
                ..
            } => {
                let area = half * (r_out * r_out - r_in * r_in);
                let r = 2.0 / 3.0 * (r_out.powi(3) - r_in.powi(3)) / (r_out * r_out - r_in * r_in)
                    * half.sin()
                    / half;
                -area * g.at(r * mid.cos(), r * mid.sin())
            }
            _ => 0.0,
        }
    }
}

/// Exact volume removed by the union of `regions`, per tier. Within one tier the removed area is
/// the whole section above a spire break, else the one corner's or wedge's area: a polynomial of
/// degree ≤ 2 in z between break points, which 3-point Gauss–Legendre integrates exactly.
pub(crate) fn removed_volume_by_tier(regions: &[Region], profile: &Profile) -> Vec<f64> {
    let cut = regions
        .iter()
        .filter_map(|r| match r {
            Region::Above { z0 } => Some(*z0),
            _ => None,
        })
        .fold(f64::INFINITY, f64::min);
    profile
        .tiers
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let mine: Vec<&Region> = regions.iter().filter(|r| r.tier() == Some(i)).collect();
            let mut zs = vec![t.from_m, t.to_m];
            if cut > t.from_m && cut < t.to_m {
                zs.push(cut);
            }
            for r in &mine {
                zs.extend(
                    r.breaks(profile)
                        .into_iter()
                        .filter(|z| *z > t.from_m && *z < t.to_m),
                );
            }
            zs.sort_by(f64::total_cmp);
            zs.dedup();
            let area = |z: f64| {
                if z > cut {
                    t.shape.area(t.width_at(z))
                } else {
                    mine.iter().map(|r| r.area_at(profile, z)).sum()
                }
            };
            let above = zs
                .windows(2)
                .map(|w| gauss3(area, w[0], w[1]))
                .fold(0.0, |a, b| a + b);
            above
                + mine
                    .iter()
                    .map(|r| r.below_zero_volume())
                    .fold(0.0, |a, b| a + b)
        })
        .collect()
}

/// 3-point Gauss–Legendre quadrature on [a, b]: exact for polynomials up to degree 5.
fn gauss3(f: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    let (m, h) = ((a + b) / 2.0, (b - a) / 2.0);
    let x = (0.6f64).sqrt();
    h * (5.0 / 9.0 * f(m - h * x) + 8.0 / 9.0 * f(m) + 5.0 / 9.0 * f(m + h * x))
}

pub(crate) fn rotate(u: f64, v: f64, a: f64) -> (f64, f64) {
    let (s, c) = a.sin_cos();
    (c * u - s * v, s * u + c * v)
}

pub(crate) fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    if d > std::f64::consts::PI {
        d - std::f64::consts::TAU
    } else {
        d
    }
}

pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub(crate) fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use crate::synth::example_profile;
    use crate::synth::monument::intact_contains;

    /// Monte Carlo volume of intact ∧ removed, as an oracle independent of the quadrature.
    fn monte_carlo(profile: &Profile, regions: &[Region], n: usize) -> (f64, f64) {
        let mut rng = Rng::new(99, 0);
        let m = profile.max_width() / 2.0;
        let h = profile.height();
        let box_v = 4.0 * m * m * h;
        let hits = (0..n)
            .filter(|_| {
                let (u, v, z) = (rng.range(-m, m), rng.range(-m, m), rng.range(0.0, h));
                intact_contains(profile, u, v, z) && regions.iter().any(|r| r.contains(u, v, z))
            })
            .count() as f64;
        let p = hits / n as f64;
        (box_v * p, box_v * (p * (1.0 - p) / n as f64).sqrt())
    }

    #[test]
    fn removed_volumes_match_monte_carlo() {
        let profile = example_profile();
        for specs in [
            vec!["spire:60%"],
            vec!["corner:1:1.5:3"],
            vec!["wedge:5:120:30:11"],
            vec!["spire:12", "wedge:5:90"],
            vec!["spire:20", "corner:2:1.9:2", "wedge:5:100:200"],
        ] {
            let damages: Vec<Damage> = specs.iter().map(|s| parse(s, &profile).unwrap()).collect();
            let regions = regions(&damages, &profile, Ground::default()).unwrap();
            let exact: f64 = removed_volume_by_tier(&regions, &profile).iter().sum();
            let (mc, sd) = monte_carlo(&profile, &regions, 2_000_000);
            assert!(
                (exact - mc).abs() < 4.0 * sd + 1e-9,
                "{specs:?}: exact {exact} vs Monte Carlo {mc} ± {sd}"
            );
            assert!(exact > 0.0);
        }
    }

    #[test]
    fn random_damage_fits_every_family_within_30_percent() {
        use crate::synth::Family;
        let mut kinds = std::collections::BTreeSet::new();
        for f in Family::ALL {
            for seed in 0..30 {
                let profile = f.profile(seed);
                let spec = random_spec(seed, &profile);
                assert_eq!(spec, random_spec(seed, &profile), "deterministic");
                let damages: Vec<Damage> = spec
                    .split(',')
                    .filter(|s| !s.is_empty())
                    .map(|s| parse(s, &profile).unwrap())
                    .collect();
                let regions = regions(&damages, &profile, Ground::default()).unwrap();
                let exact: f64 = removed_volume_by_tier(&regions, &profile).iter().sum();
                assert!(exact <= 0.3 * profile.volume(), "{f:?} {seed}: {spec}");
                kinds.extend(
                    spec.split(',')
                        .filter_map(|s| s.split(':').next())
                        .map(String::from),
                );
                if seed % 10 == 1 && !regions.is_empty() {
                    // The exact volume on the family's shapes, against the Monte Carlo oracle.
                    let (mc, sd) = monte_carlo(&profile, &regions, 400_000);
                    assert!(
                        (exact - mc).abs() < 4.0 * sd + 1e-9,
                        "{f:?} {spec}: {exact} vs {mc} ± {sd}"
                    );
                }
            }
        }
        assert!(
            kinds.is_superset(&["corner", "spire", "wedge"].map(String::from).into()),
            "{kinds:?}"
        );
    }

    #[test]
    fn bottom_tier_damage_on_tilted_ground_counts_what_stood_above_the_ground() {
        let profile = example_profile();
        let ground = Ground {
            slope: [0.04, -0.03],
            z_low: -0.8,
        };
        for spec in [
            "corner:1:1.9:1",
            "corner:1:1.5:2",
            "corner:1:1.9:3",
            "corner:1:1.2:4",
        ] {
            let d = [parse(spec, &profile).unwrap()];
            let regions = regions(&d, &profile, ground).unwrap();
            let exact: f64 = removed_volume_by_tier(&regions, &profile).iter().sum();
            // Oracle: points of the monument above the ground that the region removes.
            let mut rng = Rng::new(7, 0);
            let (m, n) = (profile.max_width() / 2.0, 4_000_000);
            let (lo, hi) = (ground.z_low, 2.5);
            let hits = (0..n)
                .filter(|_| {
                    let (u, v, z) = (rng.range(-m, m), rng.range(-m, m), rng.range(lo, hi));
                    z >= ground.at(u, v)
                        && intact_contains(&profile, u, v, z)
                        && regions[0].contains(u, v, z)
                })
                .count() as f64;
            let box_v = 4.0 * m * m * (hi - lo);
            let p = hits / n as f64;
            let (mc, sd) = (box_v * p, box_v * (p * (1.0 - p) / n as f64).sqrt());
            assert!(
                (exact - mc).abs() < 4.0 * sd,
                "{spec}: exact {exact} vs Monte Carlo {mc} ± {sd}"
            );
            // And it differs from the level-ground figure: the slope matters.
            let level: f64 = removed_volume_by_tier(
                &super::regions(&d, &profile, Ground::default()).unwrap(),
                &profile,
            )
            .iter()
            .sum();
            assert!(
                (exact - level).abs() > 0.05,
                "{spec}: {exact} vs level {level}"
            );
        }
    }

    #[test]
    fn spire_removal_is_the_frustum_above_the_break() {
        let profile = example_profile();
        let regions = regions(
            &[parse("spire:15", &profile).unwrap()],
            &profile,
            Ground::default(),
        )
        .unwrap();
        let by_tier = removed_volume_by_tier(&regions, &profile);
        // Exactly the spire tier (15..24 m) is gone.
        assert!((by_tier[5] - profile.tiers[5].volume()).abs() < 1e-9);
        assert!(by_tier[..5].iter().all(|v| v.abs() < 1e-12));
        let cut = regions_of(&profile, "spire:19.5");
        let want = profile.tiers[5].volume_between(19.5, 24.0);
        assert!((removed_volume_by_tier(&cut, &profile)[5] - want).abs() < 1e-9);
    }

    fn regions_of(profile: &Profile, spec: &str) -> Vec<Region> {
        regions(&[parse(spec, profile).unwrap()], profile, Ground::default()).unwrap()
    }

    #[test]
    fn impossible_damage_is_refused() {
        let p = example_profile();
        for (spec, msg) in [
            ("spire:0", "between 0 and the top"),
            ("spire:30", "between 0 and the top"),
            ("corner:5:1", "square tiers"),
            ("corner:1:3", "undercut tier 2"),
            ("corner:9:1", "tier must be 1..6"),
            ("wedge:1:90", "circle tiers"),
            ("wedge:5:400", "between 0 and 360"),
            ("wedge:5:90:0:3", "start height must lie in tier 5"),
            ("crack:1", "unknown kind"),
            ("corner:1:x", "not a number"),
        ] {
            let err = parse(spec, &p)
                .and_then(|d| regions(&[d], &p, Ground::default()).map(|_| ()))
                .unwrap_err();
            assert!(err.contains(msg), "{spec}: {err}");
        }
        let two = [
            parse("corner:1:1", &p).unwrap(),
            parse("corner:1:1:3", &p).unwrap(),
        ];
        assert!(regions(&two, &p, Ground::default())
            .unwrap_err()
            .contains("two corner or wedge"));
    }
}
