//! `zedi demo`: the built-in example end to end — a damaged pagoda made by `synth`, measured by
//! `run`, the estimate printed beside the truth.

use anyhow::Result;
use clap::Parser;

use super::args::{Cli, Command, DemoArgs};
use super::run::{run_to, summary};
use super::synth::{sidecars, write_scene};
use super::{print, Global, Usage};
use zedi::io::write::OutFormat;
use zedi::synth::{example_profile, parse_damage, Capture, SynthOptions};

pub(crate) fn run(g: &Global, a: &DemoArgs) -> Result<()> {
    let profile = example_profile();
    let damages = a
        .damage
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|d| parse_damage(d, &profile))
        .collect::<Result<Vec<_>, String>>()
        .map_err(Usage)?;
    if a.points < 10_000 {
        return Err(Usage("--points: give at least 10000".into()).into());
    }
    zedi::limits::POINTS
        .check_option(a.points as f64)
        .map_err(Usage)?;
    std::fs::create_dir_all(&a.out)?;
    let scene = a.out.join("scene.ply");
    let opts = SynthOptions {
        points: a.points,
        seed: a.seed,
        profile,
        damages,
        family: "pagoda".into(),
        capture: Capture::default(),
    };
    g.note(&format!(
        "making {} ({} points, damage {})",
        scene.display(),
        a.points,
        a.damage
    ));
    let (truth, _) = write_scene(g, &scene, OutFormat::Ply, opts, a.force)?;
    let [reference, _, _] = sidecars(&scene);
    // The run's own defaults, as `zedi run scene.ply --reference … --out DIR/report` would.
    let mut argv = vec![
        "zedi".as_ref(),
        "run".as_ref(),
        scene.as_os_str(),
        "--reference".as_ref(),
        reference.as_os_str(),
    ];
    if a.force {
        argv.push("--force".as_ref());
    }
    let cli = Cli::try_parse_from(argv)?;
    let Command::Run(run) = cli.command else {
        unreachable!("parsed as run");
    };
    let dir = a.out.join("report");
    g.note("running the pipeline on it");
    let (result, _) = run_to(g, &run, &dir)?;
    let d = &result.damage;
    print(&format!(
        "{}\nestimated damage {:.2} % [{:.2}, {:.2}]   true damage {:.2} %   error {:+.2} points\n\
estimated remaining volume {:.1} m³   true {:.1} m³\nopen {} in a browser\n",
        summary(&result, &dir).trim_end(),
        d.damage_percent,
        result.interval[0],
        result.interval[1],
        truth.damage_percent,
        d.damage_percent - truth.damage_percent,
        d.remaining_volume_m3,
        truth.remaining_volume_m3,
        dir.join("report.html").display()
    ))
}
