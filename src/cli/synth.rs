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
    if let Some(sites) = a.sites {
        return write_mosaic(g, a, format, sites, &profile, &damages);
    }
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

    let mut writer = write::create(out, format, &synth.meta(), &utm_46n())?;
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

/// `zedi synth --sites N`: N scenes on a grid in one cloud, with the catalog, the profiles and
/// the truth of every site. Site k (from 0) has the seed `seed × 1000 + k` and, unless damages
/// were given, a damage drawn from that seed (`site_damage`).
fn write_mosaic(
    g: &Global,
    a: &SynthArgs,
    format: OutFormat,
    sites: usize,
    profile: &Profile,
    damages: &[zedi::synth::Damage],
) -> Result<()> {
    if sites == 0 {
        return Err(Usage("--sites must be at least 1".into()).into());
    }
    if let Some(s) = a.spacing {
        if !(s.is_finite() && s > 0.0) {
            return Err(Usage(format!("--spacing must be a positive number, not {s}")).into());
        }
    }
    let catalog = beside(&a.out, ".sites.toml");
    let truth_path = beside(&a.out, ".truth.json");
    let refs = beside(&a.out, ".sites");
    let refs_name = refs
        .file_name()
        .expect("invariant: a file name with a suffix")
        .to_string_lossy()
        .into_owned();
    for path in [&a.out, &catalog, &truth_path] {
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
        let (spec, damages) = if damages.is_empty() {
            let spec = site_damage(seed);
            let d = spec
                .split(',')
                .filter(|d| !d.is_empty())
                .map(|d| parse_damage(d, profile))
                .collect::<Result<Vec<_>, String>>()
                .map_err(Usage)?;
            (spec, d)
        } else {
            (a.damage.join(","), damages.to_vec())
        };
        let mut synth = Synth::new(SynthOptions {
            points: a.points,
            seed,
            profile: profile.clone(),
            damages,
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
        let id = format!("site-{:02}", k + 1);
        write_file_atomic(
            &refs.join(format!("{id}.profile.toml")),
            synth.profile().to_toml().as_bytes(),
        )?;
        toml += &format!(
            "\n[[site]]\nid = \"{id}\"\nname = \"Synthetic pagoda {}\"\ncenter = [{:.3}, {:.3}]\nradius_m = {:.3}\nreference = \"{refs_name}/{id}.profile.toml\"\n",
            k + 1,
            at[0],
            at[1],
            0.4 * spacing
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

/// A damage for a mosaic's site, drawn from its seed: every fourth site intact, the others a
/// spire broken at 20–60 % of the height and a corner (1.5–1.9 m) of the first or second
/// terrace, of the kinds `zedi run` is tested on.
fn site_damage(seed: u64) -> String {
    // SplitMix64: a few independent draws from one seed.
    let mut s = seed;
    let mut next = || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    if seed.is_multiple_of(4) {
        return String::new();
    }
    let spire = 20 + next() % 41;
    let tier = 1 + next() % 2;
    let depth = 1.5 + (next() % 5) as f64 / 10.0;
    let quadrant = 1 + next() % 4;
    format!("spire:{spire}%,corner:{tier}:{depth:.1}:{quadrant}")
}
