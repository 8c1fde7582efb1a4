//! Synthetic survey scenes with exact ground truth (`zedi synth`): a damaged monument on tilted
//! ground among trees, a building, a wall, debris, outliers and floaters, sampled as a drone
//! survey would see it, with the intact and remaining volumes known exactly.
//!
//! The cloud is generated chunk by chunk, each chunk from its own seeded stream, so any chunk
//! can be made on any thread and two runs with one seed give the same bytes. Memory is a few
//! chunks whatever the point count.

mod capture;
mod damage;
mod family;
mod monument;

mod scene;

use rayon::prelude::*;
use serde::Serialize;

pub use capture::{Capture, HoleSpec, HolesTruth, NeighbourTruth, OcclusionTruth, MAX_HOLES};
pub use damage::{parse as parse_damage, random_spec, site_spec, Damage};
pub use family::{Family, FamilyTruth};
pub use scene::{Kind, NOISE_M};

use crate::cloud::{CoordKind, PointChunk, Schema};
use crate::error::{Error, Result};
use crate::io::write::PointWriter;
use crate::io::{Format, Meta};
use crate::profile::{Profile, Shape, Tier};

/// What to generate.
#[derive(Debug, Clone)]
pub struct SynthOptions {
    /// Points in the cloud.
    pub points: u64,
    /// Seed: equal seeds give byte-identical output.
    pub seed: u64,
    /// The intact monument.
    pub profile: Profile,
    /// What is missing.
    pub damages: Vec<Damage>,
    /// The family the profile was drawn from (`pagoda`, … or `profile` for a profile file).
    pub family: String,
    /// How the survey saw it: holes, occlusion, wall density, noise, a neighbour.
    pub capture: Capture,
}

/// A scene ready to be written.
#[derive(Debug, Clone)]
pub struct Synth {
    scene: scene::Scene,
    damages: Vec<Damage>,
    removed_by_tier: Vec<f64>,
    family: String,
}

/// The truth file: what a perfect measurement would report. Field names are a stable interface
/// (`docs/formats.md`).
#[derive(Debug, Clone, Serialize)]
pub struct Truth {
    /// Volume of the intact monument (the profile's analytic volume), m³.
    pub intact_volume_m3: f64,
    /// Volume of what remains, m³.
    pub remaining_volume_m3: f64,
    /// Volume that is missing, m³.
    pub damaged_volume_m3: f64,
    /// 100 × damaged / intact.
    pub damage_percent: f64,
    /// How the volumes were computed, and a bound on their error, m³.
    pub volume_method: &'static str,
    /// Bound on the error of the volumes, m³ (0: exact up to floating point).
    pub volume_error_bound_m3: f64,
    /// Absolute coordinates of the monument's base centre (ground height there).
    pub base_center: [f64; 3],
    /// Intact height, m.
    pub height_m: f64,
    /// Height of what remains, m.
    pub remaining_height_m: f64,
    /// Rotation of the monument's faces from the x axis, degrees.
    pub yaw_deg: f64,
    /// Ground tilt, degrees, and the azimuth (from +x, counter-clockwise) it falls towards.
    pub ground_tilt_deg: f64,
    /// Azimuth of steepest ascent, degrees from +x.
    pub ground_uphill_azimuth_deg: f64,
    /// Unit normal of the ground plane under the monument, pointing up.
    pub ground_normal: [f64; 3],
    /// Points in the cloud.
    pub points: u64,
    /// Points by kind.
    pub counts: Counts,
    /// The classification code of each kind in the cloud.
    pub labels: Labels,
    /// Gaussian noise of surfaces (σ per axis), m.
    pub noise_sigma_m: f64,
    /// Per tier of the profile, bottom first.
    pub tiers: Vec<TierTruth>,
    /// The damages applied.
    pub damage: Vec<Damage>,
    /// Seed.
    pub seed: u64,
    /// zedi's version.
    pub zedi_version: &'static str,
    /// The monument's family and the sizes drawn for it.
    pub family: FamilyTruth,
    /// Scan holes (`--holes`), if any.
    pub holes: Option<HolesTruth>,
    /// The hidden base (`--occlude`), if any.
    pub occlusion: Option<OcclusionTruth>,
    /// Density of vertical surfaces relative to horizontal ones (`--wall-share`).
    pub wall_share: f64,
    /// The small neighbouring stupa (`--neighbour`), if any; not part of the truth volumes.
    pub neighbour: Option<NeighbourTruth>,
}

/// Points by kind.
#[derive(Debug, Clone, Serialize)]
#[allow(missing_docs)]
pub struct Counts {
    pub monument: u64,
    pub ground: u64,
    pub vegetation: u64,
    pub building: u64,
    pub debris: u64,
    pub outlier: u64,
    pub neighbour: u64,
}

/// Classification codes.
#[derive(Debug, Clone, Serialize)]
#[allow(missing_docs)]
pub struct Labels {
    pub monument: u8,
    pub ground: u8,
    pub vegetation: u8,
    pub building: u8,
    pub debris: u8,
    pub outlier: u8,
    pub neighbour: u8,
}

/// Volumes of one tier.
#[derive(Debug, Clone, Serialize)]
pub struct TierTruth {
    /// Shape.
    pub shape: Shape,
    /// Bottom height, m.
    pub from_m: f64,
    /// Top height, m.
    pub to_m: f64,
    /// Intact volume, m³.
    pub intact_m3: f64,
    /// Remaining volume, m³.
    pub remaining_m3: f64,
}

impl Synth {
    /// Lays out the scene. Fails with a message for damages the monument cannot have.
    pub fn new(opts: SynthOptions) -> Result<Synth> {
        opts.capture.validate().map_err(Error::Invalid)?;
        let scene = scene::Scene::new(
            opts.profile,
            &opts.damages,
            opts.points,
            opts.seed,
            &opts.capture,
        )
        .map_err(Error::Invalid)?;
        let removed_by_tier = damage::removed_volume_by_tier(&scene.regions, &scene.profile);
        Ok(Synth {
            scene,
            damages: opts.damages,
            removed_by_tier,
            family: opts.family,
        })
    }

    /// Moves the whole scene so that the monument's base centre stands at `xy` (the ground's
    /// height there stays): `zedi synth --sites` lays scenes out on a grid this way.
    pub fn place_at(&mut self, xy: [f64; 2]) {
        self.scene.centre[0] = xy[0];
        self.scene.centre[1] = xy[1];
    }

    /// Half the side of the square the scene covers, m.
    pub fn half_extent(&self) -> f64 {
        self.scene.half_extent
    }

    /// The intact monument.
    pub fn profile(&self) -> &Profile {
        &self.scene.profile
    }

    /// Metadata for writers: 8-bit colour, labels as classification, coordinates with 0.1 mm.
    pub fn meta(&self) -> Meta {
        Meta {
            path: "zedi synth".into(),
            format: Format::PlyBinaryLe,
            version: String::new(),
            declared_points: Some(self.scene.points),
            properties: vec![],
            schema: Schema {
                rgb_bits: Some(8),
                intensity: false,
                classification: true,
                coords: CoordKind::Text { decimals: 4 },
            },
            origin: crate::io::origin_near(self.scene.centre),
            file_bytes: 0,
            las_point_format: None,
            warnings: Vec::new(),
            srs: None,
            las_header: None,
            scale: None,
        }
    }

    /// The ground truth of a cloud written in chunks of `chunk_points`.
    pub fn truth(&self, chunk_points: usize) -> Truth {
        let p = self.profile();
        let intact = p.volume();
        let removed: f64 = self.removed_by_tier.iter().sum();
        let c = self.scene.counts(chunk_points as u64);
        let s = self.scene.slope;
        let n = (1.0 + s[0] * s[0] + s[1] * s[1]).sqrt();
        let remaining_height = self
            .damages
            .iter()
            .filter_map(|d| match d {
                Damage::Spire { at_m } => Some(*at_m),
                _ => None,
            })
            .fold(p.height(), f64::min);
        Truth {
            intact_volume_m3: intact,
            remaining_volume_m3: intact - removed,
            damaged_volume_m3: removed,
            damage_percent: 100.0 * removed / intact,
            volume_method: "analytic (frustum formula; removed regions by exact Gauss-Legendre quadrature of piecewise-quadratic areas)",
            volume_error_bound_m3: 0.0,
            base_center: self.scene.centre,
            height_m: p.height(),
            remaining_height_m: remaining_height,
            yaw_deg: self.scene.yaw.to_degrees(),
            ground_tilt_deg: s[0].hypot(s[1]).atan().to_degrees(),
            ground_uphill_azimuth_deg: s[1].atan2(s[0]).to_degrees().rem_euclid(360.0),
            ground_normal: [-s[0] / n, -s[1] / n, 1.0 / n],
            points: self.scene.points,
            counts: Counts { monument: c[0], ground: c[1], vegetation: c[2], building: c[3], debris: c[4], outlier: c[5], neighbour: c[6] },
            labels: Labels {
                monument: Kind::Monument as u8,
                ground: Kind::Ground as u8,
                vegetation: Kind::Vegetation as u8,
                building: Kind::Building as u8,
                debris: Kind::Debris as u8,
                outlier: Kind::Outlier as u8,
                neighbour: Kind::Neighbour as u8,
            },
            noise_sigma_m: self.scene.capture.noise_m,
            tiers: p
                .tiers
                .iter()
                .zip(&self.removed_by_tier)
                .map(|(t, r): (&Tier, &f64)| TierTruth {
                    shape: t.shape,
                    from_m: t.from_m,
                    to_m: t.to_m,
                    intact_m3: t.volume(),
                    remaining_m3: t.volume() - r,
                })
                .collect(),
            damage: self.damages.clone(),
            seed: self.scene.seed,
            zedi_version: env!("CARGO_PKG_VERSION"),
            family: FamilyTruth::of(&self.family, p),
            holes: self.scene.capture.holes.map(|h| HolesTruth {
                patches: h.count,
                radius_m: h.radius_m,
                on_edges: self.scene.holes_on_edges,
                monument_points_removed_share: self.scene.unseen[0],
            }),
            occlusion: self.scene.occlusion.map(|o| OcclusionTruth {
                height_m: o.height_m,
                azimuth_from_deg: o.from.to_degrees(),
                azimuth_to_deg: (o.from + o.width).to_degrees(),
                monument_points_removed_share: self.scene.unseen[1],
            }),
            wall_share: self.scene.capture.wall_share,
            neighbour: self.scene.neighbour.as_ref().map(|nb| {
                let c = self.scene.centre;
                NeighbourTruth {
                    base_center: [
                        c[0] + nb.x,
                        c[1] + nb.y,
                        c[2] + self.scene.ground(nb.x, nb.y),
                    ],
                    gap_m: nb.gap,
                    height_m: nb.profile.height(),
                    width_m: nb.profile.max_width(),
                    volume_m3: nb.profile.volume(),
                    label: Kind::Neighbour as u8,
                }
            }),
        }
    }

    /// Generates the cloud into `writer`, `threads` chunks at a time in parallel and written in
    /// order; `progress` is told the points written after each batch. Returns the points written.
    pub fn write(
        &self,
        writer: &mut dyn PointWriter,
        chunk_points: usize,
        threads: usize,
        progress: &dyn Fn(u64),
    ) -> Result<u64> {
        let size = chunk_points.max(1) as u64;
        let chunks = self.scene.points.div_ceil(size);
        let origin = crate::io::origin_near(self.scene.centre);
        let batch = (2 * threads.max(1)) as u64;
        let mut written = 0;
        let mut first = 0;
        while first < chunks {
            let last = (first + batch).min(chunks);
            let made: Vec<PointChunk> = (first..last)
                .into_par_iter()
                .map(|i| {
                    let mut c = PointChunk {
                        seq: i,
                        origin,
                        ..PointChunk::default()
                    };
                    self.scene.chunk(i, size, &mut c);
                    c
                })
                .collect();
            for c in &made {
                writer.write(c)?;
                written += c.len() as u64;
            }
            progress(written);
            first = last;
        }
        Ok(written)
    }
}

/// The built-in example profile: a Bagan-style stepped pagoda (three square terraces, an
/// octagonal drum, a bell and a spire), 24 m high.
pub fn example_profile() -> Profile {
    let tier = |shape, from_m, to_m, width_bottom_m, width_top_m| Tier {
        shape,
        from_m,
        to_m,
        width_bottom_m,
        width_top_m,
    };
    Profile {
        name: "zedi example pagoda (Bagan style)".into(),
        tiers: vec![
            tier(Shape::Square, 0.0, 2.5, 20.0, 20.0),
            tier(Shape::Square, 2.5, 5.0, 16.0, 16.0),
            tier(Shape::Square, 5.0, 7.5, 12.0, 12.0),
            tier(Shape::Octagon, 7.5, 9.0, 10.0, 9.0),
            tier(Shape::Circle, 9.0, 15.0, 8.0, 4.5),
            tier(Shape::Circle, 15.0, 24.0, 2.5, 0.0),
        ],
    }
}
