//! The monument's visible surface, intact and fractured, as patches to sample uniformly by area.
//!
//! Everything here is in the monument's own frame: u, v along the tier faces, z up from the base
//! centre. A patch proposes points uniformly over a bounding domain whose area is known; the
//! scene accepts or rejects each proposal (hidden below ground, removed by damage, off the real
//! face). Choosing patches by bounding area and rejecting leaves points uniform over the union of
//! the real surfaces, which is what a photogrammetric cloud of even density looks like.

use super::damage::{Face, Region};
use crate::profile::{Profile, Shape};
use crate::rng::Rng;

/// A proposal: a point, its outward normal (into the removed region for fracture faces), and
/// whether it lies on a fracture (for colour and validity).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Proposal {
    pub(crate) p: [f64; 3],
    pub(crate) n: [f64; 3],
    pub(crate) fracture: bool,
    /// |vertical component| of the true surface normal (tapers included): 0 on a vertical wall,
    /// 1 on a flat roof.
    pub(crate) up: f64,
}

#[derive(Debug, Clone)]
enum Patch {
    /// A flat face of a square or octagonal tier, facing azimuth `phi`.
    Flat {
        tier: usize,
        phi: f64,
        octagon: bool,
        z0: f64,
        z1: f64,
        s_max: f64,
    },
    /// The lateral surface of a circular tier.
    Round {
        tier: usize,
        z0: f64,
        z1: f64,
        r_max: f64,
    },
    /// A horizontal ring at height z: inside `outer`, outside `inner`, facing up or down.
    Cap {
        z: f64,
        outer: (Shape, f64),
        inner: Option<(Shape, f64)>,
        up: bool,
    },
    /// A fracture face left by damage.
    Fracture(Face),
}

/// All patches of the monument, with cumulative bounding areas for choosing one.
#[derive(Debug, Clone)]
pub(crate) struct Surface {
    patches: Vec<Patch>,
    cumulative: Vec<f64>,
}

impl Surface {
    /// The surface of `profile` with `regions` removed; the bottom tier's walls start at `z_low`
    /// (the lowest ground under the footprint, below 0 on tilted ground).
    pub(crate) fn new(profile: &Profile, regions: &[Region], z_low: f64) -> Surface {
        let mut patches = Vec::new();
        for (i, t) in profile.tiers.iter().enumerate() {
            let z0 = if i == 0 {
                z_low.min(t.from_m)
            } else {
                t.from_m
            };
            let w_max = t.width_bottom_m.max(t.width_top_m);
            match t.shape {
                Shape::Square | Shape::Octagon => {
                    let octagon = t.shape == Shape::Octagon;
                    let sides = if octagon { 8 } else { 4 };
                    let s_max = half_side(w_max / 2.0, octagon);
                    for k in 0..sides {
                        let phi = k as f64 * std::f64::consts::TAU / sides as f64;
                        patches.push(Patch::Flat {
                            tier: i,
                            phi,
                            octagon,
                            z0,
                            z1: t.to_m,
                            s_max,
                        });
                    }
                }
                Shape::Circle => patches.push(Patch::Round {
                    tier: i,
                    z0,
                    z1: t.to_m,
                    r_max: w_max / 2.0,
                }),
            }
            // The top of this tier and the underside of the next where they differ.
            let top = (t.shape, t.width_top_m);
            let next = profile
                .tiers
                .get(i + 1)
                .filter(|u| u.from_m <= t.to_m + 1e-9);
            match next {
                // Where one section continues into an equal one there is no ledge at all.
                Some(u) if (u.shape, u.width_bottom_m) == top => {}
                Some(u) => {
                    let bottom = (u.shape, u.width_bottom_m);
                    if top.1 > 0.0 {
                        patches.push(Patch::Cap {
                            z: t.to_m,
                            outer: top,
                            inner: Some(bottom),
                            up: true,
                        });
                    }
                    if bottom.1 > 0.0 {
                        patches.push(Patch::Cap {
                            z: t.to_m,
                            outer: bottom,
                            inner: Some(top),
                            up: false,
                        });
                    }
                }
                None => {
                    if top.1 > 0.0 {
                        patches.push(Patch::Cap {
                            z: t.to_m,
                            outer: top,
                            inner: None,
                            up: true,
                        });
                    }
                    if let Some(u) = profile.tiers.get(i + 1) {
                        if u.width_bottom_m > 0.0 {
                            patches.push(Patch::Cap {
                                z: u.from_m,
                                outer: (u.shape, u.width_bottom_m),
                                inner: None,
                                up: false,
                            });
                        }
                    }
                }
            }
        }
        for r in regions {
            patches.extend(r.faces(profile).into_iter().map(Patch::Fracture));
        }
        let mut total = 0.0;
        let cumulative = patches
            .iter()
            .map(|p| {
                total += p.area(profile);
                total
            })
            .collect();
        Surface {
            patches,
            cumulative,
        }
    }

    /// Total area of the bounding domains proposals are drawn from.
    pub(crate) fn bounding_area(&self) -> f64 {
        self.cumulative.last().copied().unwrap_or(0.0)
    }

    /// A proposal uniform over the bounding domains of all patches.
    pub(crate) fn propose(&self, profile: &Profile, rng: &mut Rng) -> Option<Proposal> {
        let i = rng.pick(&self.cumulative);
        self.patches[i].propose(profile, rng)
    }
}

/// Half the side length of a face at apothem `h`: h for a square, h·tan(22.5°) for an octagon.
fn half_side(h: f64, octagon: bool) -> f64 {
    if octagon {
        h * (std::f64::consts::SQRT_2 - 1.0)
    } else {
        h
    }
}

impl Patch {
    /// Area of the bounding domain proposals are drawn from (with the slope of tapered walls).
    fn area(&self, profile: &Profile) -> f64 {
        match self {
            Patch::Flat {
                tier,
                z0,
                z1,
                s_max,
                ..
            } => slant(profile, *tier) * (z1 - z0) * 2.0 * s_max,
            Patch::Round {
                tier,
                z0,
                z1,
                r_max,
            } => slant(profile, *tier) * (z1 - z0) * std::f64::consts::TAU * r_max,
            Patch::Cap { outer, .. } => outer.1 * outer.1,
            Patch::Fracture(f) => f.area(),
        }
    }

    /// One proposal, or `None` when it falls outside the real patch (rejected by the caller's
    /// loop like any other rejection).
    fn propose(&self, profile: &Profile, rng: &mut Rng) -> Option<Proposal> {
        match *self {
            Patch::Flat {
                tier,
                phi,
                octagon,
                z0,
                z1,
                s_max,
            } => {
                let z = rng.range(z0, z1);
                let s = rng.range(-s_max, s_max);
                let h = profile.tiers[tier].width_at(z) / 2.0;
                if s.abs() > half_side(h, octagon) {
                    return None;
                }
                let (c, si) = (phi.cos(), phi.sin());
                Some(Proposal {
                    p: [h * c - s * si, h * si + s * c, z],
                    n: [c, si, 0.0],
                    fracture: false,
                    up: wall_up(profile, tier),
                })
            }
            Patch::Round {
                tier,
                z0,
                z1,
                r_max,
            } => {
                let z = rng.range(z0, z1);
                let r = profile.tiers[tier].width_at(z) / 2.0;
                if rng.f64() * r_max > r {
                    return None;
                }
                let a = rng.range(0.0, std::f64::consts::TAU);
                Some(Proposal {
                    p: [r * a.cos(), r * a.sin(), z],
                    n: [a.cos(), a.sin(), 0.0],
                    fracture: false,
                    up: wall_up(profile, tier),
                })
            }
            Patch::Cap {
                z,
                outer,
                inner,
                up,
            } => {
                let h = outer.1 / 2.0;
                let (x, y) = (rng.range(-h, h), rng.range(-h, h));
                if !outer.0.contains(outer.1, x, y)
                    || inner.is_some_and(|(s, w)| s.contains(w, x, y))
                {
                    return None;
                }
                Some(Proposal {
                    p: [x, y, z],
                    n: [0.0, 0.0, if up { 1.0 } else { -1.0 }],
                    fracture: false,
                    up: 1.0,
                })
            }
            Patch::Fracture(ref f) => {
                let (p, n) = match *f {
                    Face::Plane {
                        origin,
                        e1,
                        e2,
                        normal,
                    } => {
                        let (s, t) = (rng.f64(), rng.f64());
                        ([0, 1, 2].map(|k| origin[k] + s * e1[k] + t * e2[k]), normal)
                    }
                    Face::Cylinder {
                        radius,
                        a0,
                        a1,
                        z0,
                        z1,
                    } => {
                        let a = rng.range(a0, a1);
                        (
                            [radius * a.cos(), radius * a.sin(), rng.range(z0, z1)],
                            [a.cos(), a.sin(), 0.0],
                        )
                    }
                    Face::Sector { z, r0, r1, a0, a1 } => {
                        let r = rng.range(r0 * r0, r1 * r1).sqrt();
                        let a = rng.range(a0, a1);
                        ([r * a.cos(), r * a.sin(), z], [0.0, 0.0, 1.0])
                    }
                };
                Some(Proposal {
                    p,
                    n,
                    fracture: true,
                    up: n[2].abs(),
                })
            }
        }
    }
}

/// Change of a tier's half width per metre of height.
fn taper(profile: &Profile, tier: usize) -> f64 {
    let t = &profile.tiers[tier];
    (t.width_top_m - t.width_bottom_m) / 2.0 / t.height()
}

/// Area factor of a tapered wall: the wall is longer than its height by √(1 + taper²).
fn slant(profile: &Profile, tier: usize) -> f64 {
    let dhw = taper(profile, tier);
    (1.0 + dhw * dhw).sqrt()
}

/// |vertical component| of a tapered wall's normal: |taper| / √(1 + taper²).
fn wall_up(profile: &Profile, tier: usize) -> f64 {
    taper(profile, tier).abs() / slant(profile, tier)
}

/// A point on a vertical edge (a corner) of a square or octagonal tier, chosen by the edges'
/// heights, in the monument's frame; `None` when the profile has no such tier.
pub(crate) fn edge_point(profile: &Profile, rng: &mut Rng) -> Option<[f64; 3]> {
    let edged: Vec<(usize, f64)> = profile
        .tiers
        .iter()
        .enumerate()
        .filter(|(_, t)| t.shape != Shape::Circle)
        .map(|(i, t)| {
            (
                i,
                t.height() * if t.shape == Shape::Square { 4.0 } else { 8.0 },
            )
        })
        .collect();
    let mut total = 0.0;
    let cumulative: Vec<f64> = edged
        .iter()
        .map(|e| {
            total += e.1;
            total
        })
        .collect();
    if edged.is_empty() {
        return None;
    }
    let t = profile.tiers[edged[rng.pick(&cumulative)].0];
    let z = rng.range(t.from_m, t.to_m);
    let h = t.width_at(z) / 2.0;
    let (sides, r) = match t.shape {
        Shape::Square => (4.0, h * std::f64::consts::SQRT_2),
        _ => (8.0, h / (std::f64::consts::PI / 8.0).cos()),
    };
    let k = (rng.f64() * sides).floor();
    let a = std::f64::consts::PI / sides + k * std::f64::consts::TAU / sides;
    Some([r * a.cos(), r * a.sin(), z])
}

/// Whether (u, v, z) is inside the intact monument. Below its base the bottom tier continues
/// down (to meet ground that falls away).
pub(crate) fn intact_contains(profile: &Profile, u: f64, v: f64, z: f64) -> bool {
    if z < 0.0 {
        return profile
            .tiers
            .first()
            .is_some_and(|t| t.shape.contains(t.width_bottom_m, u, v));
    }
    profile
        .section_at(z)
        .is_some_and(|(s, w)| s.contains(w, u, v))
}
