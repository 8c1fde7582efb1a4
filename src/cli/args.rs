//! Command-line arguments (clap derive). Help text here is the user's manual: every option says
//! what it does and its default.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

/// Measure how much of a damaged monument is missing, from its drone point cloud.
///
/// zedi reads PLY (ascii and binary), LAS, LAZ and XYZ text clouds as a stream of chunks, so
/// memory stays bounded whatever the file's size.
#[derive(Debug, Parser)]
#[command(name = "zedi", version, propagate_version = true, max_term_width = 100)]
pub(crate) struct Cli {
    /// Worker threads for decoding and processing [default: all cores].
    #[arg(long, global = true, value_name = "N")]
    pub(crate) threads: Option<usize>,

    /// Print nothing on stderr but errors (no progress bar, no warnings).
    #[arg(short, long, global = true)]
    pub(crate) quiet: bool,

    /// Print details of what is done on stderr (repeat for more).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    pub(crate) verbose: u8,

    /// What to do with points whose coordinates are NaN or infinite: `skip` drops them and
    /// reports how many on stderr; `reject` stops with an error at the first one.
    #[arg(long, global = true, value_enum, default_value_t = NonFiniteArg::Skip)]
    pub(crate) nonfinite: NonFiniteArg,

    /// Points per chunk of the stream. Memory in flight is about
    /// (threads + 1) × chunk × 12–21 bytes.
    #[arg(long, global = true, value_name = "N", default_value_t = zedi::stream::DEFAULT_CHUNK_POINTS)]
    pub(crate) chunk_points: usize,

    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Debug, Subcommand)]
pub(crate) enum Command {
    /// Describe a point cloud: format, point count, properties, bounds, read speed.
    ///
    /// The bounds and count come from reading every point (not from the header), so `info` is
    /// also a check that the file is whole.
    Info(InfoArgs),
    /// Convert a point cloud to PLY, LAS, LAZ or XYZ (format from OUT's extension).
    ///
    /// Coordinates, colour, intensity and classification are kept. The output is written to a
    /// temporary file beside OUT and renamed when complete.
    Convert(ConvertArgs),
}

#[derive(Debug, Args)]
pub(crate) struct InfoArgs {
    /// The point cloud (.ply, .las, .laz, .xyz; recognised by content, not extension).
    pub(crate) file: PathBuf,

    /// Print one JSON object on stdout instead of text.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Debug, Args)]
pub(crate) struct ConvertArgs {
    /// Input point cloud.
    pub(crate) input: PathBuf,

    /// Output file: .ply (binary little-endian), .las, .laz, or .xyz/.txt/.csv (text).
    pub(crate) output: PathBuf,

    /// Replace OUT if it exists [default: refuse].
    #[arg(long)]
    pub(crate) force: bool,

    /// PLY output coordinate type [default: float when the input stores floats, else double].
    #[arg(long, value_enum, value_name = "TYPE")]
    pub(crate) ply_coords: Option<PlyCoordsArg>,

    /// LAS/LAZ output scale in the cloud's units [default: the input's LAS scale, else 0.001].
    #[arg(long, value_name = "S")]
    pub(crate) las_scale: Option<f64>,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub(crate) enum NonFiniteArg {
    /// Drop such points and count them.
    Skip,
    /// Fail at the first such point.
    Reject,
}

impl From<NonFiniteArg> for zedi::stream::NonFinite {
    fn from(a: NonFiniteArg) -> Self {
        match a {
            NonFiniteArg::Skip => zedi::stream::NonFinite::Skip,
            NonFiniteArg::Reject => zedi::stream::NonFinite::Reject,
        }
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub(crate) enum PlyCoordsArg {
    /// 32-bit floats.
    Float,
    /// 64-bit floats.
    Double,
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn clap_definition_is_consistent() {
        Cli::command().debug_assert();
    }
}
