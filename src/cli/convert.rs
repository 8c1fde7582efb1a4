//! `zedi convert`: stream one format into another.

use anyhow::{bail, Result};

use super::{args::ConvertArgs, args::PlyCoordsArg, Global, Usage};
use zedi::io::write::{self, OutFormat, PlyCoords, WriteOptions};
use zedi::stream::{for_each_chunk, progress};

pub(crate) fn run(g: &Global, a: &ConvertArgs) -> Result<()> {
    let Some(format) = OutFormat::from_path(&a.output) else {
        return Err(Usage(format!(
            "{}: unknown output format: use the extension .ply, .las, .laz, .xyz, .txt or .csv",
            a.output.display()
        ))
        .into());
    };
    if let Some(s) = a.las_scale {
        zedi::limits::LAS_SCALE.check_option(s).map_err(Usage)?;
    }
    zedi::io::guard::note_input(&a.input);
    zedi::io::guard::check_output(&a.output)?;
    if a.output.exists() && !a.force {
        bail!(
            "{}: already exists; pass --force to replace it",
            a.output.display()
        );
    }
    let source = zedi::io::open(&a.input)?;
    source.meta().warnings.iter().for_each(|w| g.warn(w));
    let opts = WriteOptions {
        ply_coords: a.ply_coords.map(|c| match c {
            PlyCoordsArg::Float => PlyCoords::Float,
            PlyCoordsArg::Double => PlyCoords::Double,
        }),
        las_scale: a.las_scale,
        las_version: a
            .las_version
            .as_deref()
            .map(|v| {
                parse_las_version(v).ok_or_else(|| {
                    Usage(format!(
                        "--las-version '{v}': expected 1.0, 1.1, 1.2, 1.3 or 1.4"
                    ))
                })
            })
            .transpose()?,
        point_format: match a.point_format {
            Some(p) if p > 10 => {
                return Err(Usage(format!("--point-format {p}: LAS point formats are 0–10")).into())
            }
            p => p,
        },
        srs: None,
    };
    let las_out = matches!(format, OutFormat::Las | OutFormat::Laz);
    if !las_out && (opts.las_version.is_some() || opts.point_format.is_some()) {
        return Err(
            Usage("--las-version and --point-format need a .las or .laz output".into()).into(),
        );
    }
    let mut writer = write::create(&a.output, format, source.meta(), &opts)?;
    let mut stream = g.stream.clone();
    stream.columns.las_records = las_out;
    progress::plan_passes(1);
    progress::reading(&format!("converting to {}", a.output.display()));
    let summary = for_each_chunk(source.as_ref(), &stream, |c| writer.write(c))?;
    if summary.points == 0 {
        return Err(zedi::Error::NoPoints {
            path: a.input.clone(),
        }
        .into());
    }
    writer.warnings().iter().for_each(|w| g.warn(w));
    let n = writer.finish()?;
    if summary.nonfinite > 0 {
        g.warn(&format!(
            "{}: skipped {} points with non-finite coordinates",
            a.input.display(),
            summary.nonfinite
        ));
    }
    g.debug(&format!("{}: wrote {n} points", a.output.display()));
    Ok(())
}

/// "1.4" → (1, 4), for versions 1.0–1.4.
fn parse_las_version(v: &str) -> Option<(u8, u8)> {
    let (major, minor) = v.trim().split_once('.')?;
    let v = (major.parse().ok()?, minor.parse().ok()?);
    (v.0 == 1 && v.1 <= 4).then_some(v)
}
