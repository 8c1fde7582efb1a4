//! The run's report: `report.json` for machines (stable keys, docs/formats.md), `slices.csv`,
//! and `report.html` for people (self-contained: inline SVG charts and PNG views, no network).

pub mod html;
pub mod sample;
pub(crate) mod svg;
mod view3d;

use serde_json::{json, Value};

use crate::pipeline::RunResult;

/// The report's JSON.
pub fn to_json(r: &RunResult, input: &str, reference: &str, params: Value) -> Value {
    let d = &r.damage;
    let c = &r.clean;
    json!({
        "zedi_version": env!("CARGO_PKG_VERSION"),
        "input": input,
        "reference": reference,
        "status": r.verdict.status,
        "reasons": r.verdict.reasons,
        "damage_percent": d.damage_percent,
        "damage_percent_interval": r.interval,
        "volume_m3": d.remaining_volume_m3,
        "reference_volume_m3": d.reference_volume_m3,
        "damaged_volume_m3": d.damaged_volume_m3,
        "closed_along_reference_m3": d.along_m3,
        "height_m": d.height_m,
        "measured_volume_m3": r.volume.volume_m3,
        "points": {
            "input": c.points_in,
            "roi": c.points_roi,
            "denoised": c.points_roi.saturating_sub(c.outliers),
            "ground": c.ground,
            "structure": c.points_kept,
        },
        "plane": c.plane.as_ref().map(|p| json!({
            "normal": p.normal,
            "offset": p.offset,
            "inliers": p.inliers,
            "rms_m": p.rms_m,
            "tilt_deg": p.tilt_deg,
        })),
        "placement": d.placement,
        "tiers": d.tiers,
        "pixel_fill": d.pixel_fill,
        "rectangle": d.rectangle,
        "uncertainty": r.sensitivities,
        "methods": methods(r),
        "hough": r.hough.as_ref().map(|h| json!({
            "apex": h.apex,
            "apex_residual_m": h.apex_residual_m,
            "base_z": h.base_z,
            "intact_height_m": h.intact_height_m,
            "missing_height_m": h.missing_height_m,
            "damage_percent": h.damage_percent,
            "lines": h.lines.len(),
            "apex_lines": h.apex_lines.len(),
            "seconds": h.seconds,
        })),
        "lattice": {
            "cell_m": r.volume.cell_m,
            "slice_m": r.volume.slice_m,
            "spacing_m": r.volume.spacing_m,
            "tolerance_m": d.params.tolerance_m,
            "guard_m": d.params.guard_m,
            "bridge_m": r.volume.bridge_m,
            "fitted_to_memory": r.volume.fitted_to_memory,
        },
        "stages": r.stages,
        "peak_rss_bytes": crate::memory::peak_rss_bytes(),
        "warnings": r.warnings,
        "units": r.units,
        "parameters": used_params(r, params),
        "parameters_used": parameters_used(r),
    })
}

/// The run's parameters: the cleaning's as used (measured where they were derived), beside the
/// cleaning's as requested.
fn used_params(r: &RunResult, mut params: Value) -> Value {
    params["requested_clean"] = params["clean"].take();
    params["clean"] = json!(r.clean.params);
    params
}

/// Every data-dependent value the run used, with where it came from.
pub fn parameters_used(r: &RunResult) -> Value {
    let mut v: Vec<Value> = r.clean.choices.iter().map(|c| json!(c)).collect();
    let lattice = |given: bool, what: f64| {
        if given {
            ("given", "given".to_string())
        } else {
            (
                "measured",
                format!(
                    "{what} × the measured point spacing {}",
                    r.volume
                        .spacing_m
                        .map_or("(unmeasured: the default)".into(), |s| format!("{s:.4}"))
                ),
            )
        }
    };
    let d = &r.damage.params;
    let rows = [
        (
            "cell_m",
            r.volume.cell_m,
            lattice(r.given.cell, crate::volume::CELL_SPACINGS),
        ),
        (
            "slice_m",
            r.volume.slice_m,
            lattice(r.given.slice, crate::volume::SLICE_SPACINGS),
        ),
        (
            "tolerance_m",
            d.tolerance_m,
            if r.given.tolerance {
                ("given", "given".to_string())
            } else {
                (
                    "measured",
                    format!("{} cells", crate::pipeline::TOLERANCE_CELLS),
                )
            },
        ),
        (
            "guard_m",
            d.guard_m,
            (
                "measured",
                "tan(tilt) × half-diagonal + plane distance + 2 slabs".to_string(),
            ),
        ),
        (
            "bridge_m",
            r.volume.bridge_m,
            ("measured", r.volume.bridge_why.clone()),
        ),
    ];
    for (name, value, (from, why)) in rows {
        v.push(json!({"name": name, "value": value, "from": from, "why": why}));
    }
    json!(v)
}

/// The damage figures side by side, with the seconds each method took after cleaning.
fn methods(r: &RunResult) -> Value {
    let d = &r.damage;
    let mut v = vec![
        json!({"method": "slices", "damage_percent": d.damage_percent, "seconds": r.slice_seconds}),
        json!({"method": "pixel_fill", "damage_percent": d.pixel_fill.damage_percent}),
        json!({"method": "rectangle", "damage_percent": d.rectangle.damage_percent}),
    ];
    if let Some(h) = &r.hough {
        v.push(
            json!({"method": "hough", "damage_percent": h.damage_percent, "seconds": h.seconds}),
        );
    }
    Value::Array(v)
}

/// `slices.csv`: one row per slab of the reference's height.
pub fn to_csv(r: &RunResult) -> String {
    let mut s = String::from(
        "from_m,to_m,reference_area_m2,measured_area_m2,inside_area_m2,reference_volume_m3,remaining_volume_m3,extrapolated,open\n",
    );
    for row in &r.damage.slabs {
        s += &format!(
            "{:.4},{:.4},{:.4},{:.4},{:.4},{:.5},{:.5},{},{}\n",
            row.from_m,
            row.to_m,
            row.reference_area_m2,
            row.measured_area_m2,
            row.inside_area_m2,
            row.reference_volume_m3,
            row.remaining_volume_m3,
            row.extrapolated,
            row.open
        );
    }
    s
}
