//! `zedi synth`: a synthetic survey cloud with its exact ground truth.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use super::{args::SynthArgs, print, Global, Usage};
use zedi::io::write::{self, write_file_atomic, OutFormat, WriteOptions};
use zedi::profile::{render_elevation, Profile};
use zedi::synth::{example_profile, parse_damage, Synth, SynthOptions};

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
    if a.points == 0 {
        return Err(Usage("--points must be at least 1".into()).into());
    }
    let profile = match &a.profile {
        Some(p) => Profile::load(p)?,
        None => example_profile(),
    };
    let damages = a
        .damage
        .iter()
        .flat_map(|d| d.split(',').filter(|s| !s.trim().is_empty()))
        .map(|d| parse_damage(d, &profile))
        .collect::<Result<Vec<_>, String>>()
        .map_err(Usage)?;
    let opts = SynthOptions {
        points: a.points,
        seed: a.seed,
        profile,
        damages,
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

    let mut writer = write::create(out, format, &synth.meta(), &WriteOptions::default())?;
    let bar =
        (!g.quiet && std::io::stderr().is_terminal()).then(|| indicatif::ProgressBar::new(points));
    let n = synth.write(writer.as_mut(), chunk_points, g.stream.threads, &|done| {
        if let Some(b) = &bar {
            b.set_position(done);
        }
    })?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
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

/// `scene.ply` → `scene.profile.toml`, `scene.elevation.png`, `scene.truth.json`.
pub(crate) fn sidecars(out: &Path) -> [PathBuf; 3] {
    let stem = out.with_extension("");
    let with = |suffix: &str| {
        let mut s = stem.clone().into_os_string();
        s.push(suffix);
        PathBuf::from(s)
    };
    [
        with(".profile.toml"),
        with(".elevation.png"),
        with(".truth.json"),
    ]
}
