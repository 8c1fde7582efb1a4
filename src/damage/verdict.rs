//! The run's verdict: every run checks its own evidence and says whether its figure can be
//! trusted (`ok`), should not be acted on without a look (`unreliable`, exit code 5), or could
//! not be made (`failed`). A confident wrong number is the worst outcome of a damage survey,
//! so each check that fails adds a reason with a code (stable, for scripts) and a sentence.

use serde::Serialize;

/// The run's status.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Every check passed.
    Ok,
    /// A figure was made, but the evidence behind it is weak: see the reasons.
    Unreliable,
    /// No figure could be made.
    Failed,
}

/// One failed check.
#[derive(Debug, Clone, Serialize)]
pub struct Reason {
    /// Stable code (docs/formats.md lists them).
    pub code: &'static str,
    /// What was measured, against what limit, in words.
    pub message: String,
}

/// A status and its reasons.
#[derive(Debug, Clone, Serialize)]
pub struct Verdict {
    /// `ok` or `unreliable` (a failed run has no report of its own; a survey records it).
    pub status: Status,
    /// Why it is not `ok` (empty when it is).
    pub reasons: Vec<Reason>,
}

/// What the checks look at, gathered by the pipeline.
#[derive(Debug, Clone)]
pub struct Evidence {
    /// Points kept as the monument.
    pub kept: u64,
    /// Points above the ground in the ROI, after outliers (what the monument could have been).
    pub candidates: u64,
    /// Whether a ground plane was found (or the base given).
    pub base_known: bool,
    /// RMS misfit of measured − reference half-widths.
    pub width_residual_m: f64,
    /// Tolerance of the comparison.
    pub tolerance_m: f64,
    /// The reference's widest width.
    pub reference_width_m: f64,
    /// Cell side of the lattice.
    pub cell_m: f64,
    /// Share of the measured band cells that hold no point (bridged openings).
    pub bridged_share: f64,
    /// Damage found in slabs whose outline stayed open, percentage points.
    pub open_pp: f64,
    /// Whether the placed centre lies inside the measured structure's footprint.
    pub center_on_structure: bool,
    /// Whether the structure reaches the cloud's edge in x or y.
    pub at_cloud_edge: bool,
    /// Half-width of the interval, percentage points.
    pub half_width_pp: f64,
}

/// Monument points kept below this share of the candidates: it broke into clusters (the
/// reported case kept 3 %; a site box on a mosaic holds trees and neighbours, so 50 % is normal).
pub const KEPT_SHARE: f64 = 0.2;
/// Width residual above this many tolerances: the profile does not fit this monument.
pub const RESIDUAL_TOLERANCES: f64 = 2.0;
/// Cells wider than this share of the reference's width: too coarse to see a tier.
pub const CELL_SHARE: f64 = 0.05;
/// Bridged openings above this share of the surface: too much of it was not seen.
pub const BRIDGED_SHARE: f64 = 0.25;
/// More damage than this, in points, found in open slabs: the figure may count holes.
pub const OPEN_PP: f64 = 1.0;
/// An interval wider than ± this many points says the figure is not pinned down.
pub const HALF_WIDTH_PP: f64 = 5.0;

/// The verdict on `e`.
pub fn judge(e: &Evidence) -> Verdict {
    let mut reasons = Vec::new();
    let mut fail = |code, message: String| reasons.push(Reason { code, message });
    let kept = e.kept as f64 / e.candidates.max(1) as f64;
    if kept < KEPT_SHARE {
        fail(
            "fragmented",
            format!(
                "the monument kept {} of {} points above the ground ({:.0} %, under {:.0} %): it broke into clusters or stands among other structures",
                e.kept,
                e.candidates,
                100.0 * kept,
                100.0 * KEPT_SHARE
            ),
        );
    }
    if !e.base_known {
        fail(
            "no_ground",
            "no ground plane was found: the base is a guess (give --base-z)".into(),
        );
    }
    if e.width_residual_m > RESIDUAL_TOLERANCES * e.tolerance_m {
        fail(
            "profile_misfit",
            format!(
                "the measured widths differ from the reference's by {:.3} m RMS where the monument stands intact, over {RESIDUAL_TOLERANCES} × the tolerance {:.3} m: the reference may not be this monument's",
                e.width_residual_m, e.tolerance_m
            ),
        );
    }
    if e.cell_m > CELL_SHARE * e.reference_width_m {
        fail(
            "too_sparse",
            format!(
                "the cloud is too sparse for this monument: cells of {:.3} m (4 point spacings) are over {:.0} % of its {:.2} m width",
                e.cell_m,
                100.0 * CELL_SHARE,
                e.reference_width_m
            ),
        );
    }
    if e.bridged_share > BRIDGED_SHARE {
        fail(
            "surface_gaps",
            format!(
                "{:.0} % of the monument's surface holds no point (over {:.0} %): holes in the scan were bridged",
                100.0 * e.bridged_share,
                100.0 * BRIDGED_SHARE
            ),
        );
    }
    if e.open_pp > OPEN_PP {
        fail(
            "open_outlines",
            format!(
                "{:.1} points of the damage lie in sections whose outline stays open (over {OPEN_PP}): an opening wider than the bridge, a hole in the scan or a break whose fracture surface was not scanned, cannot be told apart",
                e.open_pp
            ),
        );
    }
    if !e.center_on_structure {
        fail(
            "placement_off_structure",
            "the reference's centre lies outside the measured structure's footprint".into(),
        );
    }
    if e.at_cloud_edge {
        fail(
            "cut_by_edge",
            "the monument reaches the cloud's edge: part of it may be outside the survey".into(),
        );
    }
    if e.half_width_pp > HALF_WIDTH_PP {
        fail(
            "wide_interval",
            format!(
                "the figure moves by ± {:.1} points when the method's judgement calls vary (over ± {HALF_WIDTH_PP})",
                e.half_width_pp
            ),
        );
    }
    let status = if reasons.is_empty() {
        Status::Ok
    } else {
        Status::Unreliable
    };
    Verdict { status, reasons }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn good() -> Evidence {
        Evidence {
            kept: 90,
            candidates: 100,
            base_known: true,
            width_residual_m: 0.03,
            tolerance_m: 0.2,
            reference_width_m: 20.0,
            cell_m: 0.1,
            bridged_share: 0.02,
            open_pp: 0.2,
            center_on_structure: true,
            at_cloud_edge: false,
            half_width_pp: 0.5,
        }
    }

    #[test]
    fn good_evidence_is_ok() {
        let v = judge(&good());
        assert_eq!(v.status, Status::Ok);
        assert!(v.reasons.is_empty());
    }

    #[test]
    fn each_check_gives_its_code() {
        type Spoil = Box<dyn Fn(&mut Evidence)>;
        let cases: Vec<(&str, Spoil)> = vec![
            ("fragmented", Box::new(|e| e.kept = 10)),
            ("no_ground", Box::new(|e| e.base_known = false)),
            ("profile_misfit", Box::new(|e| e.width_residual_m = 8.8)),
            ("too_sparse", Box::new(|e| e.cell_m = 1.5)),
            ("surface_gaps", Box::new(|e| e.bridged_share = 0.3)),
            ("open_outlines", Box::new(|e| e.open_pp = 1.5)),
            (
                "placement_off_structure",
                Box::new(|e| e.center_on_structure = false),
            ),
            ("cut_by_edge", Box::new(|e| e.at_cloud_edge = true)),
            ("wide_interval", Box::new(|e| e.half_width_pp = 7.0)),
        ];
        for (code, spoil) in cases {
            let mut e = good();
            spoil(&mut e);
            let v = judge(&e);
            assert_eq!(v.status, Status::Unreliable, "{code}");
            let codes: Vec<_> = v.reasons.iter().map(|r| r.code).collect();
            assert_eq!(codes, vec![code]);
        }
    }
}
