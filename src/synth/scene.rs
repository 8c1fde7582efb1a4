//! The survey scene around the monument: tilted, gently bumpy ground, trees, a neighbouring
//! building and a wall, a debris pile at the foot of the damage, scattered outliers and a few
//! floaters; and the generation of the cloud chunk by chunk.
//!
//! Coordinates here are metres relative to the monument's base centre, x east, y north, z up;
//! the monument's own frame is this one turned by its yaw.

use super::capture::{Capture, HoleGrid, HoleSpec, Occlusion};
use super::damage::{angle_diff, rotate, Damage, Ground, Region};
use super::monument::{edge_point, intact_contains, Surface};
use crate::cloud::PointChunk;
use crate::profile::Profile;
use crate::rng::Rng;

/// What a point is. The discriminant is the label written in the classification column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Kind {
    /// The monument's surface, intact or fractured.
    Monument = 20,
    /// Bare ground.
    Ground = 2,
    /// Trees: trunks and canopies.
    Vegetation = 5,
    /// Neighbouring building and wall.
    Building = 6,
    /// The debris pile.
    Debris = 21,
    /// Scattered outliers and floaters.
    Outlier = 7,
    /// A small stupa beside the monument (`--neighbour`): not part of it.
    Neighbour = 22,
}

impl Kind {
    /// Every kind, in the order points of a chunk are generated.
    pub const ALL: [Kind; 7] = [
        Kind::Monument,
        Kind::Ground,
        Kind::Vegetation,
        Kind::Building,
        Kind::Debris,
        Kind::Outlier,
        Kind::Neighbour,
    ];

    /// Name used in the truth file.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Monument => "monument",
            Kind::Ground => "ground",
            Kind::Vegetation => "vegetation",
            Kind::Building => "building",
            Kind::Debris => "debris",
            Kind::Outlier => "outlier",
            Kind::Neighbour => "neighbour",
        }
    }
}

/// Gaussian noise of photogrammetric surfaces, metres (σ per axis), unless `--noise` says.
pub const NOISE_M: f64 = 0.02;

/// Streams of the scene's seed for what `Capture` adds: each its own, so that the scene without
/// them draws exactly what it always drew.
const STREAM_HOLES: u64 = u64::MAX - 17;
const STREAM_OCCLUSION: u64 = u64::MAX - 18;
const STREAM_NEIGHBOUR: u64 = u64::MAX - 19;

/// One visible proposal on a surface: the point in scene coordinates, in its object's own frame,
/// whether it is a fracture, and |vertical component| of its normal.
#[derive(Debug, Clone, Copy)]
struct Seen {
    p: [f64; 3],
    own: [f64; 3],
    fracture: bool,
    up: f64,
}

/// The small stupa of `--neighbour`, its base centre at (`x`, `y`) of the scene, turned by the
/// monument's yaw.
#[derive(Debug, Clone)]
pub(crate) struct Neighbour {
    pub(crate) profile: Profile,
    surface: Surface,
    pub(crate) x: f64,
    pub(crate) y: f64,
    pub(crate) gap: f64,
}

#[derive(Debug, Clone)]
struct Tree {
    x: f64,
    y: f64,
    trunk_r: f64,
    trunk_h: f64,
    crown: [f64; 3],
}

/// A box (building) or a long thin box (wall): centre, half sizes, height, rotation.
#[derive(Debug, Clone)]
struct Block {
    x: f64,
    y: f64,
    hx: f64,
    hy: f64,
    h: f64,
    rot: f64,
    roof: bool,
}

#[derive(Debug, Clone)]
struct Mound {
    x: f64,
    y: f64,
    r: f64,
    h: f64,
}

/// Everything needed to generate any chunk of the cloud, independently of the others.
#[derive(Debug, Clone)]
pub(crate) struct Scene {
    pub(crate) profile: Profile,
    pub(crate) regions: Vec<Region>,
    surface: Surface,
    pub(crate) seed: u64,
    /// Absolute coordinates of the base centre (UTM zone 46N, around Bagan).
    pub(crate) centre: [f64; 3],
    pub(crate) yaw: f64,
    pub(crate) slope: [f64; 2],
    bumps: Vec<[f64; 4]>,
    fade: (f64, f64),
    pub(crate) half_extent: f64,
    trees: Vec<Tree>,
    blocks: Vec<Block>,
    mound: Option<Mound>,
    pub(crate) capture: Capture,
    holes: Option<HoleGrid>,
    /// Holes centred on a vertical edge.
    pub(crate) holes_on_edges: usize,
    pub(crate) occlusion: Option<Occlusion>,
    pub(crate) neighbour: Option<Neighbour>,
    /// Expected shares of the monument's points removed by the holes and by the occlusion.
    pub(crate) unseen: [f64; 2],
    /// Total points of each kind, in `Kind::ALL` order.
    pub(crate) totals: [u64; 7],
    pub(crate) points: u64,
}

impl Scene {
    pub(crate) fn new(
        profile: Profile,
        damages: &[Damage],
        points: u64,
        seed: u64,
        capture: &Capture,
    ) -> Result<Scene, String> {
        // Every draw from the scene's stream in the order it always had: the same seed gives
        // the same scene.
        let mut rng = Rng::new(seed, u64::MAX);
        let (centre, yaw, slope) = placement(&mut rng, &profile);
        let footprint = profile.max_width() / 2.0 * std::f64::consts::SQRT_2;
        // The scene grows with the monument (a tall narrow one by its height).
        let half_extent = (2.5 * profile.max_width().max(0.8 * profile.height())).max(30.0);
        let tree_count = ((8.0 * (half_extent / 50.0).powi(2)).round() as usize).max(8);
        let fade = (footprint + 2.0, footprint + 12.0);
        let bumps = bumps(&mut rng);
        let blocks = blocks(&mut rng, fade, half_extent);
        let trees = trees(&mut rng, fade, half_extent, &blocks, tree_count);
        let mound = mound(&mut rng, damages, yaw, profile.tiers[0].width_bottom_m);
        let z_low = -(slope[0].hypot(slope[1])) * footprint - 0.1;
        // The ground's gradient in the monument's frame (turned by −yaw).
        let (su, sv) = rotate(slope[0], slope[1], -yaw);
        let ground = Ground {
            slope: [su, sv],
            z_low,
        };
        let regions = super::damage::regions(damages, &profile, ground)?;
        let surface = Surface::new(&profile, &regions, z_low);
        let totals = [0; 7];
        let mut scene = Scene {
            profile,
            regions,
            surface,
            seed,
            centre,
            yaw,
            slope,
            bumps,
            fade,
            half_extent,
            trees,
            blocks,
            mound,
            capture: capture.clone(),
            holes: None,
            holes_on_edges: 0,
            occlusion: None,
            neighbour: None,
            unseen: [0.0; 2],
            totals,
            points,
        };
        scene.apply_capture(capture);
        scene.share_by_area();
        Ok(scene)
    }

    /// What `capture` adds, each from its own stream: holes, the occlusion, the neighbour.
    fn apply_capture(&mut self, capture: &Capture) {
        if let Some(h) = capture.holes {
            self.place_holes(h);
        }
        if let Some(height_m) = capture.occlude_m {
            let mut rng = Rng::new(self.seed, STREAM_OCCLUSION);
            self.occlusion = Some(Occlusion {
                height_m,
                from: rng.range(0.0, std::f64::consts::TAU),
                width: rng.range(90.0, 150.0).to_radians(),
            });
        }
        if capture.neighbour {
            self.place_neighbour();
        }
    }

    /// Centres of the holes at random visible points of the monument's surface, every fourth on
    /// a vertical edge of a square or octagonal tier where there is one.
    fn place_holes(&mut self, spec: HoleSpec) {
        let mut rng = Rng::new(self.seed, STREAM_HOLES);
        let mut centres = Vec::with_capacity(spec.count);
        while centres.len() < spec.count {
            if centres.len() % 4 == 3 {
                let edge = edge_point(&self.profile, &mut rng).filter(|&[u, v, z]| {
                    let (x, y) = rotate(u, v, self.yaw);
                    z >= self.ground(x, y) && !self.removed(u, v, z)
                });
                if let Some(p) = edge {
                    centres.push(p);
                    self.holes_on_edges += 1;
                    continue;
                }
            }
            if let Some(s) = self.monument_proposal(&mut rng) {
                centres.push(s.own);
            }
        }
        let (r, m) = (
            spec.radius_m,
            self.profile.max_width() / 2.0 * std::f64::consts::SQRT_2,
        );
        let lo = [
            -m - r,
            -m - r,
            -(self.slope[0].hypot(self.slope[1])) * m - r,
        ];
        let hi = [m + r, m + r, self.profile.height() + r];
        self.holes = Some(HoleGrid::new(centres, r, lo, hi));
    }

    /// The small stupa on the side of the monument farthest from the debris, its plinth 1–3 m
    /// from the footprint along a face's normal.
    fn place_neighbour(&mut self) {
        let mut rng = Rng::new(self.seed, STREAM_NEIGHBOUR);
        let profile = super::family::small_stupa(&mut rng);
        let gap = rng.range(1.0, 3.0);
        let turn = std::f64::consts::FRAC_PI_2;
        let faces = (0..4).map(|k| self.yaw + f64::from(k) * turn);
        let dir = match &self.mound {
            Some(m) => {
                let away = |a: &f64| angle_diff(*a, m.y.atan2(m.x)).abs();
                faces
                    .max_by(|a, b| away(a).total_cmp(&away(b)))
                    .unwrap_or(self.yaw)
            }
            None => self.yaw + (rng.f64() * 4.0).floor() * turn,
        };
        let d = self.profile.max_width() / 2.0 + gap + profile.tiers[0].width_bottom_m / 2.0;
        let surface = Surface::new(&profile, &[], -0.8);
        self.neighbour = Some(Neighbour {
            profile,
            surface,
            x: d * dir.cos(),
            y: d * dir.sin(),
            gap,
        });
    }

    /// Shares the points out by visible surface area, so that every surface has the same density
    /// (as in a photogrammetric cloud, where density follows ground sampling distance); 1 % are
    /// outliers. Areas are estimated with a fixed-seed Monte Carlo, so counts are reproducible.
    fn share_by_area(&mut self) {
        const N: usize = 40_000;
        let mut rng = Rng::new(self.seed, u64::MAX - 1);
        let monument = {
            // Holes and occlusion want their shares to a few parts in a thousand.
            let n = if self.capture.hides() { 200_000 } else { N };
            let (mut all, mut lost, mut seen) = (0.0, [0.0; 2], 0.0);
            for _ in 0..n {
                if let Some(s) = self.monument_proposal(&mut rng) {
                    let w = self.capture.weight(s.up);
                    let unseen = self.unseen_by(&s);
                    all += w;
                    for (l, u) in lost.iter_mut().zip(unseen) {
                        if u {
                            *l += w;
                        }
                    }
                    if unseen == [false; 2] {
                        seen += w;
                    }
                }
            }
            self.unseen = lost.map(|l| if all > 0.0 { l / all } else { 0.0 });
            self.surface.bounding_area() * seen / n as f64
        };
        let e = self.half_extent;
        let ground = {
            let ok = (0..N)
                .filter(|_| {
                    let (x, y) = (rng.range(-e, e), rng.range(-e, e));
                    !self.ground_hidden(x, y)
                })
                .count();
            4.0 * e * e * ok as f64 / N as f64
        };
        let vegetation: f64 = self
            .trees
            .iter()
            .map(|t| {
                let [a, b, c] = t.crown;
                let p = 1.6f64;
                let crown = 4.0
                    * std::f64::consts::PI
                    * (((a * b).powf(p) + (a * c).powf(p) + (b * c).powf(p)) / 3.0).powf(1.0 / p);
                crown + std::f64::consts::TAU * t.trunk_r * t.trunk_h
            })
            .sum();
        let building: f64 = self
            .blocks
            .iter()
            .map(|b| 4.0 * (b.hx + b.hy) * b.h + if b.roof { 4.0 * b.hx * b.hy } else { 0.0 })
            .sum();
        let debris = self
            .mound
            .as_ref()
            .map_or(0.0, |m| std::f64::consts::PI * m.r * m.r);
        let neighbour = self.neighbour.as_ref().map_or(0.0, |nb| {
            let seen: f64 = (0..N)
                .filter_map(|_| self.neighbour_proposal(nb, &mut rng))
                .map(|s| self.capture.weight(s.up))
                .sum();
            nb.surface.bounding_area() * seen / N as f64
        });
        let areas = [monument, ground, vegetation, building, debris];
        let total: f64 = areas.iter().sum::<f64>() + neighbour;
        let outlier = (self.points as f64 * 0.01).round() as u64;
        let surface_points = (self.points - outlier.min(self.points)) as f64;
        let mut t = [0u64; 7];
        for k in 1..5 {
            t[k] = (surface_points * areas[k] / total).round() as u64;
        }
        t[5] = outlier;
        t[6] = (surface_points * neighbour / total).round() as u64;
        let others: u64 = t[1..].iter().sum();
        t[0] = self.points.saturating_sub(others);
        self.totals = if others > self.points {
            [self.points, 0, 0, 0, 0, 0, 0]
        } else {
            t
        };
    }

    /// Ground height at (x, y): the tilted plane through the base centre, plus bumps that fade in
    /// only away from the monument (so the plane, and the profile's volume, hold under it).
    pub(crate) fn ground(&self, x: f64, y: f64) -> f64 {
        let plane = self.slope[0] * x + self.slope[1] * y;
        let r = x.hypot(y);
        let t = ((r - self.fade.0) / (self.fade.1 - self.fade.0)).clamp(0.0, 1.0);
        let w = t * t * (3.0 - 2.0 * t);
        if w == 0.0 {
            return plane;
        }
        plane
            + w * self
                .bumps
                .iter()
                .map(|b| b[3] * (b[0] * x + b[1] * y + b[2]).sin())
                .sum::<f64>()
    }

    /// Scene frame → monument frame.
    fn to_monument(&self, x: f64, y: f64) -> (f64, f64) {
        rotate(x, y, -self.yaw)
    }

    fn removed(&self, u: f64, v: f64, z: f64) -> bool {
        self.regions.iter().any(|r| r.contains(u, v, z))
    }

    /// Whether masonry of the remaining monument occupies the scene point (x, y, z).
    fn in_masonry(&self, x: f64, y: f64, z: f64) -> bool {
        let (u, v) = self.to_monument(x, y);
        intact_contains(&self.profile, u, v, z) && !self.removed(u, v, z)
    }

    fn mound_height(&self, x: f64, y: f64) -> f64 {
        self.mound.as_ref().map_or(0.0, |m| {
            let q = 1.0 - ((x - m.x).powi(2) + (y - m.y).powi(2)) / (m.r * m.r);
            if q > 0.0 {
                m.h * q * q
            } else {
                0.0
            }
        })
    }

    fn in_block_footprint(&self, x: f64, y: f64) -> bool {
        self.blocks.iter().any(|b| {
            let (a, c) = rotate(x - b.x, y - b.y, -b.rot);
            a.abs() <= b.hx && c.abs() <= b.hy
        })
    }

    /// Points of each kind in chunk `index` (see `chunk`), in `Kind::ALL` order.
    fn chunk_counts(&self, index: u64, size: u64) -> [u64; 7] {
        let start = index * size;
        let end = (start + size).min(self.points);
        let mut left = end - start;
        let mut out = [0; 7];
        for k in (0..7).rev() {
            // Telescoping shares: summed over chunks they give each kind's total exactly.
            let t = u128::from(self.totals[k]);
            let n = u128::from(self.points.max(1));
            let share = (t * u128::from(end) / n - t * u128::from(start) / n) as u64;
            out[k] = if k == 0 { left } else { share.min(left) };
            left -= out[k];
        }
        out
    }

    /// Points of each kind in the whole cloud written in chunks of `size`.
    pub(crate) fn counts(&self, size: u64) -> [u64; 7] {
        let mut total = [0; 7];
        for i in 0..self.points.div_ceil(size.max(1)) {
            for (t, c) in total.iter_mut().zip(self.chunk_counts(i, size)) {
                *t += c;
            }
        }
        total
    }

    /// Generates chunk `index` (points `index·size ..`) of the cloud into `chunk`, with labels in
    /// the classification column. Deterministic for (seed, index) whatever thread runs it.
    pub(crate) fn chunk(&self, index: u64, size: u64, chunk: &mut PointChunk) {
        let start = index * size;
        let end = (start + size).min(self.points);
        let mut rng = Rng::new(self.seed, index);
        let counts = self.chunk_counts(index, size);
        for (kind, count) in Kind::ALL.iter().zip(counts) {
            for _ in 0..count {
                let (p, rgb) = self.sample(*kind, &mut rng);
                chunk.push_absolute(p);
                chunk.rgb.push(rgb.map(|c| u16::from(c) * 257));
                chunk.classification.push(*kind as u8);
            }
        }
        chunk.records = end - start;
        chunk.first_record = start;
    }

    /// One point of `kind`, in absolute coordinates (the chunk's origin is added by the caller's
    /// `push_absolute`, so here they are scene coordinates plus the base centre).
    fn sample(&self, kind: Kind, rng: &mut Rng) -> ([f64; 3], [u8; 3]) {
        let (p, rgb, noise) = match kind {
            Kind::Monument => self.monument_point(rng),
            Kind::Ground => self.ground_point(rng),
            Kind::Vegetation => self.tree_point(rng),
            Kind::Building => self.block_point(rng),
            Kind::Debris => self.debris_point(rng),
            Kind::Outlier => self.outlier_point(rng),
            Kind::Neighbour => self.neighbour_point(rng),
        };
        let jitter = |r: &mut Rng| if noise > 0.0 { noise * r.normal() } else { 0.0 };
        let c = self.centre;
        (
            [
                c[0] + p[0] + jitter(rng),
                c[1] + p[1] + jitter(rng),
                c[2] + p[2] + jitter(rng),
            ],
            rgb,
        )
    }

    /// One proposal on the monument's surface, if it exists there (above ground, not removed, on
    /// a real fracture face), seen or not.
    fn monument_proposal(&self, rng: &mut Rng) -> Option<Seen> {
        const EPS: f64 = 1e-6;
        let q = self.surface.propose(&self.profile, rng)?;
        let [u, v, z] = q.p;
        let (x, y) = rotate(u, v, self.yaw);
        if z < self.ground(x, y) {
            return None;
        }
        let inside = [u - EPS * q.n[0], v - EPS * q.n[1], z - EPS * q.n[2]];
        let ok = if q.fracture {
            let outside = [u + EPS * q.n[0], v + EPS * q.n[1], z + EPS * q.n[2]];
            self.removed(outside[0], outside[1], outside[2])
                && !self.removed(inside[0], inside[1], inside[2])
                && intact_contains(&self.profile, inside[0], inside[1], inside[2])
        } else {
            !self.removed(inside[0], inside[1], inside[2])
        };
        ok.then_some(Seen {
            p: [x, y, z],
            own: q.p,
            fracture: q.fracture,
            up: q.up,
        })
    }

    /// Whether a holes and the occlusion hide a monument's surface point.
    fn unseen_by(&self, s: &Seen) -> [bool; 2] {
        [
            self.holes.as_ref().is_some_and(|h| h.contains(s.own)),
            self.occlusion
                .is_some_and(|o| o.hides(s.p[0], s.p[1], s.p[2])),
        ]
    }

    /// Thinning of walls (`--wall-share`): whether the flight kept a surface point. Draws from
    /// `rng` only when walls are sparser than roofs.
    fn kept(&self, s: &Seen, rng: &mut Rng) -> bool {
        self.capture.wall_share >= 1.0 || rng.f64() < self.capture.weight(s.up)
    }

    fn monument_point(&self, rng: &mut Rng) -> ([f64; 3], [u8; 3], f64) {
        loop {
            let Some(s) = self.monument_proposal(rng) else {
                continue;
            };
            if self.unseen_by(&s) != [false; 2] || !self.kept(&s, rng) {
                continue;
            }
            let (p, fracture) = (s.p, s.fracture);
            let rgb = if fracture {
                vary(rng, [188, 104, 74], 18)
            } else if p[2] > self.profile.height() * 0.4 {
                vary(rng, [214, 204, 186], 14)
            } else {
                vary(rng, [166, 92, 66], 16)
            };
            return (p, rgb, self.capture.noise_m);
        }
    }

    /// One proposal on the neighbour's surface, if above the ground.
    fn neighbour_proposal(&self, nb: &Neighbour, rng: &mut Rng) -> Option<Seen> {
        let q = nb.surface.propose(&nb.profile, rng)?;
        let (dx, dy) = rotate(q.p[0], q.p[1], self.yaw);
        let (x, y) = (nb.x + dx, nb.y + dy);
        let z = self.ground(nb.x, nb.y) + q.p[2];
        (z >= self.ground(x, y)).then_some(Seen {
            p: [x, y, z],
            own: q.p,
            fracture: false,
            up: q.up,
        })
    }

    fn neighbour_point(&self, rng: &mut Rng) -> ([f64; 3], [u8; 3], f64) {
        let Some(nb) = &self.neighbour else {
            return self.ground_point(rng);
        };
        loop {
            match self.neighbour_proposal(nb, rng) {
                Some(s) if self.kept(&s, rng) => {
                    let rgb = vary(rng, [196, 176, 150], 14);
                    return (s.p, rgb, self.capture.noise_m);
                }
                _ => continue,
            }
        }
    }

    /// Whether the ground at (x, y) lies under the neighbour's plinth.
    fn under_neighbour(&self, x: f64, y: f64) -> bool {
        self.neighbour.as_ref().is_some_and(|nb| {
            let (a, b) = rotate(x - nb.x, y - nb.y, -self.yaw);
            intact_contains(&nb.profile, a, b, 1e-3)
        })
    }

    /// Ground at (x, y) covered by masonry, a building or the debris pile.
    fn ground_hidden(&self, x: f64, y: f64) -> bool {
        let z = self.ground(x, y);
        self.in_masonry(x, y, z + 1e-3)
            || self.in_block_footprint(x, y)
            || self.mound_height(x, y) > 0.02
            || self.under_neighbour(x, y)
    }

    fn ground_point(&self, rng: &mut Rng) -> ([f64; 3], [u8; 3], f64) {
        let e = self.half_extent;
        loop {
            let (x, y) = (rng.range(-e, e), rng.range(-e, e));
            let z = self.ground(x, y);
            if self.ground_hidden(x, y) {
                continue;
            }
            return (
                [x, y, z],
                vary(rng, [138, 122, 96], 20),
                self.capture.noise_m,
            );
        }
    }

    fn tree_point(&self, rng: &mut Rng) -> ([f64; 3], [u8; 3], f64) {
        let t = &self.trees[(rng.f64() * self.trees.len() as f64) as usize % self.trees.len()];
        let base = self.ground(t.x, t.y);
        if rng.f64() < 0.12 {
            let a = rng.range(0.0, std::f64::consts::TAU);
            let z = base + rng.range(0.0, t.trunk_h);
            return (
                [t.x + t.trunk_r * a.cos(), t.y + t.trunk_r * a.sin(), z],
                vary(rng, [92, 72, 52], 12),
                self.capture.noise_m,
            );
        }
        // A leafy crown: a random direction on an ellipsoid, pushed in or out by the foliage.
        let d = [rng.normal(), rng.normal(), rng.normal()];
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-9);
        let leaf = 1.0 + 0.15 * rng.normal();
        let c = [t.x, t.y, base + t.trunk_h + t.crown[2] * 0.7];
        let p = [0, 1, 2].map(|k| c[k] + t.crown[k] * leaf * d[k] / n);
        (p, vary(rng, [64, 112, 52], 24), 0.05)
    }

    fn block_point(&self, rng: &mut Rng) -> ([f64; 3], [u8; 3], f64) {
        // Choose a block by its wall and roof area, then a face.
        let area =
            |b: &Block| 4.0 * (b.hx + b.hy) * b.h + if b.roof { 4.0 * b.hx * b.hy } else { 0.0 };
        let total: f64 = self.blocks.iter().map(area).sum();
        let mut t = rng.f64() * total;
        let b = self.blocks.iter().find(|b| {
            t -= area(b);
            t < 0.0
        });
        let b = b.unwrap_or(&self.blocks[0]);
        let base = self.ground(b.x, b.y) - 0.3;
        loop {
            let walls = 4.0 * (b.hx + b.hy) * b.h;
            let (a, c, z, roof) = if b.roof && rng.f64() * area(b) > walls {
                (
                    rng.range(-b.hx, b.hx),
                    rng.range(-b.hy, b.hy),
                    base + b.h,
                    true,
                )
            } else {
                let s = rng.range(0.0, 2.0 * (b.hx + b.hy));
                let sign = if rng.f64() < 0.5 { 1.0 } else { -1.0 };
                let (a, c) = if s < b.hx * 2.0 {
                    (s - b.hx, sign * b.hy)
                } else {
                    (sign * b.hx, s - 2.0 * b.hx - b.hy)
                };
                (a, c, base + rng.range(0.0, b.h), false)
            };
            let (dx, dy) = rotate(a, c, b.rot);
            let (x, y) = (b.x + dx, b.y + dy);
            if z < self.ground(x, y) {
                continue;
            }
            let rgb = if roof {
                vary(rng, [150, 64, 52], 12)
            } else {
                vary(rng, [204, 202, 196], 10)
            };
            return ([x, y, z], rgb, self.capture.noise_m);
        }
    }

    fn debris_point(&self, rng: &mut Rng) -> ([f64; 3], [u8; 3], f64) {
        let Some(m) = &self.mound else {
            return self.ground_point(rng);
        };
        loop {
            let r = m.r * rng.f64().sqrt();
            let a = rng.range(0.0, std::f64::consts::TAU);
            let (x, y) = (m.x + r * a.cos(), m.y + r * a.sin());
            // Rubble is rough: a few centimetres of extra relief.
            let z = self.ground(x, y) + self.mound_height(x, y) + 0.05 * rng.normal().abs();
            if self.in_masonry(x, y, z) {
                continue;
            }
            return (
                [x, y, z],
                vary(rng, [152, 88, 68], 30),
                self.capture.noise_m,
            );
        }
    }

    fn outlier_point(&self, rng: &mut Rng) -> ([f64; 3], [u8; 3], f64) {
        let e = self.half_extent;
        let top = self.profile.height();
        let rgb = [0, 0, 0].map(|_: u8| (rng.f64() * 255.0) as u8);
        if rng.f64() < 0.01 {
            // Floaters far above the scene (sky mismatches in photogrammetry).
            let p = [
                rng.range(-e / 2.0, e / 2.0),
                rng.range(-e / 2.0, e / 2.0),
                top + rng.range(40.0, 120.0),
            ];
            return (p, rgb, 0.0);
        }
        let (x, y) = (rng.range(-e, e), rng.range(-e, e));
        (
            ([x, y, self.ground(x, y) + rng.range(-1.0, top + 8.0)]),
            rgb,
            0.0,
        )
    }
}

/// The base centre (absolute), the yaw and the ground's slope (dz/dx, dz/dy).
fn placement(rng: &mut Rng, profile: &Profile) -> ([f64; 3], f64, [f64; 2]) {
    let centre = [
        690_000.0 + rng.range(0.0, 3000.0),
        2_340_000.0 + rng.range(0.0, 3000.0),
        45.0 + rng.range(0.0, 15.0),
    ];
    // Square symmetry: a yaw in [0°, 90°) covers every orientation.
    let yaw = rng.range(0.0, std::f64::consts::FRAC_PI_2);
    let bottom = profile.tiers[0];
    // The profile's volume holds on tilted ground only for a prism bottom tier (see
    // `profile`): otherwise the ground under the monument is level.
    let tilt = if (bottom.width_bottom_m - bottom.width_top_m).abs() < 1e-12 {
        rng.range(1.0, 3.0).to_radians()
    } else {
        0.0
    };
    let dir = rng.range(0.0, std::f64::consts::TAU);
    let slope = [tilt.tan() * dir.cos(), tilt.tan() * dir.sin()];
    (centre, yaw, slope)
}

/// Four plane waves of the ground's bumps: wave vector, phase, amplitude.
fn bumps(rng: &mut Rng) -> Vec<[f64; 4]> {
    (0..4)
        .map(|_| {
            let wl = rng.range(8.0, 25.0);
            let a = rng.range(0.0, std::f64::consts::TAU);
            let k = std::f64::consts::TAU / wl;
            [
                k * a.cos(),
                k * a.sin(),
                rng.range(0.0, std::f64::consts::TAU),
                rng.range(0.03, 0.08),
            ]
        })
        .collect()
}

/// A random point of the ring between radii `lo` and `hi`, and its azimuth.
fn ring(rng: &mut Rng, lo: f64, hi: f64) -> (f64, f64, f64) {
    let a = rng.range(0.0, std::f64::consts::TAU);
    let r = rng.range(lo, hi);
    (r * a.cos(), r * a.sin(), a)
}

/// A building beyond the ground's fade and a wall near the scene's edge, along its radius.
fn blocks(rng: &mut Rng, fade: (f64, f64), half_extent: f64) -> Vec<Block> {
    let mut blocks = Vec::new();
    let (bx, by, _) = ring(rng, fade.1 + 4.0, half_extent - 8.0);
    blocks.push(Block {
        x: bx,
        y: by,
        hx: rng.range(3.0, 5.0),
        hy: rng.range(2.5, 4.0),
        h: rng.range(3.0, 6.0),
        rot: rng.range(0.0, 3.2),
        roof: true,
    });
    let (wx, wy, wa) = ring(rng, half_extent - 6.0, half_extent - 4.0);
    blocks.push(Block {
        x: wx,
        y: wy,
        hx: rng.range(7.0, 12.0),
        hy: 0.25,
        h: rng.range(1.5, 2.5),
        rot: wa + std::f64::consts::FRAC_PI_2,
        roof: false,
    });
    blocks
}

/// `count` trees between the ground's fade and the scene's edge, clear of the blocks.
fn trees(
    rng: &mut Rng,
    fade: (f64, f64),
    half_extent: f64,
    blocks: &[Block],
    count: usize,
) -> Vec<Tree> {
    let mut trees = Vec::new();
    while trees.len() < count {
        let (x, y, _) = ring(rng, fade.0 + 4.0, half_extent - 3.0);
        if blocks
            .iter()
            .any(|b| (b.x - x).hypot(b.y - y) < b.hx.max(b.hy) + 4.0)
        {
            continue;
        }
        let trunk_h = rng.range(2.5, 5.0);
        let cr = rng.range(1.5, 3.5);
        trees.push(Tree {
            x,
            y,
            trunk_r: rng.range(0.15, 0.3),
            trunk_h,
            crown: [cr, cr * rng.range(0.8, 1.2), cr * 0.8],
        });
    }
    trees
}

/// The debris pile at the foot of the first damage (none for an intact monument), on the
/// damaged side of a bottom tier `bottom_width` wide.
fn mound(rng: &mut Rng, damages: &[Damage], yaw: f64, bottom_width: f64) -> Option<Mound> {
    damages.first().map(|d| {
        let dir = match *d {
            Damage::Corner { quadrant, .. } => {
                std::f64::consts::FRAC_PI_4 + f64::from(quadrant) * std::f64::consts::FRAC_PI_2
            }
            Damage::Wedge { azimuth_deg, .. } => azimuth_deg.to_radians(),
            Damage::Spire { .. } => rng.range(0.0, std::f64::consts::TAU),
        } + yaw;
        let r = rng.range(2.5, 4.0);
        // At the foot of the damaged side, its edge half a metre from the wall: rubble that
        // fell clear of the masonry (so that it is a separate object, as surveyors see it).
        // The circumscribed radius: clear of the walls in every direction.
        let wall = bottom_width / 2.0 * std::f64::consts::SQRT_2;
        let dist = wall + r + 0.5;
        Mound {
            x: dist * dir.cos(),
            y: dist * dir.sin(),
            r,
            h: rng.range(0.8, 1.6),
        }
    })
}

fn vary(rng: &mut Rng, c: [u8; 3], by: i32) -> [u8; 3] {
    let d = (rng.f64() * f64::from(2 * by + 1)) as i32 - by;
    c.map(|v| (i32::from(v) + d).clamp(0, 255) as u8)
}
