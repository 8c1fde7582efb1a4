//! `zedi convert`: stream one format into another.

use anyhow::{bail, Result};

use super::{args::ConvertArgs, args::PlyCoordsArg, Global, Usage};
use zedi::io::write::{self, OutFormat, PlyCoords, WriteOptions};
use zedi::stream::for_each_chunk;

pub(crate) fn run(g: &Global, a: &ConvertArgs) -> Result<()> {
    let Some(format) = OutFormat::from_path(&a.output) else {
        return Err(Usage(format!(
            "{}: unknown output format: use the extension .ply, .las, .laz, .xyz, .txt or .csv",
            a.output.display()
        ))
        .into());
    };
    if let Some(s) = a.las_scale {
        if !(s.is_finite() && s > 0.0) {
            return Err(Usage(format!("--las-scale must be a positive number, not {s}")).into());
        }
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
    };
    let mut writer = write::create(&a.output, format, source.meta(), &opts)?;
    let summary = for_each_chunk(source.as_ref(), &g.stream, |c| writer.write(c))?;
    if summary.points == 0 {
        return Err(zedi::Error::NoPoints {
            path: a.input.clone(),
        }
        .into());
    }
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
