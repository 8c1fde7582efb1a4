//! `zedi synth`: a synthetic survey cloud with its exact ground truth.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use super::{
    args::{FamilyArg, SynthArgs},
    print, Global, Usage,
};
use zedi::io::write::{self, write_file_atomic, OutFormat, WriteOptions};
use zedi::profile::{render_elevation, Profile};
use zedi::synth::{
    parse_damage, random_spec, site_spec, Capture, Damage, HoleSpec, Synth, SynthOptions,
};

/// Pixels per metre of the elevation drawing (a 24 m pagoda is about 960 pixels high).
const ELEVATION_PX_PER_M: f64 = 40.0;

pub(crate) fn run(g: &Global, a: &SynthArgs) -> Result<()> {
    let format = match (a.format, OutFormat::from_path(&a.out)) {
        (Some(f), Some(e)) if f.format() != e => {
            return Err(Usage(format!(
                "--format {} does not match the extension of {}",
                f.name(),
                a.out.display()
            ))
            .into())
        }
        (Some(f), _) => f.format(),
        (None, Some(e)) => e,
        (None, None) => {
            return Err(Usage(format!(
                "{}: give an extension (.ply .las .laz .xyz) or --format",
                a.out.display()
            ))
            .into())
        }
    };
    zedi::limits::POINTS
        .check_option(a.points as f64)
        .map_err(Usage)?;
    // Checked without --sites too, where it does nothing: a NaN is a mistake either way.
    if let Some(s) = a.spacing {
        zedi::limits::SPACING.check_option(s).map_err(Usage)?;
    }
    let capture = capture(a)?;
    let file = a.profile.as_deref().map(Profile::load).transpose()?;
    if let Some(sites) = a.sites {
        return write_mosaic(g, a, format, sites, file.as_ref(), &capture);
    }
    if a.family == FamilyArg::Mixed {
        return Err(Usage("--family mixed is for mosaics: give --sites N".into()).into());
    }
    let (profile, family) = monument(a, file.as_ref(), 0, a.seed);
    let (_, damages) = damages(&a.damage, &profile, a.seed).map_err(Usage)?;
    let opts = SynthOptions {
        points: a.points,
        seed: a.seed,
        profile,
        damages,
        family,
        capture,
    };
    let (truth, n) = write_scene(g, &a.out, format, opts, a.force)?;
    let [profile_path, png_path, truth_path] = &sidecars(&a.out);
    let json = serde_json::to_string_pretty(&truth).context("truth as JSON")? + "\n";
    g.debug(&format!("{}: wrote {n} points", a.out.display()));
    if a.json {
        print(&json)
    } else {
        print(&format!(
            "wrote {} ({n} points), {}, {}, {}\nintact {:.3} m³, remaining {:.3} m³, damaged {:.3} m³ = {:.3} %\n",
            a.out.display(),
            profile_path.display(),
            png_path.display(),
            truth_path.display(),
            truth.intact_volume_m3,
            truth.remaining_volume_m3,
            truth.damaged_volume_m3,
            truth.damage_percent
        ))
    }
}

/// Writes the scene `out` (format `format`) and its sidecars; returns the truth and the points
/// written.
pub(crate) fn write_scene(
    g: &Global,
    out: &Path,
    format: OutFormat,
    opts: SynthOptions,
    force: bool,
) -> Result<(zedi::synth::Truth, u64)> {
    let outputs = sidecars(out);
    for path in std::iter::once(&out.to_path_buf()).chain(outputs.iter()) {
        if path.exists() && !force {
            anyhow::bail!(
                "{}: already exists; pass --force to replace it",
                path.display()
            );
        }
    }
    let points = opts.points;
    let synth = Synth::new(opts).map_err(|e| Usage(e.to_string()))?;
    let chunk_points = g.stream.chunk_points;
    let truth = synth.truth(chunk_points);

    let mut writer = write::create(out, format, &synth.meta(), &utm_46n())?;
    zedi::stream::set_stage(&format!("writing {}", out.display()));
    let bar = zedi::stream::Progress::new(!g.quiet, Some(points));
    let n = synth.write(writer.as_mut(), chunk_points, g.stream.threads, &|done| {
        bar.set_done(done)
    })?;
    bar.finish();
    writer.finish()?;
    let [profile_path, png_path, truth_path] = &outputs;
    write_file_atomic(profile_path, synth.profile().to_toml().as_bytes())?;
    write_file_atomic(
        png_path,
        &render_elevation(synth.profile(), ELEVATION_PX_PER_M, 20),
    )?;
    let json = serde_json::to_string_pretty(&truth).context("truth as JSON")? + "\n";
    write_file_atomic(truth_path, json.as_bytes())?;
    Ok((truth, n))
}

/// The id of the `k`-th (0-based) site of a synthetic mosaic.
fn site_id(k: usize) -> String {
    format!("site-{:02}", k + 1)
}

/// `scene.ply` → `scene.profile.toml`, `scene.elevation.png`, `scene.truth.json`.
pub(crate) fn sidecars(out: &Path) -> [PathBuf; 3] {
    [".profile.toml", ".elevation.png", ".truth.json"].map(|s| beside(out, s))
}

/// `scene.ply` → `scene<suffix>`.
fn beside(out: &Path, suffix: &str) -> PathBuf {
    let mut s = out.with_extension("").into_os_string();
    s.push(suffix);
    PathBuf::from(s)
}

/// The CRS of the synthetic scenes (they stand around Bagan), recorded by the LAS writer.
fn utm_46n() -> WriteOptions {
    WriteOptions {
        srs: Some(zedi::io::srs::Srs::projected_epsg(
            32646,
            "WGS 84 / UTM zone 46N",
        )),
        ..WriteOptions::default()
    }
}

/// Where the first monument of a mosaic stands (UTM zone 46N, Bagan); the others follow east
/// and north on a grid.
const MOSAIC_ORIGIN: [f64; 2] = [690_500.0, 2_340_500.0];

/// The capture options of `a`, checked.
fn capture(a: &SynthArgs) -> Result<Capture> {
    let c = Capture {
        holes: a
            .holes
            .as_deref()
            .map(HoleSpec::parse)
            .transpose()
            .map_err(Usage)?,
        occlude_m: a.occlude,
        wall_share: a.wall_share,
        noise_m: a.noise,
        neighbour: a.neighbour,
    };
    c.validate().map_err(Usage)?;
    Ok(c)
}

/// The intact monument of scene `k` (0 for a single scene) with seed `seed`, and its family's
/// name: the profile file when one was given, else the family's profile for that seed.
fn monument(a: &SynthArgs, file: Option<&Profile>, k: usize, seed: u64) -> (Profile, String) {
    match file {
        Some(p) => (p.clone(), "profile".into()),
        None => {
            let f = a.family.family(k);
            (f.profile(seed), f.name().into())
        }
    }
}

/// The damage specs `specs` (repeatable, comma-separated; `random` drawn from `seed`) resolved
/// against `profile`: the spec as applied and the damages.
fn damages(
    specs: &[String],
    profile: &Profile,
    seed: u64,
) -> Result<(String, Vec<Damage>), String> {
    let drawn = |d: &str| {
        if d == "random" {
            random_spec(seed, profile)
        } else {
            d.to_string()
        }
    };
    let spec = specs
        .iter()
        .flat_map(|d| d.split(','))
        .map(str::trim)
        .filter(|d| !d.is_empty())
        .map(drawn)
        .filter(|d| !d.is_empty())
        .collect::<Vec<_>>()
        .join(",");
    let parsed = spec
        .split(',')
        .filter(|d| !d.is_empty())
        .map(|d| parse_damage(d, profile))
        .collect::<Result<Vec<_>, String>>()?;
    Ok((spec, parsed))
}

/// `zedi synth --sites N`: N scenes on a grid in one cloud, with the catalog, the profiles and
/// the truth of every site. Site k (from 0) has the seed `seed × 1000 + k`, the family
/// `--family` (or the k-th of `mixed`) and, unless damages were given, a damage drawn from that
/// seed: `site_spec` for the pagoda and profile files, `random_spec` for the other families.
fn write_mosaic(
    g: &Global,
    a: &SynthArgs,
    format: OutFormat,
    sites: usize,
    file: Option<&Profile>,
    capture: &Capture,
) -> Result<()> {
    zedi::limits::SITES
        .check_option(sites as f64)
        .map_err(Usage)?;
    let catalog = beside(&a.out, ".sites.toml");
    let truth_path = beside(&a.out, ".truth.json");
    let refs = beside(&a.out, ".sites");
    let refs_name = refs
        .file_name()
        .expect("invariant: a file name with a suffix")
        .to_string_lossy()
        .into_owned();
    let references = (0..sites).map(|k| refs.join(format!("{}.profile.toml", site_id(k))));
    for path in [a.out.clone(), catalog.clone(), truth_path.clone()]
        .into_iter()
        .chain(references)
    {
        if path.exists() && !a.force {
            anyhow::bail!(
                "{}: already exists; pass --force to replace it",
                path.display()
            );
        }
    }
    std::fs::create_dir_all(&refs).with_context(|| format!("{}: cannot create", refs.display()))?;
    let cols = (sites as f64).sqrt().ceil() as usize;
    let chunk_points = g.stream.chunk_points;
    let mut writer: Option<Box<dyn zedi::io::write::PointWriter>> = None;
    let mut toml = String::from(
        "# Written by zedi synth --sites: one [[site]] per monument of the mosaic (docs/formats.md).\n",
    );
    let mut truths = Vec::new();
    let mut written = 0;
    for k in 0..sites {
        let seed = a.seed.wrapping_mul(1000).wrapping_add(k as u64);
        let (profile, family) = monument(a, file, k, seed);
        let specs = if !a.damage.is_empty() {
            a.damage.clone()
        } else if matches!(family.as_str(), "pagoda" | "profile") {
            vec![site_spec(seed)]
        } else {
            vec!["random".to_string()]
        };
        let (spec, damages) =
            damages(&specs, &profile, seed).map_err(|e| Usage(format!("site {}: {e}", k + 1)))?;
        let mut synth = Synth::new(SynthOptions {
            points: a.points,
            seed,
            profile,
            damages,
            family: family.clone(),
            capture: capture.clone(),
        })
        .map_err(|e| Usage(e.to_string()))?;
        let spacing = a.spacing.unwrap_or(2.0 * synth.half_extent());
        let at = [
            MOSAIC_ORIGIN[0] + (k % cols) as f64 * spacing,
            MOSAIC_ORIGIN[1] + (k / cols) as f64 * spacing,
        ];
        synth.place_at(at);
        let w = match &mut writer {
            Some(w) => w,
            None => writer.insert(write::create(&a.out, format, &synth.meta(), &utm_46n())?),
        };
        written += synth.write(w.as_mut(), chunk_points, g.stream.threads, &|_| {})?;
        let id = site_id(k);
        write_file_atomic(
            &refs.join(format!("{id}.profile.toml")),
            synth.profile().to_toml().as_bytes(),
        )?;
        toml += &format!(
            "\n[[site]]\nid = \"{id}\"\nname = \"Synthetic {} {}\"\ncenter = [{:.3}, {:.3}]\nradius_m = {:.3}\nreference = {}\n",
            // A profile file's sites have always been called pagodas.
            if family == "profile" { "pagoda" } else { &family },
            k + 1,
            at[0],
            at[1],
            0.4 * spacing,
            // A TOML string: the file's name may hold quotes or backslashes.
            toml::Value::String(format!("{refs_name}/{id}.profile.toml"))
        );
        let mut t = serde_json::to_value(synth.truth(chunk_points))?;
        t["id"] = serde_json::json!(id);
        t["damage_spec"] = serde_json::json!(spec);
        truths.push(t);
        g.debug(&format!("{id}: seed {seed}, damage {spec}, at {at:?}"));
    }
    writer
        .expect("invariant: at least one site was written")
        .finish()?;
    write_file_atomic(&catalog, toml.as_bytes())?;
    let json = serde_json::to_string_pretty(&serde_json::json!({ "sites": truths }))? + "\n";
    write_file_atomic(&truth_path, json.as_bytes())?;
    if a.json {
        print(&json)
    } else {
        print(&format!(
            "wrote {} ({written} points, {sites} monuments), {}, {}, profiles in {}\n",
            a.out.display(),
            catalog.display(),
            truth_path.display(),
            refs.display()
        ))
    }
}
