//! `zedi survey` and `zedi survey-merge`: catalog errors, a mosaic of two monuments measured
//! within a point of the truth in one pass, re-runs that skip, runs killed mid-way that resume,
//! two runs on one folder, and shards that merge into the unsharded summary.
//!
//! One mosaic (two synthetic pagodas of 1.2 M points each, the least at which the pipeline
//! keeps a synthetic monument in one cluster) and one uninterrupted survey of it are made once
//! per test run and shared.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::util::*;

struct Fixture {
    mosaic: PathBuf,
    catalog: PathBuf,
    /// Per site of the mosaic, its truth (with `id`).
    truth: Vec<Value>,
    /// Output folder of an uninterrupted survey.
    full: PathBuf,
    /// Its summary.json.
    summary: Value,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("survey-fixture");
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let mosaic = dir.join("mosaic.ply");
        zedi_ok(&[
            "synth",
            "--quiet",
            "--sites",
            "2",
            "--points",
            "1200000",
            "--seed",
            "5",
            "--out",
            mosaic.to_str().unwrap(),
        ]);
        let truth: Value = read_json(&dir.join("mosaic.truth.json"));
        let full = dir.join("full");
        let catalog = dir.join("mosaic.sites.toml");
        let r = survey(&catalog, &mosaic, &full, &[]);
        assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
        Fixture {
            summary: read_json(&full.join("summary.json")),
            truth: truth["sites"].as_array().unwrap().clone(),
            mosaic,
            catalog,
            full,
        }
    })
}

/// Runs zedi and checks it succeeded.
pub(crate) fn zedi_ok(args: &[&str]) -> Output {
    let r = zedi(args);
    assert_eq!(r.status.code(), Some(0), "{args:?}: {}", stderr(&r));
    r
}

pub(crate) fn read_json(path: &Path) -> Value {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_slice(&bytes).unwrap()
}

pub(crate) fn survey_cmd(catalog: &Path, mosaic: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(zedi_bin());
    c.args(["survey", "--log-format", "json"])
        .arg(catalog)
        .arg(mosaic)
        .arg("--out")
        .arg(out)
        .args(extra);
    c
}

pub(crate) fn survey(catalog: &Path, mosaic: &Path, out: &Path, extra: &[&str]) -> Output {
    survey_cmd(catalog, mosaic, out, extra)
        .output()
        .expect("zedi runs")
}

/// The log's events, parsed.
pub(crate) fn events(o: &Output) -> Vec<Value> {
    stderr(o)
        .lines()
        .filter(|l| l.starts_with('{'))
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

pub(crate) fn sites_with(ev: &[Value], event: &str) -> Vec<String> {
    ev.iter()
        .filter(|e| e["event"] == event)
        .map(|e| e["site"].as_str().unwrap_or("").to_string())
        .collect()
}

/// What must agree between two summaries of the same sites: ids, statuses and results.
fn results(summary: &Value) -> Vec<Value> {
    summary["sites"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            serde_json::json!([
                s["id"],
                s["status"],
                s["damage_percent"],
                s["damage_percent_interval"],
                s["volume_m3"],
                s["reference_volume_m3"],
                s["report"],
            ])
        })
        .collect()
}

fn mtime(p: &Path) -> std::time::SystemTime {
    std::fs::metadata(p).unwrap().modified().unwrap()
}

#[test]
fn survey_measures_every_site_within_a_point_of_its_truth() {
    let f = fixture();
    let sites = f.summary["sites"].as_array().unwrap();
    assert_eq!(sites.len(), 2);
    assert!(f.summary["seconds"].as_f64().unwrap() > 0.0);
    for t in &f.truth {
        let id = t["id"].as_str().unwrap();
        let s = sites.iter().find(|s| s["id"] == id).unwrap();
        assert_eq!(s["status"], "ok", "{s}");
        let (want, got) = (
            t["damage_percent"].as_f64().unwrap(),
            s["damage_percent"].as_f64().unwrap(),
        );
        let limit = if want == 0.0 { 0.5 } else { 1.0 };
        assert!((got - want).abs() <= limit, "{id}: {got} vs truth {want}");
        let vref = s["reference_volume_m3"].as_f64().unwrap();
        assert!((vref - t["intact_volume_m3"].as_f64().unwrap()).abs() < 1e-6);
        let lo = s["damage_percent_interval"][0].as_f64().unwrap();
        let hi = s["damage_percent_interval"][1].as_f64().unwrap();
        assert!(lo <= got && got <= hi);
        assert_eq!(s["report"], format!("{id}/report.json"));
        let report = read_json(&f.full.join(id).join("report.json"));
        assert_eq!(report["damage_percent"], s["damage_percent"]);
        assert_eq!(report["site"]["id"], id);
        // The site's points only: far fewer than the mosaic's 2.4 M.
        let n = report["points"]["input"].as_u64().unwrap();
        assert!((400_000..1_200_000).contains(&n), "{id}: {n} points");
        for file in ["report.html", "slices.csv"] {
            assert!(f.full.join(id).join(file).is_file());
        }
    }
    // One damaged and one intact site (every fourth seed is intact).
    let d: Vec<f64> = f
        .truth
        .iter()
        .map(|t| t["damage_percent"].as_f64().unwrap())
        .collect();
    assert!(d.contains(&0.0) && d.iter().any(|v| *v > 3.0), "{d:?}");
    let csv = std::fs::read_to_string(f.full.join("summary.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3);
    assert!(csv
        .lines()
        .nth(1)
        .unwrap()
        .starts_with("site-01,Synthetic pagoda 1,ok,"));
    let html = std::fs::read_to_string(f.full.join("index.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("<circle"));
    assert!(html.contains("href='site-01/report.html'") && html.contains("site-02/report.html"));
    assert!(!f.full.join(".spill").exists() && !f.full.join(".lock").exists());
}

#[test]
fn survey_rerun_skips_up_to_date_sites_without_reading_the_mosaic() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    copy_dir(&f.full, &out);
    let state = std::fs::read_to_string(out.join("state.json")).unwrap();
    let report = out.join("site-01/report.json");
    let before = mtime(&report);
    let t = Instant::now();
    let r = survey(&f.catalog, &f.mosaic, &out, &[]);
    let took = t.elapsed();
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let ev = events(&r);
    assert_eq!(sites_with(&ev, "skip"), ["site-01", "site-02"]);
    assert!(sites_with(&ev, "routed").is_empty(), "no mosaic pass");
    assert!(sites_with(&ev, "done").is_empty());
    assert!(took < Duration::from_secs(5), "{took:?}");
    assert_eq!(
        std::fs::read_to_string(out.join("state.json")).unwrap(),
        state
    );
    assert_eq!(mtime(&report), before);
    assert_eq!(
        results(&read_json(&out.join("summary.json"))),
        results(&f.summary)
    );

    // --quiet prints nothing on success.
    let r = survey(&f.catalog, &f.mosaic, &out, &["--quiet"]);
    assert_eq!(r.status.code(), Some(0));
    assert_eq!(stderr(&r), "");

    // A site's own override changes only that site's key: only it is measured again, with the
    // value given (the catalog is another file, but its other entry is the same).
    let text = std::fs::read_to_string(&f.catalog).unwrap();
    let edited = text.replace(
        "reference = \"mosaic.sites/site-02.profile.toml\"",
        "reference = \"mosaic.sites/site-02.profile.toml\"\nyaw = 10.0\ncluster_distance = 0.2",
    );
    assert_ne!(edited, text);
    let catalog = f.catalog.with_file_name("yaw-override.sites.toml");
    std::fs::write(&catalog, edited).unwrap();
    let r = survey(&catalog, &f.mosaic, &out, &[]);
    // A yaw 10° off the monument's is caught by the verdict: measured, unreliable, exit 5.
    assert_eq!(r.status.code(), Some(5), "{}", stderr(&r));
    assert!(stderr(&r).contains("the reference may not be this monument's"));
    let ev = events(&r);
    assert_eq!(sites_with(&ev, "skip"), ["site-01"]);
    assert_eq!(sites_with(&ev, "done"), ["site-02"]);
    assert_eq!(mtime(&report), before);
    let rep = read_json(&out.join("site-02/report.json"));
    assert_eq!(rep["placement"]["yaw_deg"], 10.0);
    assert_eq!(rep["placement"]["how"]["yaw_deg"], "given");
    assert_eq!(rep["parameters"]["clean"]["cluster_distance_m"], 0.2);

    // A changed parameter changes every key: both sites are measured again (and give other
    // figures, since the lattice differs).
    let r = survey(&f.catalog, &f.mosaic, &out, &["--closing", "2"]);
    // Measured whatever the figures' status (closing 2 makes site-01's interval wide: exit 5).
    assert!(matches!(r.status.code(), Some(0 | 5)), "{}", stderr(&r));
    let ev = events(&r);
    assert_eq!(sites_with(&ev, "done"), ["site-01", "site-02"]);
    assert_eq!(sites_with(&ev, "routed").len(), 1);
}

pub(crate) fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &to.join(e.file_name()));
        } else {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

#[test]
fn survey_killed_after_a_site_resumes_without_recomputing_it() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let r = survey(&f.catalog, &f.mosaic, &out, &["--abort-after", "1"]);
    assert!(!r.status.success(), "aborted");
    assert!(r.status.code().is_none(), "killed by a signal");
    // The finished site is complete and recorded; the lock and the spill files are left over.
    let state = read_json(&out.join("state.json"));
    let done: Vec<&String> = state["sites"].as_object().unwrap().keys().collect();
    assert_eq!(done, ["site-01"]);
    assert!(out.join(".lock").exists() && out.join(".spill").exists());
    let report = out.join("site-01/report.json");
    let (before, bytes) = (mtime(&report), std::fs::read(&report).unwrap());
    assert!(!out.join("summary.json").exists());

    let r = survey(&f.catalog, &f.mosaic, &out, &[]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let ev = events(&r);
    assert_eq!(sites_with(&ev, "stale_lock").len(), 1, "{}", stderr(&r));
    assert_eq!(sites_with(&ev, "skip"), ["site-01"]);
    assert_eq!(sites_with(&ev, "done"), ["site-02"]);
    assert_eq!(
        (mtime(&report), std::fs::read(&report).unwrap()),
        (before, bytes)
    );
    assert_eq!(
        results(&read_json(&out.join("summary.json"))),
        results(&f.summary)
    );
    assert!(!out.join(".lock").exists() && !out.join(".spill").exists());
}

#[test]
fn survey_second_run_on_a_folder_is_busy_and_a_killed_run_resumes() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let mut first = survey_cmd(&f.catalog, &f.mosaic, &out, &[])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t = Instant::now();
    while !out.join(".lock").exists() {
        assert!(t.elapsed() < Duration::from_secs(60), "no lock");
        std::thread::sleep(Duration::from_millis(20));
    }
    let t = Instant::now();
    let second = survey(&f.catalog, &f.mosaic, &out, &[]);
    assert_eq!(second.status.code(), Some(4), "{}", stderr(&second));
    assert!(t.elapsed() < Duration::from_secs(3));
    assert!(stderr(&second).contains("busy"), "{}", stderr(&second));
    assert!(
        first.try_wait().unwrap().is_none(),
        "the first run was still going"
    );
    // kill -9 wherever the first run is, then a run completes the rest.
    first.kill().unwrap();
    first.wait().unwrap();
    let r = survey(&f.catalog, &f.mosaic, &out, &[]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    assert_eq!(
        results(&read_json(&out.join("summary.json"))),
        results(&f.summary)
    );
}

#[test]
fn survey_shards_merge_into_the_unsharded_summary() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    // The mosaic's catalog plus a site outside it, which fails alone.
    let mut text = std::fs::read_to_string(&f.catalog).unwrap();
    text += "\n[[site]]\nid = \"far-away\"\ncenter = [100.0, 200.0]\nradius_m = 30.0\n\
             reference = \"mosaic.sites/site-01.profile.toml\"\n";
    let catalog = f.catalog.with_file_name("with-far-away.sites.toml");
    std::fs::write(&catalog, text).unwrap();
    let shard = |i: &str| {
        let out = dir.path().join(format!("shard-{}", &i[..1]));
        let r = survey(&catalog, &f.mosaic, &out, &["--shard", i]);
        (r, out)
    };
    // FNV-1a of the ids: site-02 is in shard 1, site-01 and far-away in shard 2.
    let (r1, s1) = shard("1/2");
    assert_eq!(r1.status.code(), Some(0), "{}", stderr(&r1));
    let (r2, s2) = shard("2/2");
    assert_eq!(r2.status.code(), Some(3), "{}", stderr(&r2));
    assert_eq!(
        sites_with(&events(&r2), "done"),
        ["site-01"],
        "others still measured"
    );
    assert_eq!(sites_with(&events(&r2), "failed"), ["far-away"]);
    let ids = |s: &Path| -> Vec<String> {
        read_json(&s.join("summary.json"))["sites"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["id"].as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(ids(&s1), ["site-02"]);
    assert_eq!(ids(&s2), ["far-away", "site-01"]);

    let merged = dir.path().join("merged");
    let r = zedi(&[
        "survey-merge",
        s1.to_str().unwrap(),
        s2.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(3), "{}", stderr(&r));
    let m = read_json(&merged.join("summary.json"));
    let mut want = results(&f.summary);
    want.insert(
        0,
        serde_json::json!(["far-away", "failed", null, null, null, null, null]),
    );
    assert_eq!(results(&m), want);
    let far = &m["sites"][0];
    assert!(
        far["error"]
            .as_str()
            .unwrap()
            .contains("no point of any mosaic"),
        "{far}"
    );
    for id in ["site-01", "site-02"] {
        assert!(merged.join(id).join("report.json").is_file());
        assert!(merged.join(id).join("report.html").is_file());
    }
    let html = std::fs::read_to_string(merged.join("index.html")).unwrap();
    assert!(html.contains("far-away") && html.contains("stroke-dasharray"));

    // A site in two inputs is refused; so is a bad shard.
    let r = zedi(&[
        "survey-merge",
        s2.to_str().unwrap(),
        s2.to_str().unwrap(),
        "--out",
        dir.path().join("m2").to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(1));
    assert!(stderr(&r).contains("is in both"), "{}", stderr(&r));
    let (r, _) = shard("3/2");
    assert_eq!(r.status.code(), Some(2), "{}", stderr(&r));
}

/// A small catalog folder: a tiny cloud (made by synth) and its reference profile.
fn small(dir: &Path) -> (PathBuf, PathBuf) {
    let cloud = dir.join("tiny.ply");
    zedi_ok(&[
        "synth",
        "--quiet",
        "--points",
        "2000",
        "--out",
        cloud.to_str().unwrap(),
    ]);
    (cloud, dir.join("tiny.profile.toml"))
}

#[test]
fn survey_catalog_errors_name_the_file_and_the_site() {
    let dir = tempfile::tempdir().unwrap();
    let (cloud, _) = small(dir.path());
    let site = |id: &str, extra: &str| {
        format!(
            "[[site]]\nid = \"{id}\"\ncenter = [0.0, 0.0]\nradius_m = 10.0\nreference = \"tiny.profile.toml\"\n{extra}\n"
        )
    };
    let cases = [
        (
            site("a", "") + &site("b", "") + &site("a", ""),
            "site 'a' (entry 3): duplicate id, first used by entry 1",
        ),
        (
            site("a", "").replace("tiny.profile", "nope"),
            "site 'a' (entry 1): reference 'nope.toml' not found",
        ),
        (
            site("a", "plane_distanc = 0.1"),
            "site 'a' (entry 1): unknown field `plane_distanc`",
        ),
        (
            site("a", "sor_k = \"eight\""),
            "site 'a' (entry 1): invalid type",
        ),
        (
            site("a", "roi = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]"),
            "site 'a' (entry 1): give either `center` and `radius_m`, or `roi`, not both",
        ),
        (
            site("a/b", ""),
            "site 'a/b' (entry 1): id 'a/b' must be letters",
        ),
        (
            "[[site]]\nname = \"x\"\n".to_string(),
            "site 1: missing `id`",
        ),
        (
            site("a", "plane_distance = -1.0"),
            "site 'a' (entry 1): plane_distance must be a number above 0",
        ),
        (
            "site = 3\n".to_string(),
            "`site` must be an array of tables",
        ),
    ];
    for (i, (text, want)) in cases.iter().enumerate() {
        let catalog = dir.path().join(format!("c{i}.toml"));
        std::fs::write(&catalog, text).unwrap();
        let out = dir.path().join(format!("out{i}"));
        let r = survey(&catalog, &cloud, &out, &[]);
        let err = stderr(&r);
        assert_eq!(r.status.code(), Some(1), "{want}: {err}");
        assert!(err.contains(&format!("c{i}.toml")), "{want}: {err}");
        assert!(err.contains(want), "want '{want}' in: {err}");
        assert_eq!(
            err.lines().filter(|l| l.starts_with("zedi: ")).count(),
            1,
            "{err}"
        );
    }
}

#[test]
fn survey_site_outside_every_mosaic_fails_alone() {
    let dir = tempfile::tempdir().unwrap();
    let (cloud, _) = small(dir.path());
    let catalog = dir.path().join("sites.toml");
    std::fs::write(
        &catalog,
        "[[site]]\nid = \"nowhere\"\nroi = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]\n\
         reference = \"tiny.profile.toml\"\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let r = survey(&catalog, &cloud, &out, &[]);
    assert_eq!(r.status.code(), Some(3), "{}", stderr(&r));
    assert!(stderr(&r).contains("1 of 1 sites failed"), "{}", stderr(&r));
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["sites"][0]["status"], "failed");
    assert_eq!(s["sites"][0]["damage_percent"], Value::Null);
    assert!(s["sites"][0]["error"]
        .as_str()
        .unwrap()
        .contains("no point of any mosaic falls inside its area"));
    // A failed site is tried again on the next run (its cause may have been passing).
    let r = survey(&catalog, &cloud, &out, &[]);
    assert_eq!(r.status.code(), Some(3));
    assert_eq!(sites_with(&events(&r), "failed"), ["nowhere"]);
}

/// The Slurm path for real: tools/cluster/survey.sbatch as a two-task job array, then
/// survey-merge, equals the unsharded run. Needs a running Slurm (sbatch on PATH, SLURM_CONF as
/// needed) and ZEDI_TEST_SLURM=1; skipped otherwise (docs/cluster.md).
#[test]
fn survey_slurm_job_array_merges_like_unsharded() {
    if std::env::var("ZEDI_TEST_SLURM").as_deref() != Ok("1") {
        eprintln!("skipped: set ZEDI_TEST_SLURM=1 with a running Slurm to test the job array");
        return;
    }
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/cluster/survey.sbatch");
    let r = Command::new("sbatch")
        .args(["--wait", "--array=1-2", "--output"])
        .arg(root.join("task-%a.log"))
        .arg(&script)
        .arg(&f.catalog)
        .arg(root)
        .arg(&f.mosaic)
        .env("ZEDI", env!("CARGO_BIN_EXE_zedi"))
        .output()
        .expect("sbatch runs");
    assert!(r.status.success(), "sbatch: {}", stderr(&r));
    let merged = root.join("all");
    zedi_ok(&[
        "survey-merge",
        root.join("shard-1").to_str().unwrap(),
        root.join("shard-2").to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(
        results(&read_json(&merged.join("summary.json"))),
        results(&f.summary)
    );
}

/// The routing pass on two mosaics with overlapping site areas: each spill file holds exactly
/// the points a brute-force test puts in its area, from both mosaics, in order, with their
/// colour; a point in two areas is in both files. A tiny buffer budget forces many appends.
#[test]
fn survey_routing_matches_brute_force_over_two_mosaics() {
    use zedi::survey::{route::route, Area};
    let dir = tempfile::tempdir().unwrap();
    let clouds = [
        cloud(30_000, 690_000.0, 2_340_000.0),
        cloud(20_000, 690_060.0, 2_340_030.0),
    ];
    let paths: Vec<PathBuf> = clouds
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let p = dir.path().join(format!("m{i}.ply"));
            std::fs::write(&p, ply_bytes(c, "binary_little_endian", "double")).unwrap();
            p
        })
        .collect();
    let sources: Vec<_> = paths.iter().map(|p| zedi::io::open(p).unwrap()).collect();
    let areas = vec![
        Area::Circle {
            center: [690_070.0, 2_340_050.0],
            radius_m: 25.0,
        },
        Area::Polygon {
            roi: vec![
                [690_050.0, 2_340_020.0],
                [690_110.0, 2_340_040.0],
                [690_080.0, 2_340_090.0],
            ],
        },
        Area::Circle {
            center: [0.0, 0.0],
            radius_m: 5.0,
        },
    ];
    let opts = zedi::stream::StreamOptions::with_threads(2);
    let spill = dir.path().join("spill");
    let routed = route(&sources, &areas, &spill, &opts, 1).unwrap();
    assert_eq!(routed.points_read, 50_000);
    assert!(routed.files[2].is_none(), "no point in the third area");
    let both = |k: usize| -> Vec<([f64; 3], [u8; 3])> {
        clouds
            .iter()
            .flat_map(|c| c.pts.iter().zip(c.rgb.as_ref().unwrap()))
            .filter(|(p, _)| areas[k].contains(p[0], p[1]))
            .map(|(p, rgb)| (*p, *rgb))
            .collect()
    };
    let mut shared = 0;
    for k in 0..2 {
        let (path, n) = routed.files[k].clone().unwrap();
        let want = both(k);
        assert_eq!(n as usize, want.len());
        assert!(want.len() > 1000, "area {k}: {}", want.len());
        let got = collect(&path, &opts).unwrap();
        let got: Vec<([f64; 3], [u8; 3])> = got
            .pts
            .iter()
            .zip(&got.rgb)
            .map(|(p, c)| (*p, c.map(|v| (v / 257) as u8)))
            .collect();
        // Coordinates travel as f32 relative to an origin (docs/architecture.md): within 1 mm.
        assert_eq!(got.len(), want.len());
        for (i, (g, w)) in got.iter().zip(&want).enumerate() {
            let d = (0..3).map(|a| (g.0[a] - w.0[a]).abs()).fold(0.0, f64::max);
            assert!(
                d < 1e-3 && g.1 == w.1,
                "area {k}, point {i}: {g:?} vs {w:?}"
            );
        }
        shared += want
            .iter()
            .filter(|(p, _)| areas[1 - k].contains(p[0], p[1]))
            .count();
    }
    assert!(shared > 0, "the areas overlap");
}
