//! `zedi volume`: the slice integrator on a cleaned structure.

use anyhow::Result;

use super::args::{AreaArg, VolumeArgs, VolumeOptions};
use super::clean::memory_option;
use super::{print, Global, Usage};
use zedi::volume::{self, AreaMethod, VolumeParams};

/// The integrator's parameters of the command line, checked.
pub(crate) fn volume_params(o: &VolumeOptions, memory: u64) -> Result<VolumeParams> {
    for (v, name) in [(o.slice, "--slice"), (o.cell, "--cell")] {
        if let Some(v) = v {
            if !(v.is_finite() && v > 0.0) {
                return Err(Usage(format!("{name} must be a positive number, not {v}")).into());
            }
        }
    }
    if let Some(b) = o.bridge {
        if !(b.is_finite() && (0.0..=1e4).contains(&b)) {
            return Err(Usage(format!("--bridge must be a number in [0, 10000], not {b}")).into());
        }
    }
    if o.closing > 16 {
        return Err(Usage(format!(
            "--closing must be at most 16 cells, not {}",
            o.closing
        ))
        .into());
    }
    Ok(VolumeParams {
        cell_m: o.cell,
        slice_m: o.slice,
        area: match o.area {
            AreaArg::Raster => AreaMethod::Raster,
            AreaArg::Convex => AreaMethod::Convex,
            AreaArg::Alpha => AreaMethod::Alpha,
        },
        closing: o.closing,
        bridge_m: o.bridge,
        memory_bytes: memory,
        ..VolumeParams::default()
    })
}

pub(crate) fn run(g: &Global, a: &VolumeArgs) -> Result<()> {
    let memory = memory_option(&a.memory)?;
    let params = volume_params(&a.opts, memory)?;
    let source = zedi::io::open(&a.input)?;
    source.meta().warnings.iter().for_each(|w| g.warn(w));
    let points = zedi::stream::Streamed {
        source: source.as_ref(),
        opts: &g.stream,
    };
    let m = volume::measure(&points, &params, None)?;
    m.warnings.iter().for_each(|w| g.warn(w));
    let r = volume::report(&m, params.area);
    if a.json {
        let mut json = serde_json::to_value(&r)?;
        json["stages"] = serde_json::to_value(&m.stages)?;
        json["peak_rss_bytes"] = serde_json::json!(zedi::memory::peak_rss_bytes());
        json["zedi_version"] = serde_json::json!(env!("CARGO_PKG_VERSION"));
        return print(&(serde_json::to_string_pretty(&json)? + "\n"));
    }
    let spacing = r
        .spacing_m
        .map_or("not measured".into(), |s| format!("{s:.4}"));
    print(&format!(
        "volume {:.6} ({} points, height {:.4}, {} slices of {:.4}, cells {:.4}, area {:?}, spacing {spacing})\n",
        r.volume_m3, r.points, r.height_m, r.slices, r.slice_m, r.cell_m, r.area_method
    ))
}
