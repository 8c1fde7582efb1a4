//! The report's 3-D view: the kept points (a sample, in their colours), the placed reference as
//! a translucent solid with its edges, and the missing volume as red voxels, drawn by three.js
//! (vendored in `vendor/three/`, embedded in the page, loaded from a blob URL so the page works
//! from `file://` offline). Orbit, pan, zoom, reset and a toggle per layer.
//!
//! The missing voxels are drawn from the sample, not from the slices (which the report does not
//! keep): a voxel of the reference above the guard is missing when it lies outside the convex
//! outline of the sample's points inside the reference in its layer. It shows where the loss is;
//! the figure is the slices'.

use std::fmt::Write;

use serde_json::json;

use super::html::base64;
use super::sample::ViewSample;
use crate::pipeline::RunResult;
use crate::profile::Profile;
use crate::volume::hull::convex_hull;

/// three.js's module build, as distributed (see vendor/three/README.md).
const THREE: &str = include_str!("vendor/three/three.module.min.js");
/// The page's own script for the view.
const SCRIPT: &str = include_str!("view3d.js");
/// Voxels that would fill the reference: sets the missing voxels' size.
const VOXELS_IN_REFERENCE: f64 = 40_000.0;

/// The section of the view: a canvas, its controls, the data and the scripts.
pub(crate) fn section(r: &RunResult, profile: &Profile, sample: &ViewSample) -> String {
    let data = data(r, profile, sample);
    let mut s = String::from(
        "<div id=view3d class=view3d><canvas id=view3d-canvas width=1100 height=560></canvas>\
<div class=view3d-bar><label><input type=checkbox id=v3-points checked> kept points</label>\
<label><input type=checkbox id=v3-reference checked> reference (intact)</label>\
<label><input type=checkbox id=v3-missing checked> missing volume (red)</label>\
<button id=v3-reset type=button>reset view</button>\
<span class=muted id=v3-status>3-D view: loading…</span></div></div>",
    );
    let _ = write!(
        s,
        "<script type=application/json id=view3d-data>{data}</script>\
<script type=text/plain id=view3d-three>{THREE}</script><script>{SCRIPT}</script>"
    );
    s
}

/// The view's data: numbers only (no text from files), so it needs no escaping in the page.
fn data(r: &RunResult, profile: &Profile, sample: &ViewSample) -> String {
    let pl = &r.damage.placement;
    let rel = |p: &[f64; 3]| [p[0] - pl.center[0], p[1] - pl.center[1], p[2] - pl.base_z];
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in &sample.points {
        let q = rel(p);
        for a in 0..3 {
            lo[a] = lo[a].min(q[a]);
            hi[a] = hi[a].max(q[a]);
        }
    }
    if sample.points.is_empty() {
        (lo, hi) = ([0.0; 3], [1.0; 3]);
    }
    // Positions as 16-bit steps of the sample's box (0.4 mm over 25 m): 6 bytes a point.
    let mut pos = Vec::with_capacity(sample.points.len() * 6);
    for p in &sample.points {
        let q = rel(p);
        for a in 0..3 {
            let t = (q[a] - lo[a]) / (hi[a] - lo[a]).max(1e-9);
            pos.extend_from_slice(&((t * 65535.0).round() as u16).to_le_bytes());
        }
    }
    let rgb: Option<Vec<u8>> = sample
        .rgb
        .as_ref()
        .map(|c| c.iter().flat_map(|v| *v).collect());
    let (vs, origin, voxels) = missing_voxels(r, profile, sample);
    // Points drawn about as wide as the sample's spacing on the surface.
    let spacing = r.volume.spacing_m.unwrap_or(r.volume.cell_m / 4.0);
    let thin = (sample.seen as f64 / sample.points.len().max(1) as f64).sqrt();
    let tiers: Vec<_> = profile
        .tiers
        .iter()
        .map(|t| {
            json!({"shape": t.shape, "from": t.from_m, "to": t.to_m,
                   "w0": t.width_bottom_m, "w1": t.width_top_m})
        })
        .collect();
    json!({
        "count": sample.points.len(),
        "seen": sample.seen,
        "lo": lo,
        "hi": hi,
        "pos": base64(&pos),
        "rgb": rgb.map(|c| base64(&c)),
        "point_size": (spacing * thin * 1.3).clamp(0.005, 0.5),
        "yaw_deg": pl.yaw_deg,
        "tiers": tiers,
        "guard_m": r.damage.params.guard_m,
        "voxel_m": vs,
        "voxel_origin": origin,
        "voxels": base64(&voxels),
    })
    .to_string()
}

/// The missing voxels: side, the lower corner of voxel (0, 0, 0) in the reference's frame
/// (u along the faces, v across, height above the base), and (i, j, k) as 16-bit triples.
fn missing_voxels(
    r: &RunResult,
    profile: &Profile,
    sample: &ViewSample,
) -> (f64, [f64; 3], Vec<u8>) {
    let pl = &r.damage.placement;
    let vs = (profile.volume() / VOXELS_IN_REFERENCE)
        .cbrt()
        .max(r.volume.cell_m);
    let half = profile.max_width() / 2.0 * std::f64::consts::SQRT_2;
    let origin = [-half, -half, 0.0];
    let n = ((2.0 * half / vs).ceil() as usize).min(4000);
    let nz = ((profile.height() / vs).ceil() as usize).min(4000);
    let tolerance = r.damage.params.tolerance_m;
    let (sin, cos) = pl.yaw_deg.to_radians().sin_cos();
    // The sample's points inside the (grown) reference, per layer, in the frame.
    let mut layers: Vec<Vec<[f64; 2]>> = vec![Vec::new(); nz];
    for p in &sample.points {
        let (dx, dy, z) = (p[0] - pl.center[0], p[1] - pl.center[1], p[2] - pl.base_z);
        let (u, v) = (cos * dx + sin * dy, -sin * dx + cos * dy);
        let Some((shape, w)) = profile.section_at(z) else {
            continue;
        };
        if z >= 0.0 && shape.contains(w + 2.0 * tolerance, u, v) {
            layers[((z / vs) as usize).min(nz - 1)].push([u, v]);
        }
    }
    let mut out = Vec::new();
    for (k, layer) in layers.iter().enumerate() {
        let z = (k as f64 + 0.5) * vs;
        if z < r.damage.params.guard_m {
            continue;
        }
        let Some((shape, w)) = profile.section_at(z) else {
            continue;
        };
        let hull = if layer.len() >= 3 {
            convex_hull(layer)
        } else {
            Vec::new()
        };
        for j in 0..n {
            for i in 0..n {
                let (u, v) = (
                    origin[0] + (i as f64 + 0.5) * vs,
                    origin[1] + (j as f64 + 0.5) * vs,
                );
                if shape.contains(w, u, v) && !inside_convex(&hull, [u, v]) {
                    for c in [i, j, k] {
                        out.extend_from_slice(&(c as u16).to_le_bytes());
                    }
                }
            }
        }
    }
    (vs, origin, out)
}

/// Whether `p` lies inside the counter-clockwise convex polygon `hull` (false for fewer than
/// three vertices).
fn inside_convex(hull: &[[f64; 2]], p: [f64; 2]) -> bool {
    hull.len() >= 3
        && (0..hull.len()).all(|i| {
            let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
            (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= 0.0
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_vendored_module_is_three_and_safe_to_embed() {
        assert!(THREE.contains("const t=\"170\""), "three.js r170");
        // Inside a <script> element, only "</script" or "<!--" could end or confuse it.
        assert!(!THREE.to_ascii_lowercase().contains("</script"));
        assert!(!THREE.contains("<!--"));
        assert!(!SCRIPT.to_ascii_lowercase().contains("</script"));
    }

    #[test]
    fn inside_convex_square() {
        let sq = convex_hull(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        assert!(inside_convex(&sq, [0.5, 0.5]));
        assert!(!inside_convex(&sq, [1.5, 0.5]));
        assert!(!inside_convex(&[], [0.0, 0.0]));
    }
}
