//! What a person sees on stderr: `-v` says what each stage decided (the values report.json
//! records), stdout does not change with it, and the progress line is drawn on a terminal only.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crate::util::*;

/// A small damaged pagoda, made once for the module's tests.
struct Scene {
    dir: PathBuf,
    cloud: PathBuf,
    reference: PathBuf,
}

fn scene() -> &'static Scene {
    static S: OnceLock<Scene> = OnceLock::new();
    S.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("progress-fixture");
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        synth_scene(&dir, "s.ply", &["--points", "300000", "--seed", "5"]);
        Scene {
            cloud: dir.join("s.ply"),
            reference: dir.join("s.profile.toml"),
            dir,
        }
    })
}

/// `zedi run` on the scene into `out`, with `extra` options.
fn run(out: &str, extra: &[&str]) -> std::process::Output {
    let s = scene();
    let out = s.dir.join(out);
    let mut args = vec![
        "run",
        s.cloud.to_str().unwrap(),
        "--reference",
        s.reference.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--force",
    ];
    args.extend_from_slice(extra);
    let o = zedi(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    o
}

/// The line of `stderr` that starts with `zedi: {what}:`.
fn line<'a>(stderr: &'a str, what: &str) -> &'a str {
    let start = format!("zedi: {what}: ");
    stderr
        .lines()
        .find(|l| l.starts_with(&start))
        .unwrap_or_else(|| panic!("no '{start}' line in:\n{stderr}"))
}

/// Whether `text` holds anything a progress line draws: escape codes, carriage returns, the
/// spinner's braille or the bar's blocks.
fn has_progress_marks(text: &str) -> bool {
    text.chars().any(|c| {
        c == '\x1b' || c == '\r' || ('\u{2800}'..='\u{28ff}').contains(&c) || "━░█".contains(c)
    })
}

#[test]
fn verbose_names_what_each_stage_of_a_run_decided() {
    let o = run("v", &["-v", "--json"]);
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let e = stderr(&o);
    let roi = line(&e, "roi");
    assert!(
        roi.contains(&format!(
            "{} of {} points inside",
            r["points"]["roi"], r["points"]["input"]
        )),
        "{roi}"
    );
    let plane = line(&e, "ground plane");
    assert!(
        plane.contains(&format!("{} inliers", r["plane"]["inliers"])),
        "{plane}"
    );
    assert!(
        plane.contains(&format!(
            "tilt {:.2}°",
            r["plane"]["tilt_deg"].as_f64().unwrap()
        )),
        "{plane}"
    );
    let outliers = line(&e, "outliers");
    // `denoised`: the ROI's points less the outliers.
    let removed = r["points"]["roi"].as_u64().unwrap() - r["points"]["denoised"].as_u64().unwrap();
    assert!(
        outliers.contains(&format!("{removed} removed")),
        "{outliers}"
    );
    let clusters = line(&e, "clusters");
    assert!(
        clusters.contains(&format!(
            "kept the largest, {} points",
            r["points"]["structure"]
        )),
        "{clusters}"
    );
    let lattice = line(&e, "lattice");
    let cell = r["lattice"]["cell_m"].as_f64().unwrap();
    assert!(lattice.contains(&format!("cell {cell:.4}")), "{lattice}");
    // The parameters derived from the data after the cleaning, each with its measurement.
    let tolerance = format!(
        "zedi: parameter tolerance_m = {:.4} (measured): 2 cells",
        r["lattice"]["tolerance_m"].as_f64().unwrap()
    );
    assert!(
        e.lines().any(|l| l == tolerance),
        "no '{tolerance}' in:\n{e}"
    );
    let placement = line(&e, "placement");
    let yaw = r["placement"]["yaw_deg"].as_f64().unwrap();
    assert!(
        placement.contains(&format!("yaw {yaw:.2}° (fitted)")),
        "{placement}"
    );
    let damage = line(&e, "damage");
    let d = r["damage_percent"].as_f64().unwrap();
    assert!(damage.contains(&format!("{d:.2} % missing")), "{damage}");
    let interval = r["damage_percent_interval"].as_array().unwrap();
    let uncertainty = line(&e, "uncertainty");
    assert!(
        uncertainty.contains(&format!(
            "[{:.2}, {:.2}] %",
            interval[0].as_f64().unwrap(),
            interval[1].as_f64().unwrap()
        )),
        "{uncertainty}"
    );
    assert_eq!(
        line(&e, "status"),
        format!("zedi: status: {}", r["status"].as_str().unwrap())
    );
    assert!(!has_progress_marks(&e), "{e:?}");
}

#[test]
fn verbose_names_what_the_cleaning_decided() {
    let s = scene();
    let out = s.dir.join("m.ply");
    let o = zedi(&[
        "clean",
        s.cloud.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--force",
        "--json",
        "-v",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let e = stderr(&o);
    let plane = line(&e, "ground plane");
    assert!(
        plane.contains(&format!("{} inliers", r["plane"]["inliers"])),
        "{plane}"
    );
    let clusters = line(&e, "clusters");
    assert!(
        clusters.contains(&format!("{} at distance", r["clusters"])),
        "{clusters}"
    );
    assert!(line(&e, "tiles").contains(&format!("tiles: {} of", r["tiles"])));
}

#[test]
fn stdout_is_the_same_with_and_without_verbose() {
    // The summary's last line holds the run's seconds: the rest must match byte for byte.
    let text = |o: &std::process::Output| -> String {
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .filter(|l| !l.contains(" s; report in "))
            .map(|l| format!("{l}\n"))
            .collect()
    };
    let plain = run("same", &[]);
    let verbose = run("same", &["-v"]);
    assert_eq!(text(&plain), text(&verbose));
    assert!(text(&plain).contains("damage "), "{}", text(&plain));
    assert!(stderr(&verbose).len() > stderr(&plain).len());
}

#[test]
fn off_a_terminal_stderr_holds_messages_only() {
    let o = run("quiet-tty", &[]);
    let e = stderr(&o);
    assert!(!has_progress_marks(&e), "{e:?}");
    // Without -v: the notes and warnings of today, and none of -v's lines.
    assert!(e.lines().all(|l| l.starts_with("zedi: ")), "{e}");
    assert!(!e.contains("zedi: ground plane:"), "{e}");
    let s = scene();
    for args in [
        vec!["info", s.cloud.to_str().unwrap()],
        vec!["info", "--tiles", s.cloud.to_str().unwrap()],
    ] {
        let o = zedi(&args);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        assert_eq!(stderr(&o), "", "{args:?}");
    }
}

/// `script` gives the binary a terminal, where the line is drawn: it names the passes.
#[test]
fn on_a_terminal_the_line_names_its_passes() {
    if std::process::Command::new("script")
        .arg("--version")
        .output()
        .is_err()
    {
        eprintln!("skipped: no `script` to give zedi a terminal");
        return;
    }
    let s = scene();
    let command = |extra: &str| {
        format!(
            "{} run {} --reference {} --out {} --force {extra}",
            zedi_bin().display(),
            s.cloud.display(),
            s.reference.display(),
            s.dir.join("tty").display()
        )
    };
    let under_pty = |cmd: String| {
        let o = std::process::Command::new("script")
            .args(["-qec", &cmd, "/dev/null"])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let shown = under_pty(command(""));
    for label in [
        "reading 1/2: bounds and sample",
        "reading 2/2: ROI, ground and candidates",
    ] {
        assert!(shown.contains(label), "no '{label}' in {shown:?}");
    }
    // The results are printed after the line is cleared, whole.
    assert!(shown.contains("status ok"), "{shown:?}");
    let quiet = under_pty(command("--quiet"));
    assert!(
        !has_progress_marks(&quiet.replace("\r\n", "\n")),
        "{quiet:?}"
    );
}

#[test]
fn verbose_survey_logs_each_sites_decisions_as_debug_events() {
    let dir = tempfile::tempdir().unwrap();
    let mosaic = dir.path().join("m.ply");
    synth_scene(
        dir.path(),
        "m.ply",
        &["--sites", "2", "--points", "200000", "--seed", "3"],
    );
    let out = dir.path().join("out");
    let o = zedi(&[
        "survey",
        "--log-format",
        "json",
        "-v",
        dir.path().join("m.sites.toml").to_str().unwrap(),
        mosaic.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(!has_progress_marks(&e), "{e:?}");
    // Every line of the log stays one JSON object.
    let events: Vec<serde_json::Value> = e
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|_| panic!("not JSON: {l}")))
        .collect();
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    for site in summary["sites"].as_array().unwrap() {
        let id = site["id"].as_str().unwrap();
        let Some(report) = site["report"].as_str() else {
            continue;
        };
        let r: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join(report)).unwrap()).unwrap();
        let plane = events
            .iter()
            .find(|ev| {
                ev["level"] == "debug"
                    && ev["site"] == id
                    && ev["message"].as_str().unwrap().starts_with("ground plane:")
            })
            .unwrap_or_else(|| panic!("no plane event of site {id}: {e}"));
        let inliers = format!("{} inliers", r["plane"]["inliers"]);
        assert!(
            plane["message"].as_str().unwrap().contains(&inliers),
            "{plane}"
        );
    }
}
