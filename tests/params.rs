//! Issue 14, one parameter model: the survey measures a site again for every option that can
//! change its report and for no other; report.json's parameters are the ones the run used; and
//! a run gives the same report on 1, 2 and 4 threads.
//!
//! The survey cases run on a tiny mosaic (one synthetic pagoda, 30 000 points: its figure is
//! unreliable, but measured, which is all the content key needs) so that some forty surveys
//! take seconds.

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::survey::{copy_dir, events, read_json, sites_with, survey, zedi_ok};
use crate::util::*;

/// A one-site mosaic, its catalog, and a survey of it with the defaults.
struct Tiny {
    _dir: tempfile::TempDir,
    mosaic: PathBuf,
    catalog: PathBuf,
    /// The survey with the defaults.
    base: PathBuf,
}

fn tiny() -> Tiny {
    let dir = tempfile::tempdir().unwrap();
    let mosaic = dir.path().join("m.ply");
    zedi_ok(&[
        "synth",
        "--quiet",
        "--sites",
        "1",
        "--points",
        "30000",
        "--seed",
        "2",
        "--out",
        mosaic.to_str().unwrap(),
    ]);
    let catalog = dir.path().join("m.sites.toml");
    let base = dir.path().join("base");
    let r = survey(&catalog, &mosaic, &base, &[]);
    assert_eq!(
        sites_with(&events(&r), "done"),
        ["site-01"],
        "{}",
        stderr(&r)
    );
    Tiny {
        _dir: dir,
        mosaic,
        catalog,
        base,
    }
}

/// What a survey did with the one site: `done` (measured), `skip` or `failed`.
fn outcome(catalog: &Path, mosaic: &Path, out: &Path, args: &[&str]) -> String {
    let r = survey(catalog, mosaic, out, args);
    let ev = events(&r);
    let did: Vec<&str> = ["done", "skip", "failed"]
        .into_iter()
        .filter(|e| !sites_with(&ev, e).is_empty())
        .collect();
    assert_eq!(did.len(), 1, "{args:?}: {}", stderr(&r));
    did[0].to_string()
}

/// Copies the base survey to a fresh folder and runs `args` on it twice: the first run must
/// measure the site again exactly when `remeasure`, with a result (not failed, or the key would
/// not matter), and the second must skip it.
fn check(t: &Tiny, catalog: &Path, name: &str, args: &[&str], remeasure: bool) {
    let out = t.base.with_file_name(format!("case-{name}"));
    copy_dir(&t.base, &out);
    let first = outcome(catalog, &t.mosaic, &out, args);
    let want = if remeasure { "done" } else { "skip" };
    assert_eq!(first, want, "{name}: {args:?}");
    let state = read_json(&out.join("state.json"));
    assert_ne!(
        state["sites"]["site-01"]["result"]["status"], "failed",
        "{name}"
    );
    assert_eq!(
        outcome(catalog, &t.mosaic, &out, args),
        "skip",
        "{name}, unchanged: {args:?}"
    );
    std::fs::remove_dir_all(&out).unwrap();
}

/// Every cleaning, volume and damage option of the command line, changed alone, measures the
/// site again; those that bound how the work is done (threads, memory, tiles, spilling,
/// chunks, the old spelling of the default) do not.
#[test]
fn survey_remeasures_a_site_for_every_option_on_the_command_line() {
    let t = tiny();
    assert_eq!(outcome(&t.catalog, &t.mosaic, &t.base, &[]), "skip");
    // The site's area is a 40 m disc around (690500, 2340500).
    let remeasure: &[(&str, &[&str])] = &[
        ("roi-box", &["--roi", "690465,690535,2340465,2340535"]),
        ("roi-thesis", &["--roi", "thesis"]),
        ("roi-relative", &["--roi=-35,35,-35,35", "--roi-relative"]),
        ("roi-margin", &["--roi-margin", "3"]),
        ("params", &["--params", "published"]),
        ("plane-distance", &["--plane-distance", "0.25"]),
        ("plane-reference", &["--plane-reference", "0,0.02,1"]),
        ("plane-max-angle", &["--plane-max-angle", "8"]),
        ("sor-k", &["--sor-k", "10"]),
        ("sor-std-ratio", &["--sor-std-ratio", "1.5"]),
        ("cluster-distance", &["--cluster-distance", "0.8"]),
        ("min-cluster-points", &["--min-cluster-points", "5"]),
        ("voxel", &["--voxel", "1.5"]),
        ("ground", &["--ground", "local"]),
        ("radius-outliers", &["--radius-outliers", "2,1"]),
        ("seed", &["--seed", "2"]),
        ("slice", &["--slice", "1.5"]),
        ("cell", &["--cell", "1.5"]),
        ("area", &["--area", "convex"]),
        ("closing", &["--closing", "2"]),
        ("bridge", &["--bridge", "1"]),
        ("tolerance", &["--tolerance", "0.5"]),
        ("view-points", &["--view-points", "100"]),
        // The same figures (the mosaic states no units), but another option.
        ("units", &["--units", "m"]),
    ];
    for (name, args) in remeasure {
        check(&t, &t.catalog, name, args, true);
    }
    let same: &[(&str, &[&str])] = &[
        ("threads", &["--threads", "1"]),
        ("memory", &["--memory", "2G"]),
        ("tile", &["--tile", "20"]),
        ("spill", &["--spill"]),
        ("chunk-points", &["--chunk-points", "5000"]),
        ("auto-params", &["--auto-params"]),
    ];
    for (name, args) in same {
        check(&t, &t.catalog, name, args, false);
    }
}

/// Every parameter a site of sites.toml may set, changed alone, measures that site again.
#[test]
fn survey_remeasures_a_site_for_every_parameter_of_its_catalog_entry() {
    let t = tiny();
    let text = std::fs::read_to_string(&t.catalog).unwrap();
    let cases = [
        ("plane_distance", "0.25"),
        ("plane_max_angle", "8.0"),
        ("sor_k", "10"),
        ("sor_std_ratio", "1.5"),
        ("cluster_distance", "0.8"),
        ("min_cluster_points", "5"),
        ("roi_margin", "3.0"),
        ("voxel", "1.5"),
        ("seed", "2"),
        ("slice", "1.5"),
        ("cell", "1.5"),
        ("closing", "2"),
        ("tolerance", "0.5"),
        ("base_z", "48.0"),
        ("yaw", "5.0"),
        ("units", "\"m\""),
    ];
    for (key, value) in cases {
        let catalog = t.catalog.with_file_name(format!("{key}.sites.toml"));
        std::fs::write(&catalog, format!("{text}{key} = {value}\n")).unwrap();
        check(&t, &catalog, key, &[], true);
    }
}

/// The one case where --memory changes the figures, a lattice coarsened to fit it: the site's
/// entry records the budget, and another budget measures it again.
#[test]
fn survey_remeasures_a_site_whose_lattice_was_fitted_to_another_memory_budget() {
    let t = tiny();
    let fine = ["--cell", "0.05", "--slice", "0.05"];
    let out = t.base.with_file_name("fitted");
    let with = |memory: &'static str| [&fine[..], &["--memory", memory]].concat();
    assert_eq!(outcome(&t.catalog, &t.mosaic, &out, &with("48M")), "done");
    let state = read_json(&out.join("state.json"));
    assert_eq!(state["sites"]["site-01"]["memory_bound"], 48 << 20);
    let report = read_json(&out.join("site-01/report.json"));
    assert_eq!(report["lattice"]["fitted_to_memory"], true);
    assert_eq!(outcome(&t.catalog, &t.mosaic, &out, &with("48M")), "skip");
    assert_eq!(outcome(&t.catalog, &t.mosaic, &out, &with("64M")), "done");
    // A lattice that fits has no bound: the budget is free to change.
    let state = read_json(&t.base.join("state.json"));
    assert!(state["sites"]["site-01"].get("memory_bound").is_none());
}

/// `zedi run` on DIR/s.ply: its report.json and stderr.
fn run(dir: &Path, out: &str, extra: &[&str]) -> (Value, String) {
    let out = dir.join(out);
    let mut args = vec!["run", "--force", "--view-points", "0", "--reference"];
    let reference = dir.join("s.profile.toml");
    let scene = dir.join("s.ply");
    args.push(reference.to_str().unwrap());
    args.extend([scene.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    args.extend_from_slice(extra);
    let r = zedi(&args);
    // The published distances break this sparse a monument up: unreliable (5), but measured.
    assert!(
        matches!(r.status.code(), Some(0 | 5)),
        "{extra:?}: {}",
        stderr(&r)
    );
    (read_json(&out.join("report.json")), stderr(&r))
}

fn used<'a>(r: &'a Value, name: &str) -> &'a Value {
    r["parameters_used"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == name)
        .unwrap_or_else(|| panic!("{name}"))
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// The guard below which the outline is not compared, as docs/method.md gives it from the
/// plane distance the cleaning used: tan(tilt) × the reference's half-diagonal + plane
/// distance + 2 slabs.
fn guard_from(r: &Value, plane_distance: f64, half_width: f64) -> f64 {
    num(&r["plane"]["tilt_deg"]).to_radians().tan() * half_width * std::f64::consts::SQRT_2
        + plane_distance
        + 2.0 * num(&r["lattice"]["slice_m"])
}

/// The cleaning's choices in a run are what `zedi clean` chooses and prints on the same cloud;
/// report.json records those, the lattice's, and a guard built on the plane distance used, not
/// the one requested; `--params published` gives the study's values; an explicit option
/// changes only its own value.
#[test]
fn report_parameters_are_the_ones_the_run_used() {
    let d = tempfile::tempdir().unwrap();
    synth_scene(d.path(), "s.ply", &["--seed", "3", "--points", "200000"]);
    // The pagoda's widest tier is 20 m.
    let half_width = 10.0;
    let clean_out = d.path().join("c.ply");
    let clean = zedi_json(
        "clean",
        &[
            d.path().join("s.ply").to_str().unwrap(),
            "--out",
            clean_out.to_str().unwrap(),
        ],
    );

    let (auto, notes) = run(d.path(), "auto", &[]);
    let names = ["plane_distance_m", "sor_std_ratio", "cluster_distance_m"];
    for (name, c) in names.iter().zip(clean["choices"].as_array().unwrap()) {
        assert_eq!(c["name"], *name);
        assert_eq!(used(&auto, name), c, "{name}");
        assert_eq!(c["from"], "measured", "{name}");
        // What the run printed is what it recorded.
        let line = format!("zedi: {name} = {:.4} (Measured): ", num(&c["value"]));
        assert!(notes.contains(&line), "{line}\n{notes}");
    }
    let p = &auto["parameters"]["clean"];
    assert_eq!(
        p["plane"]["max_distance"],
        used(&auto, "plane_distance_m")["value"]
    );
    assert_eq!(
        p["plane_distance_m"],
        used(&auto, "plane_distance_m")["value"]
    );
    assert_eq!(
        p["cluster_distance_m"],
        used(&auto, "cluster_distance_m")["value"]
    );
    assert_eq!(p["sor_std_ratio"], used(&auto, "sor_std_ratio")["value"]);
    assert!(auto["parameters"]["requested_clean"]["plane_distance_m"].is_null());
    let plane = num(&used(&auto, "plane_distance_m")["value"]);
    assert!(
        (plane - 0.2).abs() > 1e-3,
        "the scene's plane distance {plane} is not 0.2"
    );
    let guard = num(&used(&auto, "guard_m")["value"]);
    assert!(
        (guard - guard_from(&auto, plane, half_width)).abs() < 1e-9,
        "{guard}"
    );
    assert_eq!(auto["lattice"]["guard_m"], used(&auto, "guard_m")["value"]);
    for name in ["cell_m", "slice_m", "tolerance_m", "bridge_m"] {
        assert_eq!(used(&auto, name)["value"], auto["lattice"][name], "{name}");
        assert_eq!(used(&auto, name)["from"], "measured", "{name}");
    }
    assert!(
        (num(&auto["lattice"]["tolerance_m"]) - 2.0 * num(&auto["lattice"]["cell_m"])).abs()
            < 1e-12
    );

    let study = [
        ("plane_distance_m", 0.2),
        ("sor_std_ratio", 1.0),
        ("cluster_distance_m", 0.17),
    ];
    let (published, _) = run(d.path(), "published", &["--params", "published"]);
    for (name, value) in study {
        assert_eq!(num(&used(&published, name)["value"]), value, "{name}");
        assert_eq!(used(&published, name)["from"], "published", "{name}");
    }
    assert_eq!(published["lattice"]["bridge_m"], 0.0);
    let guard = num(&published["lattice"]["guard_m"]);
    assert!((guard - guard_from(&published, 0.2, half_width)).abs() < 1e-9);

    // One value given: it alone changes, the others keep their source.
    let (one, _) = run(
        d.path(),
        "one",
        &["--params", "published", "--cluster-distance", "0.3"],
    );
    assert_eq!(num(&used(&one, "cluster_distance_m")["value"]), 0.3);
    assert_eq!(used(&one, "cluster_distance_m")["from"], "given");
    for (name, value) in &study[..2] {
        assert_eq!(num(&used(&one, name)["value"]), *value, "{name}");
        assert_eq!(used(&one, name)["from"], "published", "{name}");
    }
    let (one, _) = run(d.path(), "one-auto", &["--plane-distance", "0.25"]);
    assert_eq!(num(&used(&one, "plane_distance_m")["value"]), 0.25);
    assert_eq!(used(&one, "plane_distance_m")["from"], "given");
    for name in &names[1..] {
        assert_eq!(used(&one, name)["from"], "measured", "{name}");
    }
    let guard = num(&one["lattice"]["guard_m"]);
    assert!((guard - guard_from(&one, 0.25, half_width)).abs() < 1e-9);
}

/// report.json without what may differ between identical runs: timings and memory.
fn comparable(mut r: Value) -> Value {
    let o = r.as_object_mut().unwrap();
    o.remove("stages");
    o.remove("peak_rss_bytes");
    for m in o["methods"].as_array_mut().unwrap() {
        m.as_object_mut().unwrap().remove("seconds");
    }
    r
}

/// Where `a` and `b` differ: JSON pointers with both values.
fn differences(a: &Value, b: &Value, at: &str) -> Vec<String> {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            keys.into_iter()
                .flat_map(|k| {
                    let null = Value::Null;
                    let (u, v) = (x.get(k).unwrap_or(&null), y.get(k).unwrap_or(&null));
                    differences(u, v, &format!("{at}/{k}"))
                })
                .collect()
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .enumerate()
            .flat_map(|(i, (u, v))| differences(u, v, &format!("{at}/{i}")))
            .collect(),
        _ if a == b => Vec::new(),
        _ => vec![format!("{at}: {a} vs {b}")],
    }
}

/// The same report (figures, interval, status, reasons, parameters and the reasons behind
/// them) on 1, 2 and 4 threads: with the defaults, and under a budget small enough that the
/// tiles follow the number of threads. And the options the survey's key leaves out (the
/// budget, the tile side, spilling) change nothing in the report but their own values.
#[test]
fn a_run_gives_the_same_report_on_1_2_and_4_threads() {
    let d = tempfile::tempdir().unwrap();
    synth_scene(d.path(), "s.ply", &["--seed", "3", "--points", "200000"]);
    let mut first = Vec::new();
    for memory in ["1G", "64M"] {
        let reports: Vec<Value> = ["1", "2", "4"]
            .iter()
            .map(|n| {
                let out = format!("t{n}-{memory}");
                comparable(run(d.path(), &out, &["--threads", n, "--memory", memory]).0)
            })
            .collect();
        assert_eq!(reports[0]["status"], "ok");
        for (r, n) in reports[1..].iter().zip(["2", "4"]) {
            let diff = differences(&reports[0], r, "");
            assert!(diff.is_empty(), "{n} threads, --memory {memory}: {diff:#?}");
        }
        first.push(reports[0].clone());
    }
    let (tile, _) = run(d.path(), "tile", &["--tile", "5"]);
    let (spill, _) = run(d.path(), "spill", &["--spill"]);
    for (r, what) in [
        (&first[1], "--memory 64M"),
        (&tile, "--tile 5"),
        (&spill, "--spill"),
    ] {
        let diff: Vec<String> = differences(&first[0], &comparable(r.clone()), "")
            .into_iter()
            .filter(|d| {
                let at = d.split(':').next().unwrap_or_default();
                !["/memory_bytes", "/tile_m", "/force_spill"]
                    .iter()
                    .any(|f| at.ends_with(f))
            })
            .collect();
        assert!(diff.is_empty(), "{what}: {diff:#?}");
    }
}
