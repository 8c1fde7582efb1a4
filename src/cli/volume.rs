//! `zedi volume`: the slice integrator on a cleaned structure.

use anyhow::Result;

use super::args::{AreaArg, VolumeArgs, VolumeOptions};
use super::clean::{cloud_units, memory_option, units_option};
use super::{print, Global, Usage};
use zedi::io::units::{in_metres, CloudUnits};
use zedi::volume::{self, AreaMethod, VolumeParams};

/// The integrator's parameters of the command line, checked, in metres: the lengths given are
/// in the cloud's `units`.
pub(crate) fn volume_params(
    o: &VolumeOptions,
    memory: u64,
    u: &CloudUnits,
) -> Result<VolumeParams> {
    use zedi::limits as l;
    for (r, v) in [
        (l::SLICE, o.slice),
        (l::CELL, o.cell),
        (l::BRIDGE, o.bridge),
        (l::CLOSING, Some(o.closing as f64)),
    ] {
        if let Some(v) = v {
            r.check_option(v).map_err(Usage)?;
        }
    }
    Ok(VolumeParams {
        cell_m: o.cell.map(|v| u.h(v)),
        slice_m: o.slice.map(|v| u.v(v)),
        area: match o.area {
            AreaArg::Raster => AreaMethod::Raster,
            AreaArg::Convex => AreaMethod::Convex,
            AreaArg::Alpha => AreaMethod::Alpha,
        },
        closing: o.closing,
        bridge_m: o.bridge.map(|v| u.h(v)),
        memory_bytes: memory,
        ..VolumeParams::default()
    })
}

pub(crate) fn run(g: &Global, a: &VolumeArgs) -> Result<()> {
    let memory = memory_option(&a.memory)?;
    volume_params(&a.opts, memory, &CloudUnits::metres())?;
    units_option(&a.units)?;
    let source = zedi::io::open(&a.input)?;
    source.meta().warnings.iter().for_each(|w| g.warn(w));
    let units = cloud_units(g, &a.units, source.meta().srs.as_ref())?;
    let params = volume_params(&a.opts, memory, &units)?;
    let metric = in_metres(source.as_ref(), &units);
    let points = zedi::stream::Streamed {
        source: metric.as_ref(),
        opts: &g.stream,
    };
    // Bounds, spacing (unless both --cell and --slice are given) and occupancy.
    let spacing_pass = params.cell_m.is_none() || params.slice_m.is_none();
    zedi::stream::progress::plan_passes(2 + u32::from(spacing_pass));
    let m = volume::measure(&points, &params, None)?;
    m.warnings.iter().for_each(|w| g.warn(w));
    let r = volume::report(&m, params.area);
    g.debug(&super::explain::lattice_line(&r));
    if a.json {
        let mut json = serde_json::to_value(&r)?;
        json["units"] = serde_json::to_value(&units)?;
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
