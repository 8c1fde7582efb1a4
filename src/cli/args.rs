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
    /// Worker threads for decoding and processing, 1–1024 [default: all cores].
    #[arg(long, global = true, value_name = "N")]
    pub(crate) threads: Option<usize>,

    /// Print nothing on stderr but errors (no progress line, no warnings). The progress line is
    /// drawn only when stderr is a terminal: it names the stage and the pass over the input
    /// ("reading 1/2: bounds and sample") and the points read a second.
    #[arg(short, long, global = true)]
    pub(crate) quiet: bool,

    /// Print on stderr what each stage decided, one line each: the ROI, the ground plane and its
    /// inliers, the parameters measured from the data, outliers, clusters, the lattice, the
    /// placement, the figure and its status (docs/report.md); and an internal error's full
    /// message, for bug reports.
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    pub(crate) verbose: u8,

    /// What to do with points whose coordinates are NaN or infinite: `skip` drops them and
    /// reports how many on stderr; `reject` stops with an error at the first one.
    #[arg(long, global = true, value_enum, default_value_t = NonFiniteArg::Skip)]
    pub(crate) nonfinite: NonFiniteArg,

    /// Points per chunk of the stream, 1–16777216. Memory in flight is about
    /// (threads + 1) × chunk × 12–69 bytes, and must fit in a quarter of --memory (1 GiB for
    /// commands without it) [default: 262144, fewer when that does not fit].
    #[arg(long, global = true, value_name = "N")]
    pub(crate) chunk_points: Option<usize>,

    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Debug, Subcommand)]
pub(crate) enum Command {
    /// Describe a point cloud: format, point count, properties, bounds, CRS, read speed.
    ///
    /// The bounds and count come from reading every point (not from the header), so `info` is
    /// also a check that the file is whole; --summary answers from the header alone.
    Info(InfoArgs),
    /// Convert a point cloud to PLY, LAS, LAZ or XYZ (format from OUT's extension).
    ///
    /// LAS/LAZ from LAS/LAZ keeps the version, point format, every field of every point, the
    /// extra bytes and the CRS; a chosen --las-version/--point-format, or another format, warns
    /// about what it cannot hold. The output is written to a temporary file beside OUT and
    /// renamed when complete.
    Convert(ConvertArgs),
    /// Make a synthetic survey scene with exact ground truth.
    ///
    /// Writes OUT (the cloud), OUT.profile.toml (the intact monument), OUT.elevation.png (its
    /// elevation drawing) and OUT.truth.json (intact, remaining and damaged volume, counts by
    /// kind). The cloud: a monument sampled as a drone sees it (2 cm noise, no points inside
    /// masonry or under ground), tilted bumpy ground, trees, a building, a wall, a debris pile at
    /// the foot of any damage, 1 % outliers and a few floaters, in UTM zone 46N coordinates.
    /// Classification holds each point's kind (docs/formats.md). The same seed gives the same
    /// bytes.
    ///
    /// Scenes zedi was not tuned on: --family stupa|temple|bulbous draws another monument with
    /// its own sizes from the seed, --damage random a break that suits it; --holes, --occlude,
    /// --wall-share, --noise and --neighbour make the survey see it as real flights do (scan
    /// holes, a hidden base, sparse walls, noisier surfaces, a small stupa close by), none of
    /// which changes the truth volumes. E.g. `zedi synth --out s.ply --family stupa --seed 4
    /// --points 600000 --holes 30:1.2 --occlude 1.5 --wall-share 0.4 --neighbour`.
    Synth(SynthArgs),
    /// Clean a survey cloud down to the monument: ROI, ground plane, outliers, clusters.
    ///
    /// The published method's order: crop to the region of interest, remove the ground plane
    /// (MSAC; inliers and everything below it), remove statistical outliers, cluster the rest by
    /// Euclidean distance and keep the largest cluster. Writes the monument's points to OUT (or,
    /// with --keep-classes, every point with a class: ground 2, other 1, noise 7, monument 6) and
    /// prints a summary (JSON with --json). Neighbourhood stages run on tiles with halos and give
    /// the same answer as on the whole cloud.
    Clean(CleanArgs),
    /// Measure the volume of a cleaned structure by slicing it.
    ///
    /// The cloud is cut into horizontal slabs (--slice thick), each slab's cross-section is
    /// rasterised on cells of --cell, the ring of scanned surface filled, and the volume is the sum
    /// of area × thickness. Any closed scanned object works, in any units (in m³ when --units or
    /// the file's CRS says what they are); the defaults come from the cloud's own measured point
    /// spacing. Memory is bounded by the occupied cells, not the points.
    Volume(VolumeArgs),
    /// The whole pipeline on a survey cloud: clean → volume → damage against a reference.
    ///
    /// Writes DIR/report.json, DIR/report.html (charts, self-contained), DIR/slices.csv and with
    /// --keep-cloud DIR/monument.ply. The reference profile (docs/formats.md) is placed on the
    /// monument automatically: the base on the ground plane, the centre and rotation from the
    /// lowest tier; --base-z, --center and --yaw override what was fitted.
    Run(RunArgs),
    /// Measure every site of a catalog over whole survey mosaics, in one pass over them.
    ///
    /// Streams each MOSAIC once, sends each point to the sites whose area (circle or polygon,
    /// sites.toml: docs/formats.md) holds it, then runs the `zedi run` pipeline on each site in
    /// turn. Writes DIR/<site-id>/report.json|html + slices.csv, DIR/summary.json,
    /// DIR/summary.csv and DIR/index.html. A re-run skips sites whose inputs, reference and
    /// parameters have not changed (DIR/state.json) unless --force. Exit codes: 0 every site
    /// measured, 3 some sites failed (the others are still measured), 4 DIR is busy (another
    /// run holds DIR/.lock), 1 and 2 as for every command (docs/cron.md).
    Survey(SurveyArgs),
    /// Combine the outputs of sharded surveys (`--shard I/N`) into one summary and index.
    ///
    /// Reads DIR/summary.json of each DIR, copies each site's report into OUT and writes
    /// OUT/summary.json, summary.csv and index.html. Exit code 3 when a site failed.
    SurveyMerge(SurveyMergeArgs),
    /// Make the built-in example (a damaged pagoda) and run the pipeline on it.
    ///
    /// Prints the estimated damage next to the true one. The scene, its truth and the report go
    /// to DIR.
    Demo(DemoArgs),
    /// Find lines with the iterative 3-D Hough transform; recover the spire's apex from them.
    ///
    /// The baseline the published study compares with (Dalitz, Schramke & Jeltsch, "Iterative
    /// Hough Transform for Line Detection in 3D Point Clouds", IPOL 2017). It wants the monument
    /// alone: ground and clutter would give lines of their own. Either clean first
    /// (`zedi clean IN --out M.ply`, then `zedi hough M.ply`), or give the raw survey cloud with
    /// --clean (`zedi hough --clean IN`): it is cleaned as `zedi clean` does, with the same
    /// options (the Cleaning section below; they need --clean), and the transform runs on the
    /// monument's points. --memory is the budget of the cleaning and of each transform, with or
    /// without --clean.
    ///
    /// 1. Lines: every point votes for the lines through it in 1281 directions (granularity 4)
    ///    and a grid of anchors dx apart; the strongest line is refitted by least squares to the
    ///    points within dx, those points are removed, and the search repeats.
    ///
    /// 2. Apex: the same transform on the top tenth of the structure (widened while it holds
    ///    fewer than two flank lines), at a tolerance scaled to it, finds the lines along the
    ///    spire's flanks (within 30° of vertical, leaning towards the axis: the vertical through
    ///    circles fitted to the band). Each is refitted as a generator in its plane through the
    ///    axis, following the flank down while it stays straight; the point nearest to them all
    ///    is the apex, the top of the intact spire.
    ///    Intact height = apex − base; missing height = apex − the highest point. The base is
    ///    --base-z, or with --clean the ground plane's height under the centre of the monument,
    ///    or else the lowest point (stated in the output: base_from).
    ///
    /// 3. Damage: the elevation silhouette rebuilt up to the apex against the measured one,
    ///    missing pixels / all pixels × 100.
    ///
    /// More than --max-points points are thinned to a uniform sample (fixed seed, reported on
    /// stderr). See docs/hough.md for the defaults' sources and the failure cases.
    Hough(HoughArgs),
}

#[derive(Debug, Args)]
pub(crate) struct InfoArgs {
    /// The point cloud (.ply, .las, .laz, .xyz; recognised by content, not extension).
    pub(crate) file: PathBuf,

    /// Print one JSON object on stdout instead of text.
    #[arg(long)]
    pub(crate) json: bool,

    /// Answer from the header alone, without reading the points: declared count, header bounds
    /// (LAS), dimensions, CRS. Fast on any size; XYZ/PTS/PTX have no such header.
    #[arg(long, conflicts_with = "tiles")]
    pub(crate) summary: bool,

    /// Also gather per-voxel statistics (a second pass): columns of --voxel metres with their
    /// point count and z spread; shows density and how much of the scene stands above ground.
    #[arg(long)]
    pub(crate) tiles: bool,

    /// Side of a voxel column for --tiles, cloud units.
    #[arg(long, value_name = "M", default_value_t = 1.0)]
    pub(crate) voxel: f64,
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

    /// LAS/LAZ output version, 1.0–1.4 [default: the input's, else 1.2; raised if
    /// --point-format needs it]. What the target cannot hold is named in a warning.
    #[arg(long, value_name = "1.N")]
    pub(crate) las_version: Option<String>,

    /// LAS/LAZ output point format, 0–10 [default: the input's, else 2 with colour, 0 without;
    /// with only --las-version, the nearest format that version holds].
    #[arg(long, value_name = "N")]
    pub(crate) point_format: Option<u8>,
}

#[derive(Debug, Args)]
pub(crate) struct SynthArgs {
    /// The cloud to write; its extension gives the format unless --format does.
    #[arg(long, value_name = "FILE")]
    pub(crate) out: PathBuf,

    /// Points in the cloud.
    #[arg(long, value_name = "N", default_value_t = 2_000_000)]
    pub(crate) points: u64,

    /// Seed of the scene (layout, damage debris, sampling).
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub(crate) seed: u64,

    /// The intact monument as a profile file (docs/formats.md); overrides --family.
    #[arg(long, value_name = "P.toml")]
    pub(crate) profile: Option<PathBuf>,

    /// The kind of monument, its sizes drawn from --seed (see its profile in OUT.profile.toml):
    /// `pagoda` the built-in 24 m Bagan-style pagoda (three square terraces, an octagonal drum,
    /// a bell, a spire; fixed sizes); `stupa` a wide three-terrace stupa 20–32 m wide and 22–32 m
    /// tall (square terraces, octagonal drum, circular bell, cone spire); `temple` a temple block
    /// on a square base 12–18 m wide (three receding square terraces, a square-pyramid sikhara);
    /// `bulbous` a bulbous stupa on a square or octagonal plinth 10–18 m wide (a bell that widens
    /// then narrows, a spire); `mixed` (with --sites only) cycles pagoda, stupa, temple, bulbous
    /// over the sites.
    #[arg(long, value_enum, default_value = "pagoda")]
    pub(crate) family: FamilyArg,

    /// Damage, repeatable or comma-separated; tiers count from 1 at the bottom:
    /// `spire:H` or `spire:P%` (broken off above H m or P % of the height),
    /// `corner:T:D[:Q]` (corner of square tier T gone, D m deep, quadrant Q = 1..4),
    /// `wedge:T:A[:B[:Z]]` (A° sector of circle tier T gone, centred on azimuth B°, from height
    /// Z m), `random` (a mix of those three that the monument's tiers can take, drawn from the
    /// seed, 0–30 % of the volume; one seed in six intact). [default: none, an intact monument]
    #[arg(long, value_name = "SPEC")]
    pub(crate) damage: Vec<String>,

    /// Scan holes: N patches (1–1000) of radius R m (0 < R ≤ 10) centred at random points of
    /// the monument's surface (every fourth on a corner edge), where no monument point is made.
    /// The masonry is there, unseen: the truth volumes do not change; OUT.truth.json gives the
    /// share of monument points removed. E.g. `--holes 30:1.2`.
    #[arg(long, value_name = "N:R")]
    pub(crate) holes: Option<String>,

    /// Hide the lowest H m (0 < H ≤ 5, heights above the base centre) of the monument over one
    /// side, an azimuth range of 90–150° drawn from the seed, as behind trees or under eaves:
    /// no monument points there. The truth volumes do not change.
    #[arg(long, value_name = "H")]
    pub(crate) occlude: Option<f64>,

    /// Density of vertical surfaces as a share F of horizontal ones (0.05 ≤ F ≤ 1), as a
    /// nadir-heavy flight sees them; a surface whose normal has vertical component n gets
    /// F + (1 − F)·|n| of the roofs' density. --points stays the total.
    #[arg(long, value_name = "F", default_value_t = 1.0)]
    pub(crate) wall_share: f64,

    /// Gaussian noise of the surfaces, σ per axis in metres (0 ≤ M ≤ 0.1; canopies keep 5 cm).
    #[arg(long, value_name = "M", default_value_t = zedi::synth::NOISE_M)]
    pub(crate) noise: f64,

    /// Add a small stupa (3–6 m tall) 1–3 m from the monument's footprint, on the side away from
    /// the debris, labelled `neighbour` (22): not part of the monument or its truth volume.
    #[arg(long)]
    pub(crate) neighbour: bool,

    /// Output format [default: from the extension of --out].
    #[arg(long, value_enum)]
    pub(crate) format: Option<FormatArg>,

    /// Replace existing outputs [default: refuse].
    #[arg(long)]
    pub(crate) force: bool,

    /// Print the truth as JSON on stdout.
    #[arg(long)]
    pub(crate) json: bool,

    /// Make a mosaic of N monuments instead of one: N scenes (seeds derived from --seed, each
    /// with its own damage unless --damage is given, --points each) laid out on a grid, in one
    /// cloud, with the catalog OUT.sites.toml, the profiles OUT.sites/<id>.profile.toml and
    /// the truth of every site in OUT.truth.json.
    #[arg(long, value_name = "N")]
    pub(crate) sites: Option<usize>,

    /// Distance between neighbouring monuments of a mosaic, m [default: the width of a scene,
    /// so that scenes touch but do not overlap].
    #[arg(long, value_name = "M")]
    pub(crate) spacing: Option<f64>,
}

#[derive(Debug, Args)]
pub(crate) struct CleanArgs {
    /// The survey cloud.
    pub(crate) input: PathBuf,

    /// Where to write the monument's points (.ply .las .laz .xyz).
    #[arg(long, value_name = "FILE")]
    pub(crate) out: PathBuf,

    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub(crate) json: bool,

    /// Replace OUT if it exists [default: refuse].
    #[arg(long)]
    pub(crate) force: bool,

    /// Write every point with its class in the classification field (OUT must be .las or .laz).
    #[arg(long)]
    pub(crate) keep_classes: bool,

    #[command(flatten)]
    pub(crate) opts: CleanOptions,
}

/// The cleaning options, shared by `clean`, `run`, `survey` and `hough --clean`.
#[derive(Debug, Clone, Args)]
#[command(next_help_heading = "Cleaning")]
pub(crate) struct CleanOptions {
    /// Units of the cloud's coordinates: `auto` (the file's CRS; metres when it states none or
    /// is geographic), `m`, `ft`, `us-ft`, or the metres in one unit (0.001–1000). A cloud not in
    /// metres is measured in metres: the defaults and the reference profile stay metres, the
    /// options that are lengths or coordinates are read in the cloud's units, and what is
    /// reported is in metres and m³ (report.json's `units` says which units and from where).
    #[arg(long, value_name = "UNITS", default_value = "auto")]
    pub(crate) units: String,

    /// Region of interest: `auto` (the tallest compact structure near the scene centre, from the
    /// voxel heights above the ground), `thesis` (the published rule: ±20, ±35 or ±50 around the
    /// centre by the x extent) or `xmin,xmax,ymin,ymax[,zmin,zmax]`. On a COPC input, a box
    /// (not --roi-relative) reads only the octree nodes that meet it grown to twice its size.
    #[arg(
        long,
        value_name = "ROI",
        default_value = "auto",
        allow_hyphen_values = true
    )]
    pub(crate) roi: String,

    /// Read an explicit --roi box as offsets from the cloud's centre.
    #[arg(long)]
    pub(crate) roi_relative: bool,

    /// Margin added around an automatic ROI, cloud units [default: 2 m].
    #[arg(long, value_name = "M")]
    pub(crate) roi_margin: Option<f64>,

    /// Where the distances not given come from: `auto` (measured on this cloud: its noise and
    /// point spacing; report.json says what was measured and the rule) or `published` (the
    /// study's values: plane 0.2 m, clusters 0.17 m, SOR k 8 and ratio 1, to reproduce it).
    /// An option given explicitly always wins over either.
    #[arg(long, value_enum, default_value = "auto")]
    pub(crate) params: ParamsArg,

    /// Largest distance of a ground-plane inlier (MATLAB pcfitplane's maxDistance) [default:
    /// auto: 2.5 × the measured noise of the ground; published: 0.2 m].
    #[arg(long, value_name = "M")]
    pub(crate) plane_distance: Option<f64>,

    /// Direction the ground's normal must be near.
    #[arg(
        long,
        value_name = "X,Y,Z",
        default_value = "0,0,1",
        allow_hyphen_values = true
    )]
    pub(crate) plane_reference: String,

    /// Largest angle between the ground's normal and the reference, degrees (pcfitplane's
    /// default).
    #[arg(long, value_name = "DEG", default_value_t = 5.0)]
    pub(crate) plane_max_angle: f64,

    /// Neighbours of statistical outlier removal, 1–256 (PCL's meanK; the point itself excluded).
    #[arg(long, value_name = "K", default_value_t = 8)]
    pub(crate) sor_k: usize,

    /// Statistical outlier threshold: mean + RATIO × sd of the mean neighbour distances.
    /// [default: auto: puts the threshold at median + 3 robust σ of the measured distances;
    /// published: 1.0].
    #[arg(long, value_name = "RATIO")]
    pub(crate) sor_std_ratio: Option<f64>,

    /// Points closer than this are one cluster (MATLAB pcsegdist's minDistance) [default: auto:
    /// 5 × the median distance of a candidate to its k nearest; published: 0.17 m].
    #[arg(long, value_name = "M")]
    pub(crate) cluster_distance: Option<f64>,

    /// Smallest cluster counted as a cluster.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub(crate) min_cluster_points: usize,

    /// Side of a voxel column of the statistics grid, cloud units [default: 1 m].
    #[arg(long, value_name = "M")]
    pub(crate) voxel: Option<f64>,

    /// Side of a tile, > 0; its tile tables (64 B a tile, at most 2^20 tiles over the ROI) must
    /// fit a quarter of --memory [default: about a million candidate points per tile].
    #[arg(long, value_name = "M")]
    pub(crate) tile: Option<f64>,

    /// Memory budget, 1M–1P, e.g. 256M or 1G: tiles are sized to fit it, and spilled when the
    /// candidates do not fit in memory: into the output's folder (`zedi clean`: --out's;
    /// `zedi run`, `zedi survey`: --out), or TMPDIR for `zedi hough --clean`. `zedi hough` and
    /// `zedi run --hough` also hold each Hough transform's accumulator and points to it (the
    /// transform refuses to start above it).
    #[arg(long, value_name = "SIZE", default_value = "1G")]
    pub(crate) memory: String,

    /// Ground model: `plane` (one MSAC plane over the ROI: right for a levelled site) or `local`
    /// (a plane per 10 m tile from the voxel columns' lowest points, blended: for ground that
    /// bends or is bumpy over the ROI).
    #[arg(long, value_enum, default_value = "plane")]
    pub(crate) ground: GroundArg,

    /// Kept for old scripts: the same as `--params auto`, the default.
    #[arg(long, hide = true)]
    pub(crate) auto_params: bool,

    /// Spill tiles to disk even when they fit in memory.
    #[arg(long)]
    pub(crate) spill: bool,

    /// Also remove radius outliers after SOR: points with fewer than MIN other candidates within
    /// R (PCL's RadiusOutlierRemoval, exact across tiles) [default: off].
    #[arg(long, value_name = "R,MIN")]
    pub(crate) radius_outliers: Option<String>,

    /// Seed of the plane fit's sampling.
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub(crate) seed: u64,
}

#[derive(Debug, Args)]
pub(crate) struct VolumeArgs {
    /// The cleaned structure (any closed scanned object).
    pub(crate) input: PathBuf,

    /// Print the result as JSON on stdout.
    #[arg(long)]
    pub(crate) json: bool,

    /// Memory budget for the lattice, 1M–1P, e.g. 256M or 1G (the lattice is coarsened to fit).
    #[arg(long, value_name = "SIZE", default_value = "1G")]
    pub(crate) memory: String,

    /// Units of the cloud's coordinates: `auto` (the file's CRS; metres when it states none or
    /// is geographic), `m`, `ft`, `us-ft`, or the metres in one unit (0.001–1000). A cloud not in
    /// metres is measured in metres: the defaults and the reference profile stay metres, the
    /// options that are lengths or coordinates are read in the cloud's units, and what is
    /// reported is in metres and m³ (report.json's `units` says which units and from where).
    #[arg(long, value_name = "UNITS", default_value = "auto")]
    pub(crate) units: String,

    #[command(flatten)]
    pub(crate) opts: VolumeOptions,
}

/// The slice integrator's options.
#[derive(Debug, Clone, Args)]
#[command(next_help_heading = "Volume")]
pub(crate) struct VolumeOptions {
    /// Slab thickness, cloud units, 0.001–100 [default: 2 × the measured point spacing].
    #[arg(long, value_name = "M")]
    pub(crate) slice: Option<f64>,

    /// Raster cell side, cloud units, 0.001–100 [default: 2 × the measured point spacing].
    #[arg(long, value_name = "M")]
    pub(crate) cell: Option<f64>,

    /// How a slab's area is measured: `raster` (filled outline, surface through the band's
    /// middle: unbiased), `alpha` (alpha shape of the slab's cells, holes filled, as MATLAB's
    /// `boundary`: follows the outermost points) or `convex` (convex hull: overestimates
    /// concave sections).
    #[arg(long, value_enum, default_value_t = AreaArg::Raster)]
    pub(crate) area: AreaArg,

    /// Closing radius in cells: bridges gaps of up to 2 × this in sparse outlines.
    #[arg(long, value_name = "CELLS", default_value_t = 1)]
    pub(crate) closing: usize,

    /// Longest opening in a section's ring closed by a straight chord between the ring's two
    /// ends: a hole in the scan (removed masonry leaves a scanned fracture surface, not ends).
    /// Rings open over at most this height take the interior of the closed sections around
    /// them, and sections still open are closed along the placed reference where no fracture
    /// face shows. 0 turns all three off [default: 3 m, at most ¼ of the structure's narrower
    /// width].
    #[arg(long, value_name = "M")]
    pub(crate) bridge: Option<f64>,
}

/// Where the parameters not given come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum ParamsArg {
    /// Measured on the cloud (default).
    Auto,
    /// The published study's values.
    Published,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub(crate) enum AreaArg {
    /// Filled raster outline (default).
    Raster,
    /// Convex hull.
    Convex,
    /// Alpha shape, holes filled.
    Alpha,
}

#[derive(Debug, Args)]
pub(crate) struct RunArgs {
    /// The survey cloud (raw: cleaning is part of the run).
    pub(crate) input: PathBuf,

    /// The intact monument's profile (.toml, tier form or elevation-image form).
    #[arg(long, value_name = "P.toml")]
    pub(crate) reference: PathBuf,

    /// Folder for the report [default: zedi-report beside the input's name, e.g. scene.zedi/].
    #[arg(long, value_name = "DIR")]
    pub(crate) out: Option<PathBuf>,

    /// Print report.json on stdout too.
    #[arg(long)]
    pub(crate) json: bool,

    /// Replace the report files in DIR if they exist [default: refuse].
    #[arg(long)]
    pub(crate) force: bool,

    /// Also write the cleaned monument's points to DIR/monument.ply.
    #[arg(long)]
    pub(crate) keep_cloud: bool,

    /// Also run the 3-D Hough baseline (`zedi hough`'s defaults) and put its apex, intact
    /// height, damage and run time beside the slice method's in the report.
    #[arg(long)]
    pub(crate) hough: bool,

    /// Points of the monument drawn in report.html's 3-D view (a uniform sample of those kept;
    /// 0 leaves the view out). At most 1000000; the default keeps the page under 5 MB.
    #[arg(long, value_name = "N", default_value_t = zedi::report::sample::DEFAULT_VIEW_POINTS)]
    pub(crate) view_points: usize,

    /// Height of the monument's base (absolute, ±1e7) [default: the ground plane under its
    /// centre].
    #[arg(long, value_name = "Z", allow_hyphen_values = true)]
    pub(crate) base_z: Option<f64>,

    /// Centre of the monument, `x,y` (absolute, each ±1e9) [default: fitted on the lowest tier].
    #[arg(long, value_name = "X,Y", allow_hyphen_values = true)]
    pub(crate) center: Option<String>,

    /// Rotation of the monument's faces from the x axis, degrees, ±360 [default: fitted].
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub(crate) yaw: Option<f64>,

    /// Measured area within this distance outside the reference section still counts as
    /// monument (noise and fit error), cloud units, 0–1000 [default: 2 × cell].
    #[arg(long, value_name = "M")]
    pub(crate) tolerance: Option<f64>,

    #[command(flatten)]
    pub(crate) volume: VolumeOptions,

    #[command(flatten)]
    pub(crate) clean: CleanOptions,
}

#[derive(Debug, Args)]
pub(crate) struct SurveyArgs {
    /// The site catalog (sites.toml).
    pub(crate) catalog: PathBuf,

    /// The survey mosaics (any format zedi reads); every point of each is read once.
    #[arg(required = true)]
    pub(crate) mosaics: Vec<PathBuf>,

    /// Folder for the reports, the summary, the state and the lock.
    #[arg(long, value_name = "DIR")]
    pub(crate) out: PathBuf,

    /// Measure every site again, even those whose result is up to date.
    #[arg(long)]
    pub(crate) force: bool,

    /// Measure only the I-th of N disjoint parts of the catalog (1-based): the sites whose id
    /// hashes to it (FNV-1a of the id mod N), so adding a site moves no other one.
    #[arg(long, value_name = "I/N")]
    pub(crate) shard: Option<String>,

    /// Log lines on stderr: `text` for people, `json` (one object per line) for machines.
    #[arg(long, value_enum, default_value_t = LogFormat::Text)]
    pub(crate) log_format: LogFormat,

    /// Measured area within this distance outside the reference section still counts as
    /// monument, cloud units, 0–1000 [default: 2 × cell]; a site may set its own `tolerance`.
    #[arg(long, value_name = "M")]
    pub(crate) tolerance: Option<f64>,

    /// Points of the monument drawn in report.html's 3-D view (a uniform sample of those kept;
    /// 0 leaves the view out). At most 1000000; the default keeps the page under 5 MB.
    #[arg(long, value_name = "N", default_value_t = zedi::report::sample::DEFAULT_VIEW_POINTS)]
    pub(crate) view_points: usize,

    /// Testing: abort the process (as a kill would) after measuring N sites.
    #[arg(long, hide = true, value_name = "N")]
    pub(crate) abort_after: Option<usize>,

    #[command(flatten)]
    pub(crate) volume: VolumeOptions,

    #[command(flatten)]
    pub(crate) clean: CleanOptions,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum LogFormat {
    /// `zedi survey: <event> ...` lines.
    Text,
    /// One JSON object per line: time, level, event, site, message and the event's values.
    Json,
}

#[derive(Debug, Args)]
pub(crate) struct SurveyMergeArgs {
    /// Output folders of `zedi survey --shard I/N` runs.
    #[arg(required = true)]
    pub(crate) dirs: Vec<PathBuf>,

    /// Folder for the merged summary, index and reports.
    #[arg(long, value_name = "DIR")]
    pub(crate) out: PathBuf,
}

#[derive(Debug, Args)]
pub(crate) struct DemoArgs {
    /// Folder for the scene and the report.
    #[arg(long, value_name = "DIR", default_value = "zedi-demo")]
    pub(crate) out: PathBuf,

    /// Points in the scene (the monument gets about a tenth of them, as in a real survey).
    #[arg(long, value_name = "N", default_value_t = 3_000_000)]
    pub(crate) points: u64,

    /// Seed of the scene.
    #[arg(long, value_name = "S", default_value_t = 7)]
    pub(crate) seed: u64,

    /// Damage of the example (synth's syntax).
    #[arg(long, value_name = "SPEC", default_value = "spire:35%,corner:1:2:3")]
    pub(crate) damage: String,

    /// Replace the scene and the report of an earlier demo in DIR.
    #[arg(long)]
    pub(crate) force: bool,
}

#[derive(Debug, Args)]
pub(crate) struct HoughArgs {
    /// A cleaned monument cloud (the output of `zedi clean`), or with --clean a raw survey
    /// cloud.
    pub(crate) input: PathBuf,

    /// Print the result as JSON on stdout (lines, apex, heights, damage, timings, and with
    /// --clean the cleaning's summary).
    #[arg(long)]
    pub(crate) json: bool,

    /// Subdivisions of the icosahedron of directions: 4 gives the paper's 1281 directions;
    /// each step up multiplies directions, time and accumulator memory by 4.
    #[arg(long, value_name = "G", default_value_t = 4)]
    pub(crate) granularity: u32,

    /// Anchor spacing and line tolerance, cloud units [default: bounding-box diagonal / 64, the
    /// paper's default].
    #[arg(long, value_name = "D")]
    pub(crate) dx: Option<f64>,

    /// Points a line needs; the search stops at the first line with fewer (the paper's default
    /// is 2, which on a million points means thousands of lines).
    #[arg(long, value_name = "M", default_value_t = 100)]
    pub(crate) min_votes: usize,

    /// Most lines to find in the whole structure (0: no limit). The apex uses its own search.
    #[arg(long, value_name = "N", default_value_t = 100)]
    pub(crate) lines: usize,

    /// Ground height under the monument, cloud units [default: with --clean, the ground
    /// plane's height under the centre of the monument; otherwise the lowest point, since a
    /// cleaned monument stands where the ground was removed].
    #[arg(long, value_name = "Z", allow_hyphen_values = true)]
    pub(crate) base_z: Option<f64>,

    /// Points the transform runs on; a larger cloud is thinned to a uniform sample of this
    /// many (reservoir sampling, fixed seed, so the answer is reproducible).
    #[arg(long, value_name = "N", default_value_t = zedi::hough::DEFAULT_MAX_POINTS)]
    pub(crate) max_points: usize,

    /// Top fraction of the measured height searched for the spire's flank lines.
    #[arg(long, value_name = "F", default_value_t = 0.10)]
    pub(crate) apex_band: f64,

    /// Pixel side of the elevation silhouette used for the damage figure, cloud units
    /// [default: 0.05 m].
    #[arg(long, value_name = "M")]
    pub(crate) pixel: Option<f64>,

    /// IN is a raw survey cloud: clean it first as `zedi clean` does, with the cleaning
    /// options below, and run on the monument's points.
    #[arg(long)]
    pub(crate) clean: bool,

    /// The cleaning options: only with --clean, but for --memory, which is also the
    /// transforms' budget, and --units, which apply either way.
    #[command(flatten)]
    pub(crate) opts: CleanOptions,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub(crate) enum GroundArg {
    /// One plane.
    Plane,
    /// A plane per tile, blended.
    Local,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum FamilyArg {
    /// The built-in 24 m pagoda.
    Pagoda,
    /// A wide three-terrace stupa.
    Stupa,
    /// A temple block with a square sikhara.
    Temple,
    /// A bulbous stupa on a plinth.
    Bulbous,
    /// With --sites: the four families in turn.
    Mixed,
}

impl FamilyArg {
    /// The family of site `k` (0 for a single scene).
    pub(crate) fn family(self, k: usize) -> zedi::synth::Family {
        use zedi::synth::Family;
        match self {
            FamilyArg::Pagoda => Family::Pagoda,
            FamilyArg::Stupa => Family::Stupa,
            FamilyArg::Temple => Family::Temple,
            FamilyArg::Bulbous => Family::Bulbous,
            FamilyArg::Mixed => Family::ALL[k % Family::ALL.len()],
        }
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub(crate) enum FormatArg {
    /// Binary little-endian PLY (double x, y, z; uchar colour; uchar classification).
    Ply,
    /// LAS 1.2, point format 2.
    Las,
    /// LAZ.
    Laz,
    /// Text.
    Xyz,
}

impl FormatArg {
    pub(crate) fn format(self) -> zedi::io::write::OutFormat {
        use zedi::io::write::OutFormat;
        match self {
            FormatArg::Ply => OutFormat::Ply,
            FormatArg::Las => OutFormat::Las,
            FormatArg::Laz => OutFormat::Laz,
            FormatArg::Xyz => OutFormat::Xyz,
        }
    }

    pub(crate) fn name(self) -> &'static str {
        match self {
            FormatArg::Ply => "ply",
            FormatArg::Las => "las",
            FormatArg::Laz => "laz",
            FormatArg::Xyz => "xyz",
        }
    }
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
