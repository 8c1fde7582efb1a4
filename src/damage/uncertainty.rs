//! The uncertainty of the damage figure: the figure ± the root sum of squares of its changes
//! when each judgement call of the method is varied within its plausible range (see
//! docs/method.md): the lattice (twice as coarse), the tolerance (halved, doubled), the
//! placement (yaw ± 1°, centre ± one cell along x and y), the guard (+ 0.5 m), the plane
//! distance and the cluster distance (halved, doubled), plus a floor for what those do not
//! cover.

use serde::Serialize;

use crate::clean::Kept;
use crate::damage::{close_along, figures, Damage, DamageParams, Placement};
use crate::error::Result;
use crate::profile::Profile;
use crate::volume::{Measured, VolumeParams};

/// Share of the volume closed along the reference (`damage::close_along`) that the interval
/// allows the figure to be off by. Measured: a 10 M-point bulbous stupa, intact, with 30 holes
/// had 15.5 % of its volume closed so and read 1.72 points high (11 %); at 0.15–2.5 M points
/// the runs with holes were within 1.2 points. It also stands for the placement's variations,
/// which are measured on the sections closed along the placement found, not their own.
pub const ALONG_ERROR_SHARE: f64 = 0.15;
/// Floor of the uncertainty half-width, percentage points: the spread of the estimate over
/// seeds of one scene, which the sensitivities do not see (measured, docs/method.md).
pub const INTERVAL_FLOOR_PP: f64 = 0.3;

/// One sensitivity of the damage figure.
#[derive(Debug, Clone, Serialize)]
pub struct Sensitivity {
    /// What was varied.
    pub varied: &'static str,
    /// The largest change of the damage figure, percentage points.
    pub change_pp: f64,
}

/// The sensitivities of the damage figure and the interval's half-width they give.
pub struct Uncertainty {
    /// The sensitivities behind the interval.
    pub sensitivities: Vec<Sensitivity>,
    /// Half-width of the interval, percentage points.
    pub half: f64,
}

/// The damage figure's sensitivities to the method's judgement calls (`damage` found with
/// `placement` and `params` on `m`; `figures`: those of its `variants`, which `compare` gives),
/// their root sum of squares and the floor: the interval's half-width.
pub fn uncertainty(
    m: &Measured,
    kept: &Kept,
    profile: &Profile,
    (placement, params, damage): (&Placement, &DamageParams, &Damage),
    vp: &VolumeParams,
    figures: &[f64],
) -> Result<Uncertainty> {
    let along_m3 = damage.along_m3;
    let mut sensitivities = sensitivities(
        m,
        kept,
        profile,
        (placement, params),
        vp,
        figures,
        damage.damage_percent,
    )?;
    sensitivities.push(Sensitivity {
        varied: "unseen surface closed along the reference",
        change_pp: ALONG_ERROR_SHARE * 100.0 * along_m3
            / damage.reference_volume_m3.max(f64::MIN_POSITIVE),
    });
    let half = sensitivities
        .iter()
        .map(|s| s.change_pp * s.change_pp)
        .sum::<f64>()
        .sqrt()
        + INTERVAL_FLOOR_PP;
    Ok(Uncertainty {
        sensitivities,
        half,
    })
}

impl Uncertainty {
    /// [lo, hi] of `damage`'s figure: within [0, 100], but always holding the figure itself
    /// (noise can put it below 0). Its low end also holds the figure with the open slabs'
    /// damage taken as holes.
    pub fn interval(&self, damage: &Damage) -> [f64; 2] {
        let (d, half) = (damage.damage_percent, self.half);
        [
            (d - half.max(damage.open_pp())).clamp(0.0, 100.0).min(d),
            (d + half).clamp(0.0, 100.0).max(d),
        ]
    }
}

/// The variations of the placement, the tolerance and the guard, in the order `sensitivities`
/// reads their figures (`cell`: the lattice's; `plane_distance`: the ground plane's, when
/// there is one). Their figures come from one pass over the slabs (`damage::compare`: each
/// cell's solid share computed once per slab, the sums once per placement and tolerance, the
/// guard only re-adds them).
pub fn variants(
    pl: &Placement,
    params: &DamageParams,
    cell: f64,
    plane_distance: Option<f64>,
) -> Vec<(Placement, DamageParams)> {
    let mut variants: Vec<(Placement, DamageParams)> = Vec::new();
    // Tolerance halved and doubled.
    for f in [0.5, 2.0] {
        let q = DamageParams {
            tolerance_m: params.tolerance_m * f,
            ..*params
        };
        variants.push((*pl, q));
    }
    // Yaw ± 1°, centre ± one cell along x and y.
    for dyaw in [-1.0, 1.0] {
        let q = Placement {
            yaw_deg: pl.yaw_deg + dyaw,
            ..*pl
        };
        variants.push((q, *params));
    }
    for (dx, dy) in [(cell, 0.0), (-cell, 0.0), (0.0, cell), (0.0, -cell)] {
        let q = Placement {
            center: [pl.center[0] + dx, pl.center[1] + dy],
            ..*pl
        };
        variants.push((q, *params));
    }
    // The guard + 0.5 m; the plane distance moves the ground cut, which the guard follows one
    // for one.
    let guard = |g: f64| DamageParams {
        guard_m: g,
        ..*params
    };
    variants.push((*pl, guard(params.guard_m + 0.5)));
    if let Some(pd) = plane_distance {
        for dg in [-pd / 2.0, pd] {
            variants.push((*pl, guard((params.guard_m + dg).max(0.0))));
        }
    }
    variants
}

/// The damage figure's changes under each variation of the method's judgement calls: those
/// of `variants` from their `figures`; the coarser lattice and the cluster distance are
/// measurements of their own.
fn sensitivities(
    m: &Measured,
    kept: &Kept,
    profile: &Profile,
    (pl, params): (&Placement, &DamageParams),
    vp: &VolumeParams,
    figures: &[f64],
    d: f64,
) -> Result<Vec<Sensitivity>> {
    let mut coarse = m.coarsened(2, vp.closing);
    close_along(&mut coarse, profile, pl, params.guard_m / 2.0);
    let coarse_d = figure_at(&coarse, profile, pl, params);
    let grid = (coarse_d - d).abs();
    drop(coarse);
    // The monument the cleaning finds at half and twice its cluster distance, measured on the
    // lattice twice as coarse against the monument on it (an eighth of the cells: a variant
    // differs by the few points the distance joins or parts).
    let mut cluster = 0.0f64;
    for (_, points, same) in kept.variants() {
        if same {
            continue;
        }
        let mut mv = m.other_points_coarsened(&points, 2, vp.closing)?;
        close_along(&mut mv, profile, pl, params.guard_m / 2.0);
        cluster = cluster.max((figure_at(&mv, profile, pl, params) - coarse_d).abs());
    }
    let change: Vec<f64> = figures.iter().map(|f| (f - d).abs()).collect();
    let most = |r: std::ops::Range<usize>| {
        change
            .get(r)
            .map_or(0.0, |c| c.iter().copied().fold(0.0, f64::max))
    };
    Ok(vec![
        Sensitivity {
            varied: "plane distance halved or doubled",
            change_pp: most(9..11),
        },
        Sensitivity {
            varied: "lattice twice as coarse",
            change_pp: grid,
        },
        Sensitivity {
            varied: "tolerance halved or doubled",
            change_pp: most(0..2),
        },
        Sensitivity {
            varied: "yaw ± 1°, centre ± 1 cell",
            change_pp: most(2..8),
        },
        Sensitivity {
            varied: "guard + 0.5 m",
            change_pp: most(8..9),
        },
        Sensitivity {
            varied: "cluster distance halved or doubled",
            change_pp: cluster,
        },
    ])
}

/// The damage figure of `m` at `pl` with `params`.
fn figure_at(m: &Measured, profile: &Profile, pl: &Placement, params: &DamageParams) -> f64 {
    figures(m, profile, &[(*pl, *params)])[0]
}
