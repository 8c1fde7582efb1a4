//! Issue 13, hardening: inputs never overwritten, coordinates never degraded by one stray point,
//! nothing left behind or written outside --out, clear messages. One test per item, through the
//! binary.

use std::path::Path;

use crate::util::*;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The `x y z` numbers of an XYZ text file written by zedi.
fn xyz_points(path: &Path) -> Vec<[f64; 3]> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with("//") && !l.trim().is_empty())
        .map(|l| {
            let v: Vec<f64> = l
                .split(|c: char| c == ',' || c.is_whitespace())
                .filter(|t| !t.is_empty())
                .take(3)
                .map(|t| t.parse().unwrap())
                .collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}

/// The scales and offsets, and the raw X, Y, Z integers of every record, of a LAS 1.2 file.
fn las_points(path: &Path) -> (Vec<u8>, Vec<[i32; 3]>) {
    let b = std::fs::read(path).unwrap();
    let u32_at = |o: usize| u32::from_le_bytes(b[o..o + 4].try_into().unwrap()) as usize;
    let (start, len, n) = (
        u32_at(96),
        usize::from(u16::from_le_bytes([b[105], b[106]])),
        u32_at(107),
    );
    let i32_at = |o: usize| i32::from_le_bytes(b[o..o + 4].try_into().unwrap());
    let recs = (0..n)
        .map(|k| start + k * len)
        .map(|o| [i32_at(o), i32_at(o + 4), i32_at(o + 8)])
        .collect();
    (b[131..179].to_vec(), recs)
}

/// Item 2: the origin of the relative coordinates is chosen so that no single point spoils it, a
/// leading (0, 0, 0) or a far outlier alike: XYZ text, PLY doubles and LAS → LAS (exact) keep
/// every other point.
#[test]
fn stray_point_does_not_degrade_coordinates() {
    let d = tempfile::tempdir().unwrap();
    // The issue's reproduction: a leading (0, 0, 0) before a georeferenced point.
    let z = d.path().join("z.xyz");
    std::fs::write(&z, "0 0 0\n690123.457 2340456.789 50.123\n").unwrap();
    let o = d.path().join("o.xyz");
    let r = zedi(&["convert", s(&z), s(&o)]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    assert_eq!(
        xyz_points(&o),
        vec![[0.0, 0.0, 0.0], [690123.457, 2340456.789, 50.123]]
    );

    let base = cloud(300, 690_123.0, 1_340_456.0);
    for (what, stray) in [
        ("origin", [0.0; 3]),
        ("far", [2_000_000.0, 2_000_000.0, 1e5]),
    ] {
        let mut c = base.clone();
        c.pts[0] = stray;
        // XYZ text and PLY doubles, converted to XYZ with their own precision.
        for (name, bytes) in [
            (format!("{what}.xyz"), xyz_bytes(&c)),
            (
                format!("{what}.ply"),
                ply_bytes(&c, "binary_little_endian", "double"),
            ),
        ] {
            let input = d.path().join(&name);
            std::fs::write(&input, bytes).unwrap();
            let out = d.path().join(format!("{name}.out.xyz"));
            let r = zedi(&["convert", s(&input), s(&out)]);
            assert_eq!(r.status.code(), Some(0), "{name}: {}", stderr(&r));
            let got = xyz_points(&out);
            assert_eq!(got.len(), c.pts.len(), "{name}");
            for (i, (g, w)) in got.iter().zip(&c.pts).enumerate().skip(1) {
                for a in 0..3 {
                    assert!(
                        (g[a] - w[a]).abs() < 1e-4,
                        "{name}: point {i}: {g:?} instead of {w:?}"
                    );
                }
            }
        }
        // LAS → LAS with the same scale: exact.
        let input = d.path().join(format!("{what}.las"));
        std::fs::write(&input, las_bytes(&c, false)).unwrap();
        let out = d.path().join(format!("{what}.out.las"));
        let r = zedi(&["convert", s(&input), s(&out)]);
        assert_eq!(r.status.code(), Some(0), "{what}.las: {}", stderr(&r));
        let ((want_t, want), (got_t, got)) = (las_points(&input), las_points(&out));
        assert_eq!(want_t, got_t, "{what}.las: scale and offset");
        assert_eq!(want.len(), got.len());
        for (i, (g, w)) in got.iter().zip(&want).enumerate().skip(1) {
            assert_eq!(g, w, "{what}.las: point {i}");
        }
    }
}

/// A small synthetic scene `name` in `dir` (with its `.profile.toml` beside it).
fn small_scene(dir: &Path, name: &str, points: &str) -> std::path::PathBuf {
    let out = dir.join(name);
    let r = zedi(&["synth", "--quiet", "--points", points, "--out", s(&out)]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    out
}

/// Checks a refusal: exit 1, one line naming `name`, saying `what`.
fn refused(r: &std::process::Output, name: &str, what: &str) {
    let err = stderr(r);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.starts_with("zedi: ") && err.contains(name), "{err}");
    assert!(err.contains(what), "{err}");
}

/// Item 1: no command writes over a file it reads, whether the output is the input's own path, a
/// symlink to it, or one of the report's files; the input is left byte for byte.
#[test]
fn no_command_writes_over_its_input() {
    let d = tempfile::tempdir().unwrap();
    let scene = small_scene(d.path(), "s.ply", "20000");
    let reference = d.path().join("s.profile.toml");
    let original = std::fs::read(&scene).unwrap();
    let c = d.path().join("c.ply");
    std::fs::copy(&scene, &c).unwrap();
    let link = d.path().join("link.ply");
    std::os::unix::fs::symlink(&c, &link).unwrap();
    for out in [&c, &link] {
        let r = zedi(&["clean", s(&c), "--out", s(out), "--force"]);
        refused(&r, "c.ply", "never writes over a file it reads");
    }
    assert_eq!(std::fs::read(&c).unwrap(), original, "clean kept c.ply");

    // `run`: the input as DIR/monument.ply with --keep-cloud, as DIR/slices.csv, and the
    // reference as DIR/report.json.
    let ip = d.path().join("ip");
    std::fs::create_dir(&ip).unwrap();
    let run_keeps = |input: &Path, reference: &Path, kept: &Path, extra: &[&str]| {
        let before = std::fs::read(kept).unwrap();
        let mut args = vec![
            "run",
            s(input),
            "--reference",
            s(reference),
            "--out",
            s(&ip),
        ];
        args.extend_from_slice(extra);
        let r = zedi(&args);
        let name = kept.file_name().unwrap().to_str().unwrap();
        refused(&r, name, "never writes over a file it reads");
        assert_eq!(std::fs::read(kept).unwrap(), before, "{name}");
    };
    let monument = ip.join("monument.ply");
    std::fs::copy(&scene, &monument).unwrap();
    run_keeps(
        &monument,
        &reference,
        &monument,
        &["--keep-cloud", "--force"],
    );
    let csv = ip.join("slices.csv");
    std::fs::write(&csv, xyz_bytes(&cloud(100, 0.0, 0.0))).unwrap();
    run_keeps(&csv, &reference, &csv, &["--force"]);
    let json = ip.join("report.json");
    std::fs::copy(&reference, &json).unwrap();
    run_keeps(&scene, &json, &json, &["--force"]);
}

/// Item 3: `zedi demo` and `zedi synth --sites` replace nothing without --force.
#[test]
fn demo_and_synth_replace_nothing_without_force() {
    let d = tempfile::tempdir().unwrap();
    let demo = d.path().join("D");
    std::fs::create_dir(&demo).unwrap();
    std::fs::write(demo.join("scene.ply"), "mine\n").unwrap();
    let r = zedi(&["demo", "--quiet", "--out", s(&demo), "--points", "10000"]);
    refused(&r, "scene.ply", "pass --force");
    assert_eq!(
        std::fs::read_to_string(demo.join("scene.ply")).unwrap(),
        "mine\n"
    );

    let m = d.path().join("m.ply");
    let sites = d.path().join("m.sites");
    std::fs::create_dir(&sites).unwrap();
    std::fs::write(sites.join("site-01.profile.toml"), "mine\n").unwrap();
    let r = zedi(&[
        "synth",
        "--quiet",
        "--sites",
        "2",
        "--points",
        "20000",
        "--out",
        s(&m),
    ]);
    refused(&r, "site-01.profile.toml", "pass --force");
    assert_eq!(
        std::fs::read_to_string(sites.join("site-01.profile.toml")).unwrap(),
        "mine\n"
    );
    assert!(!m.exists(), "nothing written");
}

/// A one-site summary.json of a shard, its site `id`, with a report.
fn shard_summary(id: &str) -> String {
    serde_json::json!({
        "sites": [{
            "id": id, "status": "ok", "damage_percent": 1.0,
            "damage_percent_interval": [0.5, 1.5], "volume_m3": 9.0,
            "reference_volume_m3": 10.0, "report": format!("{id}/report.json"),
            "error": null, "seconds": 0.0, "name": "x",
            "area": {"center": [0.0, 0.0], "radius_m": 1.0}
        }],
        "seconds": 0.0,
    })
    .to_string()
}

/// Item 8: a shard's summary.json whose id is a path (`../../evil`) is refused before anything
/// is read or written through it.
#[test]
fn survey_merge_refuses_ids_that_escape_out() {
    let d = tempfile::tempdir().unwrap();
    let shard = d.path().join("a/b/shard");
    std::fs::create_dir_all(&shard).unwrap();
    std::fs::write(shard.join("summary.json"), shard_summary("../../evil")).unwrap();
    // What the crafted id points at, so that the old code found something to copy.
    let evil = d.path().join("a/evil");
    std::fs::create_dir_all(&evil).unwrap();
    for f in ["report.json", "report.html", "slices.csv"] {
        std::fs::write(evil.join(f), "{}").unwrap();
    }
    let out = d.path().join("x/y/out");
    let r = zedi(&["survey-merge", s(&shard), "--out", s(&out)]);
    refused(&r, "summary.json", "'../../evil'");
    assert!(!d.path().join("x/evil").exists(), "written beside --out");
}

/// survey-merge checks a shard's summary.json whole before it reads or writes anything through
/// it (the survey-state fuzz target's rule): a report elsewhere than `<id>/report.json`, an area
/// a catalog would refuse, an inverted mosaic box.
#[test]
fn survey_merge_refuses_a_shard_summary_no_survey_wrote() {
    let d = tempfile::tempdir().unwrap();
    let shard = d.path().join("a/b/shard");
    std::fs::create_dir_all(&shard).unwrap();
    let base: serde_json::Value = serde_json::from_str(&shard_summary("one")).unwrap();
    let edit = |f: &dyn Fn(&mut serde_json::Value)| {
        let mut v = base.clone();
        f(&mut v);
        v.to_string()
    };
    for (json, what) in [
        (
            edit(&|v| v["sites"][0]["report"] = "../../evil/report.json".into()),
            "is not 'one/report.json'",
        ),
        (
            edit(&|v| v["sites"][0]["area"]["radius_m"] = (-1.0).into()),
            "`radius_m` must be a number above 0",
        ),
        (
            edit(&|v| v["sites"][0]["area"] = serde_json::json!({"roi": [[0, 0], [1, 1]]})),
            "at least three",
        ),
        (
            edit(&|v| v["mosaics"] = serde_json::json!([[1.0, 0.0, 0.0, 0.0]])),
            "min ≤ max",
        ),
    ] {
        std::fs::write(shard.join("summary.json"), json).unwrap();
        let out = d.path().join("x/y/out");
        let r = zedi(&["survey-merge", s(&shard), "--out", s(&out)]);
        refused(&r, "summary.json", what);
        assert!(!d.path().join("x").exists(), "{what}: nothing written");
    }
}

/// A survey checks its state.json when it reads it back: every id a plain folder name that is
/// its result's own, keys of 16 hex digits, reports at `<id>/report.json`; a state no run wrote
/// is refused (exit 1, naming it) before any mosaic is read.
#[test]
fn survey_refuses_a_state_no_survey_wrote() {
    let d = tempfile::tempdir().unwrap();
    let (catalog, scene) = one_site_catalog(d.path(), "one");
    let entry = |id: &str, key: &str, report: Option<String>| {
        serde_json::json!({
            "key": key,
            "result": {"id": id, "status": "ok", "damage_percent": 1.0,
                "damage_percent_interval": [0.5, 1.5], "volume_m3": 9.0,
                "reference_volume_m3": 10.0, "report": report, "seconds": 0.0}
        })
    };
    let key = "0123456789abcdef";
    let good = entry("one", key, Some("one/report.json".into()));
    for (sites, what) in [
        (
            serde_json::json!({"../../evil": entry("../../evil", key, None)}),
            "'../../evil'",
        ),
        (
            serde_json::json!({"one": entry("../x", key, None)}),
            "holds the result of another site",
        ),
        (
            serde_json::json!({"one": entry("one", "zz", None)}),
            "not 16 hex digits",
        ),
        (
            serde_json::json!({"one": entry("one", key, Some("../../evil/report.json".into()))}),
            "is not 'one/report.json'",
        ),
        (
            serde_json::json!({"one": good.clone(), "summary.json": entry("summary.json", key, None)}),
            "the survey's own files",
        ),
    ] {
        let out = d.path().join("out");
        std::fs::create_dir_all(&out).unwrap();
        let state = serde_json::json!({"version": 1, "sites": sites});
        std::fs::write(out.join("state.json"), state.to_string()).unwrap();
        let r = survey(&catalog, &[&scene], &out);
        refused(&r, "state.json", what);
        assert!(!out.join("summary.json").exists(), "{what}: no summary");
        assert!(!out.join("one").exists(), "{what}: nothing measured");
    }
}

/// A catalog of one site `id` around a synthetic scene, and the scene.
fn one_site_catalog(dir: &Path, id: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let scene = dir.join("scene.ply");
    if !scene.exists() {
        small_scene(dir, "scene.ply", "20000");
    }
    let catalog = dir.join("sites.toml");
    std::fs::write(
        &catalog,
        format!(
            "[[site]]\nid = \"{id}\"\ncenter = [0.0, 0.0]\nradius_m = 50.0\nreference = \"scene.profile.toml\"\n"
        ),
    )
    .unwrap();
    (catalog, scene)
}

/// `zedi survey --quiet CATALOG MOSAICS… --out OUT`.
fn survey(catalog: &Path, mosaics: &[&Path], out: &Path) -> std::process::Output {
    let mut args = vec!["survey", "--quiet", s(catalog)];
    args.extend(mosaics.iter().map(|m| s(m)));
    args.extend(["--out", s(out)]);
    zedi(&args)
}

/// Item 9: the survey's own file names and ids too long to name a folder are refused when the
/// catalog is read (exit 1, naming the catalog), not at run time.
#[test]
fn catalog_refuses_reserved_and_overlong_ids() {
    let d = tempfile::tempdir().unwrap();
    let long = "a".repeat(300);
    for (id, what) in [
        ("summary.json", "the survey's own files"),
        ("State.json", "the survey's own files"),
        ("index.html", "the survey's own files"),
        (long.as_str(), "300 characters long"),
    ] {
        let (catalog, scene) = one_site_catalog(d.path(), id);
        let out = d.path().join("out");
        let r = survey(&catalog, &[&scene], &out);
        refused(&r, "sites.toml", what);
        assert!(!out.exists(), "{id}: no output folder left");
    }
}

/// Item 10: one mosaic given twice, by the same path, a symlink or a hard link, is refused.
#[test]
fn same_mosaic_twice_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let (catalog, scene) = one_site_catalog(d.path(), "one");
    let link = d.path().join("link.ply");
    std::os::unix::fs::symlink(&scene, &link).unwrap();
    let hard = d.path().join("hard.ply");
    std::fs::hard_link(&scene, &hard).unwrap();
    for twice in [&scene, &link, &hard] {
        let out = d.path().join("out");
        let r = survey(&catalog, &[&scene, twice], &out);
        refused(
            &r,
            twice.file_name().unwrap().to_str().unwrap(),
            "count twice",
        );
        assert!(!out.exists(), "no output folder left");
    }
}

/// Item 11: a --force re-run that fails part way (here report.html cannot be written) leaves no
/// report.json beside a mixed set: report.json present means the set is complete and of one run.
#[test]
fn failed_rerun_leaves_no_mixed_report() {
    let d = tempfile::tempdir().unwrap();
    let scene = small_scene(d.path(), "s.ply", "300000");
    let reference = d.path().join("s.profile.toml");
    let out = d.path().join("r");
    let args = [
        "run",
        s(&scene),
        "--reference",
        s(&reference),
        "--out",
        s(&out),
        "--quiet",
    ];
    let r = zedi(&args);
    // Written whole, whatever the figure's status (5: unreliable, on this sparse scene).
    assert!(matches!(r.status.code(), Some(0 | 5)), "{}", stderr(&r));
    let html = out.join("report.html");
    std::fs::remove_file(&html).unwrap();
    std::fs::create_dir(&html).unwrap();
    let mut again = args.to_vec();
    again.extend(["--force", "--slice", "0.3"]);
    let r = zedi(&again);
    assert_eq!(r.status.code(), Some(1), "{}", stderr(&r));
    assert!(out.join("slices.csv").exists());
    assert!(
        !out.join("report.json").exists(),
        "report.json of the old run beside the new slices.csv"
    );
}

/// The `.zedi-*.part` files in `dir`.
fn parts(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".zedi-") && n.ends_with(".part"))
        .collect()
}

/// `zedi convert INPUT TARGET`, started, once its partial output is there.
fn converting(input: &Path, target: &Path) -> std::process::Child {
    let child = std::process::Command::new(zedi_bin())
        .args(["--quiet", "convert", s(input), s(target)])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let dir = target.parent().unwrap();
    let t = std::time::Instant::now();
    while parts(dir).is_empty() && t.elapsed().as_secs() < 30 {
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    assert!(!parts(dir).is_empty(), "the conversion started");
    child
}

/// Nothing outside the output's folder: a cleaning that spills writes its tiles and kept points
/// beside its output, not into TMPDIR (here a folder that does not exist, which failed it), and
/// leaves only its output there.
#[test]
fn a_spilling_clean_writes_only_beside_its_output() {
    let d = tempfile::tempdir().unwrap();
    synth_scene(d.path(), "s.ply", &["--points", "100000"]);
    let folder = d.path().join("o");
    std::fs::create_dir(&folder).unwrap();
    let out = folder.join("c.ply");
    let r = std::process::Command::new(zedi_bin())
        .env("TMPDIR", d.path().join("no-such-folder"))
        .args(["-q", "clean", s(&d.path().join("s.ply")), "--out", s(&out)])
        .args(["--spill", "--json"])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let report: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(report["memory"]["spilled"], true);
    let left: Vec<_> = std::fs::read_dir(&folder)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, vec![std::ffi::OsString::from("c.ply")]);
}

/// Item 12: nothing left behind. A stale `.zedi-*.part` of a killed run (an output, the
/// cleaning's tiles folder, its kept log) is removed by the next write into its folder (other
/// files are not); SIGTERM and SIGINT remove the partial output and
/// exit 143 and 130; a failed run leaves no empty output folder.
#[test]
fn nothing_is_left_behind() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    std::fs::create_dir(&out).unwrap();
    let stale = out.join(".zedi-Ab12Cd.part");
    std::fs::write(&stale, vec![0u8; 4096]).unwrap();
    let hour_ago = std::time::SystemTime::now() - std::time::Duration::from_secs(3600);
    std::fs::File::options()
        .write(true)
        .open(&stale)
        .unwrap()
        .set_modified(hour_ago)
        .unwrap();
    // The cleaning's tiles folder and kept log of a run killed by kill -9.
    let tiles = out.join(".zedi-tiles-Ef34Gh.part");
    std::fs::create_dir(&tiles).unwrap();
    std::fs::write(tiles.join("tile-0.bin"), vec![0u8; 4096]).unwrap();
    let kept = out.join(".zedi-kept-Ij56Kl.part");
    std::fs::write(&kept, vec![0u8; 4096]).unwrap();
    for old in [&tiles, &kept] {
        std::fs::File::open(old)
            .unwrap()
            .set_modified(hour_ago)
            .unwrap();
    }
    let other = out.join(".zedi-notes.txt");
    std::fs::write(&other, "mine").unwrap();
    let xyz = d.path().join("in.xyz");
    std::fs::write(&xyz, xyz_bytes(&cloud(1_000_000, 690_000.0, 2_340_000.0))).unwrap();
    let small = d.path().join("small.xyz");
    std::fs::write(&small, xyz_bytes(&cloud(10, 0.0, 0.0))).unwrap();
    let r = zedi(&["convert", s(&small), s(&out.join("small.ply"))]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    assert!(!stale.exists(), "the stale part is removed");
    assert!(!tiles.exists(), "the stale tiles folder is removed");
    assert!(!kept.exists(), "the stale kept log is removed");
    assert!(other.exists(), "other files are kept");

    for (signal, code) in [("TERM", 143), ("INT", 130)] {
        let target = out.join("big.laz");
        let mut child = converting(&xyz, &target);
        let k = std::process::Command::new("kill")
            .args([&format!("-{signal}"), &child.id().to_string()])
            .status()
            .unwrap();
        assert!(k.success());
        let st = child.wait().unwrap();
        assert_eq!(st.code(), Some(code), "SIG{signal}: {st:?}");
        assert!(parts(&out).is_empty(), "SIG{signal}: {:?}", parts(&out));
        assert!(!target.exists());
    }

    // A run that fails (a bad input) leaves no folder it created.
    let scene = small_scene(d.path(), "s.ply", "20000");
    let bad = d.path().join("bad.ply");
    std::fs::write(&bad, b"ply\nformat ascii 1.0\n").unwrap();
    let new = d.path().join("new");
    let reference = scene.with_extension("profile.toml");
    let r = zedi(&[
        "run",
        s(&bad),
        "--reference",
        s(&reference),
        "--out",
        s(&new.join("nested")),
    ]);
    refused(&r, "bad.ply", "end_header");
    assert!(!new.exists(), "an empty output folder is left");
}

/// Item 16: messages that say what is wrong. A PLY header past 16 MiB, a truncated LAZ, a LAZ
/// corrupt in its middle, a LAS scale of 0 (refused: it put every point at the offset), a lock
/// just created (not "pid 0"), and a catalog name a spreadsheet would run as a formula.
#[test]
fn messages_say_what_is_wrong() {
    let d = tempfile::tempdir().unwrap();
    let info = |name: &str, bytes: &[u8]| {
        let p = d.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        let r = zedi(&["info", s(&p)]);
        assert_eq!(r.status.code(), Some(1), "{name}: {}", stderr(&r));
        assert_eq!(stderr(&r).trim_end().lines().count(), 1, "{}", stderr(&r));
        assert!(stderr(&r).contains(name), "{}", stderr(&r));
        stderr(&r)
    };
    let mut long = b"ply\nformat ascii 1.0\n".to_vec();
    while long.len() <= 17 << 20 {
        long.extend_from_slice(&[b"comment ".as_slice(), &[b'x'; 1000], b"\n"].concat());
    }
    let err = info("long.ply", &long);
    assert!(err.contains("16 MiB"), "{err}");

    let laz = las_bytes(&cloud(200_000, 690_000.0, 1_340_000.0), true);
    let err = info("cut.laz", &laz[..laz.len() / 2]);
    assert!(err.contains("truncated"), "{err}");
    let mut bad = laz.clone();
    let mid = bad.len() / 2;
    bad[mid..mid + 400].iter_mut().for_each(|b| *b ^= 0x5a);
    let p = d.path().join("bad.laz");
    std::fs::write(&p, &bad).unwrap();
    let r = zedi(&["info", s(&p)]);
    if r.status.code() != Some(0) {
        assert!(!stderr(&r).contains("after point 0"), "{}", stderr(&r));
    }

    let mut las = las_bytes(&cloud(100, 690_000.0, 1_340_000.0), false);
    las[131..139].copy_from_slice(&0f64.to_le_bytes());
    let err = info("scale0.las", &las);
    assert!(err.contains("x scale is 0"), "{err}");

    let (catalog, scene) = one_site_catalog(d.path(), "one");
    let out = d.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join(".lock"), "").unwrap();
    let r = survey(&catalog, &[&scene], &out);
    assert_eq!(r.status.code(), Some(4), "{}", stderr(&r));
    assert!(!stderr(&r).contains("pid 0"), "{}", stderr(&r));
    std::fs::remove_file(out.join(".lock")).unwrap();

    // A site far from the scene fails (no point), and its name comes out of summary.csv quoted.
    std::fs::write(
        &catalog,
        "[[site]]\nid = \"far\"\nname = \"=HYPERLINK(1)\"\ncenter = [1e6, 1e6]\nradius_m = 5.0\nreference = \"scene.profile.toml\"\n",
    )
    .unwrap();
    let r = survey(&catalog, &[&scene], &out);
    assert_eq!(r.status.code(), Some(3), "{}", stderr(&r));
    let csv = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    assert!(csv.contains(",'=HYPERLINK(1),"), "{csv}");
}

/// Item 4: an input truncated in place while zedi has it mapped is a one-line error naming the
/// file (exit 1), not a SIGBUS, and leaves no partial output.
#[test]
fn input_shrinking_while_read_is_an_error() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("in.ply");
    std::fs::write(
        &input,
        ply_bytes(&cloud(2_000_000, 0.0, 0.0), "binary_little_endian", "float"),
    )
    .unwrap();
    let out = d.path().join("out");
    std::fs::create_dir(&out).unwrap();
    // Truncate once the conversion writes (the input is mapped by then).
    let child = converting(&input, &out.join("o.laz"));
    std::fs::File::options()
        .write(true)
        .open(&input)
        .unwrap()
        .set_len(1000)
        .unwrap();
    let r = child.wait_with_output().unwrap();
    refused(&r, "in.ply", "shrank while zedi read it");
    assert!(parts(&out).is_empty(), "{:?}", parts(&out));
    assert!(!out.join("o.laz").exists());
}

/// Item 13: copies of one point do not make the outlier stage quadratic: 150 000 identical points
/// cleaned with --roi finish within 30 s (0.2 s here; the previous build was still running).
#[test]
fn duplicate_points_are_not_quadratic() {
    let n = 150_000;
    let mut b = format!("ply\nformat binary_little_endian 1.0\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\nend_header\n").into_bytes();
    for _ in 0..n {
        for v in [10.0f32, 20.0, 5.0] {
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    let (d, input) = file("dup.ply", &b);
    let out = d.path().join("out.ply");
    let mut child = std::process::Command::new(zedi_bin())
        .args([
            "--quiet",
            "clean",
            s(&input),
            "--out",
            s(&out),
            "--roi",
            "0,100,0,100",
        ])
        .spawn()
        .unwrap();
    let t = std::time::Instant::now();
    let limit = std::time::Duration::from_secs(30);
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break Some(st);
        }
        if t.elapsed() > limit {
            child.kill().unwrap();
            child.wait().unwrap();
            break None;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let status = status.unwrap_or_else(|| panic!("still running after {limit:?}"));
    assert!(status.success(), "{status:?}");
}

/// Checks a usage error: exit 2, one line naming the option, saying what is allowed.
fn usage_refused(r: &std::process::Output, args: &[&str], what: &str) {
    let err = stderr(r);
    assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{args:?}: one line: {err}"
    );
    assert!(err.starts_with("zedi: "), "{args:?}: {err}");
    assert!(err.contains(what), "{args:?}: want '{what}' in: {err}");
}

/// The `[min, max]` corners of a cloud's bounds, from `zedi info --json`.
fn bounds_of(cloud: &Path) -> ([f64; 3], [f64; 3]) {
    let r = zedi(&["info", "--json", s(cloud)]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let corner =
        |k: &str| -> [f64; 3] { std::array::from_fn(|a| v["bounds"][k][a].as_f64().unwrap()) };
    (corner("min"), corner("max"))
}

/// Item 5: absurd per-site values are refused when the catalog is read, naming the catalog, the
/// site and the key (exit 1, nothing written); a site that fails at run time fails alone: the
/// others are measured, the summary written, exit 3, no .lock or .spill left.
#[test]
fn catalog_bounds_site_options_and_a_failing_site_fails_alone() {
    let d = tempfile::tempdir().unwrap();
    let scene = small_scene(d.path(), "scene.ply", "20000");
    let (lo, hi) = bounds_of(&scene);
    let (cx, cy) = ((lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0);
    let site = |id: &str, x: f64, y: f64, r: f64, extra: &str| {
        format!("[[site]]\nid = \"{id}\"\ncenter = [{x:?}, {y:?}]\nradius_m = {r:?}\nreference = \"scene.profile.toml\"\n{extra}\n")
    };
    let catalog = d.path().join("sites.toml");
    let out = d.path().join("out");
    for (extra, what) in [
        (
            "tolerance = 1e12",
            "tolerance must be a number from 0 to 1000, not 1e12",
        ),
        (
            "cell = 1e308",
            "cell must be a number from 0.001 to 100, not 1e308",
        ),
        (
            "slice = 0.0",
            "slice must be a number from 0.001 to 100, not 0",
        ),
        (
            "sor_k = 100000",
            "sor_k must be a number from 1 to 256, not 1e5",
        ),
        (
            "closing = 1000",
            "closing must be a number from 0 to 16, not 1000",
        ),
        (
            "yaw = nan",
            "yaw must be a number from -360 to 360, not NaN",
        ),
        (
            "base_z = inf",
            "base_z must be a number from -1e7 to 1e7, not inf",
        ),
        (
            "plane_max_angle = 400.0",
            "plane_max_angle must be a number from 0 to 90",
        ),
        ("voxel = -1.0", "voxel must be a number above 0"),
    ] {
        let text = site("good", cx, cy, 30.0, "") + &site("bad", cx, cy, 30.0, extra);
        std::fs::write(&catalog, text).unwrap();
        let r = survey(&catalog, &[&scene], &out);
        refused(&r, "sites.toml", &format!("site 'bad' (entry 2): {what}"));
        assert!(!out.exists(), "{extra}: nothing written");
    }
    // An area no mosaic could hold is refused too.
    std::fs::write(&catalog, site("huge", cx, cy, 1e300, "")).unwrap();
    let r = survey(&catalog, &[&scene], &out);
    refused(
        &r,
        "sites.toml",
        "site 'huge' (entry 1): `radius_m` must be",
    );

    // Measured, failing at run time (ground alone: no structure), holding no point.
    let text = site("good", cx, cy, 30.0, "")
        + &site("ground", lo[0] + 3.0, lo[1] + 3.0, 2.0, "")
        + &site("away", 0.0, 0.0, 2.0, "");
    std::fs::write(&catalog, text).unwrap();
    let r = survey(&catalog, &[&scene], &out);
    let err = stderr(&r);
    assert_eq!(r.status.code(), Some(3), "{err}");
    assert_eq!(
        err.lines().last().unwrap(),
        format!(
            "zedi: 2 of 3 sites failed (see {})",
            out.join("summary.json").display()
        )
    );
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let by_id = |id: &str| {
        summary["sites"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["id"] == id)
            .unwrap_or_else(|| panic!("{id} in {summary}"))
            .clone()
    };
    let good = by_id("good");
    assert_ne!(good["status"], "failed", "{good}");
    assert_eq!(good["report"], "good/report.json");
    assert!(out.join("good/report.json").is_file());
    let ground = by_id("ground");
    assert_eq!(ground["status"], "failed");
    assert!(
        ground["error"]
            .as_str()
            .unwrap()
            .contains("no structure stands above the ground"),
        "{ground}"
    );
    assert_eq!(by_id("away")["status"], "failed");
    assert!(!out.join(".lock").exists() && !out.join(".spill").exists());
}

/// Item 6: every numeric option has a range (NaN and infinities refused), checked before any
/// work with one line naming the option (exit 2), and so is every option's value that does not
/// parse (issue 14); `--memory` is one parser for every command;
/// the chunks in flight and the tile tables are planned within `--memory`.
#[test]
fn every_numeric_option_has_a_range() {
    let d = tempfile::tempdir().unwrap();
    let scene = small_scene(d.path(), "s.ply", "20000");
    let reference = d.path().join("s.profile.toml");
    let (sc, rf) = (s(&scene), s(&reference));
    let out = d.path().join("o.ply");
    let o = s(&out);
    let dir = d.path().join("r");
    let rd = s(&dir);
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--threads", "20000", "info", sc], "--threads must be a number from 1 to 1024, not 20000"),
        (vec!["--threads", "0", "info", sc], "--threads must be a number from 1 to 1024, not 0"),
        (vec!["--chunk-points", "0", "info", sc], "--chunk-points must be a number from 1 to 16777216, not 0"),
        (vec!["info", sc, "--tiles", "--voxel", "nan"], "--voxel must be a number above 0"),
        (vec!["clean", sc, "--out", o, "--tile", "0"], "--tile must be a number above 0 and at most 1e5, not 0"),
        (vec!["clean", sc, "--out", o, "--sor-k", "100000"], "--sor-k must be a number from 1 to 256, not 1e5"),
        (vec!["clean", sc, "--out", o, "--plane-max-angle", "91"], "--plane-max-angle must be a number from 0 to 90, not 91"),
        (vec!["clean", sc, "--out", o, "--roi-margin=-1"], "--roi-margin must be a number from 0 to 1e4, not -1"),
        (vec!["clean", sc, "--out", o, "--cluster-distance", "inf"], "--cluster-distance must be a number above 0"),
        (vec!["clean", sc, "--out", o, "--radius-outliers", "0.1,100000"], "--radius-outliers '0.1,100000'"),
        (vec!["clean", sc, "--out", o, "--memory", "lots"], "--memory 'lots': expected a size such as 256M or 1G"),
        (vec!["clean", sc, "--out", o, "--memory", "0"], "--memory '0'"),
        (vec!["clean", sc, "--out", o, "--memory", "1e30G"], "--memory '1e30G': must be from 1 MiB to 1 PiB"),
        (vec!["run", sc, "--reference", rf, "--out", rd, "--tolerance", "1e5"], "--tolerance must be a number from 0 to 1000, not 1e5"),
        (vec!["run", sc, "--reference", rf, "--out", rd, "--tolerance", "nan"], "--tolerance must be a number from 0 to 1000, not NaN"),
        (vec!["run", sc, "--reference", rf, "--out", rd, "--cell", "0.0005", "--slice", "0.0005"], "--slice must be a number from 0.001 to 100, not 5e-4"),
        (vec!["run", sc, "--reference", rf, "--out", rd, "--cell", "inf"], "--cell must be a number from 0.001 to 100, not inf"),
        (vec!["run", sc, "--reference", rf, "--out", rd, "--closing", "17"], "--closing must be a number from 0 to 16, not 17"),
        (vec!["run", sc, "--reference", rf, "--out", rd, "--bridge", "nan"], "--bridge must be a number from 0 to 1e4, not NaN"),
        (vec!["run", sc, "--reference", rf, "--out", rd, "--base-z", "nan"], "--base-z must be a number from -1e7 to 1e7, not NaN"),
        (vec!["run", sc, "--reference", rf, "--out", rd, "--yaw", "nan"], "--yaw must be a number from -360 to 360, not NaN"),
        (vec!["run", sc, "--reference", rf, "--out", rd, "--center", "1e308,1e308"], "--center '1e308,1e308': expected x,y, each a number from -1e9 to 1e9"),
        (vec!["survey", rf, sc, "--out", rd, "--memory", "lots"], "--memory 'lots'"),
        (vec!["survey", rf, sc, "--out", rd, "--tolerance=-1"], "--tolerance must be a number from 0 to 1000, not -1"),
        (vec!["hough", sc, "--max-points", "1000000000"], "--max-points must be a number from 2 to 1e8, not 1e9"),
        (vec!["hough", sc, "--pixel", "0"], "--pixel must be a number from 1e-4 to 100, not 0"),
        (vec!["synth", "--out", o, "--points", "0"], "--points must be a number from 1 to 1e9, not 0"),
        (vec!["synth", "--out", o, "--sites", "5000"], "--sites must be a number from 1 to 1000, not 5000"),
        (vec!["convert", sc, o, "--las-scale", "0"], "--las-scale must be a number from 1e-9 to 1000, not 0"),
        // The chunks in flight are planned within --memory.
        (
            vec!["--threads", "64", "--chunk-points", "16777216", "clean", sc, "--out", o, "--memory", "64M"],
            "--threads 64 on chunks of 16777216 points (--chunk-points) hold up to 70.1 GiB in flight, over a quarter of --memory 64 MiB",
        ),
    ];
    for (args, what) in &cases {
        let r = zedi(args);
        usage_refused(&r, args, what);
    }
    // And every option of every command, whatever its type (clap's own parse errors, which
    // were three lines, included).
    let commands: Vec<(&str, Vec<&str>)> = vec![
        ("info", vec![sc]),
        ("convert", vec![sc, o]),
        ("synth", vec!["--out", o]),
        ("clean", vec![sc, "--out", o]),
        ("volume", vec![sc]),
        ("run", vec![sc, "--reference", rf, "--out", rd]),
        ("survey", vec![rf, sc, "--out", rd]),
        ("survey-merge", vec![rd, "--out", rd]),
        ("demo", vec!["--out", rd]),
        ("hough", vec![sc]),
    ];
    assert!(every_option_value_is_checked(&commands) > 200);
    assert!(!out.exists() && !dir.exists(), "nothing written");

    // A tile side the ROI's tile tables cannot hold: refused by the memory plan (the old build
    // tried to allocate 34 GB and aborted).
    let r = zedi(&[
        "clean", sc, "--out", o, "--tile", "1e-9", "--memory", "256M",
    ]);
    refused(&r, "s.ply", "--tile 1e-9 cuts the ROI");
    assert!(
        stderr(&r).contains("give a larger --tile"),
        "{}",
        stderr(&r)
    );
    // The default chunk size (54 MiB in flight at 2 threads) shrinks to fit a small budget
    // instead of being refused.
    let r = zedi(&[
        "--threads",
        "2",
        "clean",
        sc,
        "--out",
        o,
        "--memory",
        "64M",
        "--quiet",
    ]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
}

/// A 1-bit PNG of `side` × `side` pixels, white, with a black rectangle over the columns
/// `x0..x1` and the rows `y0..y1`: a few hundred kilobytes for a billion pixels.
fn drawing(path: &Path, side: u32, (x0, x1): (usize, usize), (y0, y1): (usize, usize)) {
    use std::io::Write;
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut enc = png::Encoder::new(file, side, side);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::One);
    enc.set_compression(png::Compression::Fast);
    let mut w = enc.write_header().unwrap();
    let mut rows = w.stream_writer().unwrap();
    let bytes = (side as usize).div_ceil(8);
    let white = vec![0xffu8; bytes];
    let mut black = white.clone();
    for x in x0..x1 {
        black[x / 8] &= !(0x80 >> (x % 8));
    }
    for y in 0..side as usize {
        rows.write_all(if (y0..y1).contains(&y) {
            &black
        } else {
            &white
        })
        .unwrap();
    }
    rows.finish().unwrap();
}

/// Item 7: memory follows --memory whatever the inputs say: a 30 000 × 30 000 elevation drawing
/// is read a row at a time (the old build held 1.76 GB under --memory 64M), a line of a text
/// cloud longer than any record and a profile of more tiers than a run can look through are
/// refused with one line naming the file.
#[test]
fn inputs_cannot_make_zedi_allocate_past_its_budget() {
    let d = tempfile::tempdir().unwrap();
    let scene = small_scene(d.path(), "s.ply", "20000");
    drawing(
        &d.path().join("big.png"),
        30_000,
        (5_000, 25_000),
        (1_000, 29_000),
    );
    let profile = d.path().join("big.toml");
    std::fs::write(
        &profile,
        "name = \"a drawing of a billion pixels\"\n[image]\npath = \"big.png\"\nheight_m = 24.0\nsections = [{ to_m = 24.0, shape = \"square\" }]\n",
    )
    .unwrap();
    let out = d.path().join("r");
    let r = zedi(&[
        "run",
        s(&scene),
        "--reference",
        s(&profile),
        "--out",
        s(&out),
        "--memory",
        "64M",
        "--quiet",
    ]);
    assert!(matches!(r.status.code(), Some(0 | 5)), "{}", stderr(&r));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    // 20 000 of 28 000 rows' pixels wide, 24 m tall: a square prism of 17.14 m.
    let side = 20_000.0 * 24.0 / 28_000.0;
    let want = side * side * 24.0;
    let got = report["reference_volume_m3"].as_f64().unwrap();
    assert!((got - want).abs() < 1e-6 * want, "{got} instead of {want}");
    let peak = report["peak_rss_bytes"].as_u64().unwrap();
    assert!(peak < 512 << 20, "peak {} MiB", peak >> 20);

    // A text line of 2 MB (one point of 500 000 columns, to the old build).
    let mut line = b"1 2 3".to_vec();
    while line.len() < 2 << 20 {
        line.extend_from_slice(b" 4.5");
    }
    line.extend_from_slice(b"\n7 8 9\n");
    let long = d.path().join("long.xyz");
    std::fs::write(&long, &line).unwrap();
    let r = zedi(&["info", s(&long)]);
    let what = format!(
        "line 1 is {} bytes long; a point record is at most 64 KiB",
        line.len() - 7
    );
    refused(&r, "long.xyz", &what);

    // 20 001 tiers of 1 mm.
    let mut tiers = String::from("name = \"stairs\"\n");
    for k in 0..20_001 {
        let z = k as f64 * 0.001;
        tiers += &format!(
            "[[tier]]\nshape = \"square\"\nfrom_m = {z:?}\nto_m = {:?}\nwidth_bottom_m = 10.0\nwidth_top_m = 10.0\n",
            z + 0.001
        );
    }
    let stairs = d.path().join("stairs.toml");
    std::fs::write(&stairs, tiers).unwrap();
    let r = zedi(&[
        "run",
        s(&scene),
        "--reference",
        s(&stairs),
        "--out",
        s(&d.path().join("t")),
    ]);
    refused(&r, "stairs.toml", "20001 tiers; at most 10000");
}

/// Item 15: a reference that cannot be this monument's (a width of 1e300, the old build's "NaN %"
/// or a panic; one of 100 km, whose comparison on 5 cm cells would take gigabytes) is refused with one line
/// naming the file; the other wrong answers of the item (a monument cut by the cloud's edge,
/// --center 1 km off, a cloud in feet) are the verdict's `cut_by_edge`,
/// `placement_off_structure` and `profile_misfit`, exit 5 (tests/trust.rs).
#[test]
fn references_of_absurd_size_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let scene = small_scene(d.path(), "s.ply", "20000");
    let text = std::fs::read_to_string(d.path().join("s.profile.toml")).unwrap();
    let first = "width_bottom_m = 20.0";
    assert!(text.contains(first), "{text}");
    let out = d.path().join("r");
    for (width, what) in [
        ("1e300", "tier 1: 1e300 is beyond 1e6"),
        ("-1e300", "tier 1: -1e300 is beyond 1e6"),
    ] {
        let p = d.path().join("wide.toml");
        std::fs::write(
            &p,
            text.replacen(first, &format!("width_bottom_m = {width}"), 1),
        )
        .unwrap();
        let r = zedi(&["run", s(&scene), "--reference", s(&p), "--out", s(&out)]);
        refused(&r, "wide.toml", what);
    }
    let p = d.path().join("wide.toml");
    std::fs::write(&p, text.replace("20.0", "100000.0")).unwrap();
    let r = zedi(&[
        "run",
        s(&scene),
        "--reference",
        s(&p),
        "--out",
        s(&out),
        "--memory",
        "64M",
        "--cell",
        "0.05",
        "--slice",
        "0.05",
    ]);
    refused(
        &r,
        "s.ply",
        "are the reference's sizes metres and the cloud's --units right?",
    );
    assert!(!out.exists(), "no report");
}

/// A copy of the binary PLY `from` with its records in another order (a fixed permutation).
fn shuffled_ply(from: &Path, to: &Path) {
    let b = std::fs::read(from).unwrap();
    let end = b.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    let header = std::str::from_utf8(&b[..end]).unwrap();
    let n: usize = header
        .lines()
        .find_map(|l| l.strip_prefix("element vertex "))
        .unwrap()
        .parse()
        .unwrap();
    let len = (b.len() - end) / n;
    assert_eq!(end + n * len, b.len(), "one element of fixed-size records");
    let mut order: Vec<usize> = (0..n).collect();
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    for i in (1..n).rev() {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        order.swap(i, (state % (i as u64 + 1)) as usize);
    }
    let mut out = b[..end].to_vec();
    for i in order {
        out.extend_from_slice(&b[end + i * len..end + (i + 1) * len]);
    }
    std::fs::write(to, out).unwrap();
}

/// Item 14: the figure depends on the points' order only within its interval. The origin, the
/// ground fit's samples, the spacing probe and the outlier statistics see the points in file
/// order (docs/reliability.md says why and by how much); a shuffled copy of a scene gives a
/// figure within half a point of the original, each inside the other's interval.
#[test]
fn point_order_moves_the_figure_within_its_interval() {
    let d = tempfile::tempdir().unwrap();
    let scene = d.path().join("s.ply");
    let r = zedi(&[
        "synth",
        "--quiet",
        "--points",
        "300000",
        "--damage",
        "spire:40%",
        "--out",
        s(&scene),
    ]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let shuffled = d.path().join("shuffled.ply");
    shuffled_ply(&scene, &shuffled);
    let reference = d.path().join("s.profile.toml");
    let figure = |input: &Path, dir: &str| {
        let out = d.path().join(dir);
        let r = zedi(&[
            "run",
            s(input),
            "--reference",
            s(&reference),
            "--out",
            s(&out),
            "--quiet",
        ]);
        assert!(matches!(r.status.code(), Some(0 | 5)), "{}", stderr(&r));
        let v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
        let i = &v["damage_percent_interval"];
        (
            v["damage_percent"].as_f64().unwrap(),
            [i[0].as_f64().unwrap(), i[1].as_f64().unwrap()],
            v["points"]["input"].as_u64().unwrap(),
        )
    };
    let (a, ia, na) = figure(&scene, "a");
    let (b, ib, nb) = figure(&shuffled, "b");
    assert_eq!(na, nb);
    assert!((a - b).abs() <= ORDER_BOUND_PP, "{a} and {b}");
    assert!(ia[0] <= b && b <= ia[1], "{b} outside {ia:?}");
    assert!(ib[0] <= a && a <= ib[1], "{a} outside {ib:?}");
}

/// The largest change of the figure under a reordering of the points, percentage points
/// (docs/reliability.md: up to 0.23 measured, against intervals of about ± 0.9).
const ORDER_BOUND_PP: f64 = 0.5;

/// What the fuzzers found (tests/data/fuzz, docs/reliability.md "Fuzzing"), each a one-line
/// error naming the file (exit 1): a LAZ whose LASzip VLR declares chunks of 16.8 M points (the
/// decompressor held 437 MB and took 3 s for its 300 points; 4 054 449 232 asked for 98 GiB), a
/// LAZ whose corrupt arithmetic code trips the laz crate's assertion (caught by the stream's
/// guard), a LAZ whose chunk table declares more bytes than `usize` holds (the decompressor
/// panicked allocating them; a smaller excess would have aborted the process), a COPC file
/// whose chunk's layer sizes exceed the chunk, a COPC file whose LASzip VLR gives an item a size
/// its type does not have (the decompressor read its layer sizes from inside a point and held
/// 2.1 GB), a LAZ file on which the laz crate recursed until its stack overflowed, a LAS file whose point count overflows its extent,
/// and an E57 file whose data offset overflowed the reader's bound on what it allocates.
#[test]
fn fuzz_findings_are_one_line_errors() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz");
    for (name, what) in [
        (
            "laz-chunk-of-16m-points.laz",
            "LASzip chunks of 16827216 points (417.2 MiB a chunk); at most 4194304",
        ),
        // The decompressor's overflow assert fires in debug builds (a caught panic); a release
        // build runs past it and out of bytes.
        (
            "laz-arithmetic-assert.laz",
            if cfg!(debug_assertions) {
                "decoding failed"
            } else {
                "the decompressor ran out of bytes"
            },
        ),
        (
            "laz-chunk-table-overflow.laz",
            "the LAZ chunk table's 1 chunks hold 18446744073709545059 bytes, more than the file's 3682",
        ),
        // A COPC file whose first chunk's layer sizes are overwritten: the decompressor sized a
        // layer's buffer from them (4.2 GB, 32 s for a 31 KB file).
        (
            "laz-layer-of-30-gb.copc.laz",
            "LAZ chunk 1: its layers declare 30064827685 bytes, more than the 19903 the chunk holds",
        ),
        // A COPC file whose LASzip VLR calls its 30-byte first item an RGB (6 bytes): the
        // decompressor read the layer sizes from inside the first point and sized a 2 GB
        // buffer (10 s, 2.1 GB resident, for a 31 KB file).
        (
            "laz-rgb-item-of-30-bytes.copc.laz",
            "LASzip item 1 (type 11) declares 30 bytes; that type has 6",
        ),
        // A LAZ file whose LASzip items are a GPS time and extra bytes (sizes right, its
        // Point10 item gone): the laz crate's GPS-time decoder recursed once per symbol of the
        // corrupt code until its thread's stack overflowed, an abort (signal 6) that left any
        // partial output behind.
        (
            "laz-gps-time-recursion.laz",
            "reading it overran a decoder's stack or faulted",
        ),
        // A LAZ file whose chunk-table offset lies before its point data: the decompressor then
        // takes the offset from the file's last 8 bytes, where this one's table declares
        // 2.5·10⁹ chunks, and asked for 40 GB (an abort), while the check read the table's
        // count at the stated offset (`laz` fuzz target, session 14, case 6 139 029).
        (
            "laz-chunk-table-offset-at-the-end.laz",
            "LAZ chunk table declares",
        ),
        // The same recursion in the LAS 1.4 (point format 6–8) GPS-time decoder, from a
        // 1.7 KB COPC file (`laz` fuzz target, session 14, case 3 352 986).
        (
            "laz-point6-gps-time-recursion.copc.laz",
            "reading it overran a decoder's stack or faulted",
        ),
        // A COPC file whose chunk table, read as variable chunks, gives a chunk 2^64 − 12 919
        // points (a negative count): making the reader sized a buffer of that many bytes (a
        // capacity-overflow panic), before the table was checked.
        (
            "laz-chunk-of-2-64-points.copc.laz",
            "the LAZ chunk table's 7 chunks hold 18446744073709551615 bytes, more than the file's 31269",
        ),
        // A LAS 1.4 header declaring 9·10^18 points: the `las` crate multiplied the count by the
        // record length unchecked (a panic with overflow checks, a wrapped extent without).
        (
            "las-point-count-overflow.las",
            "bad LAS header: 8970044557815185929 points of 40 bytes each cannot fit in any file",
        ),
        // An E57 file whose scan's data offset is near 2⁶⁴: working out what its packets would
        // make the crate allocate overflowed (a panic with overflow checks, a wrapped offset
        // without).
        (
            "e57-data-offset-overflow.e57",
            "Section ID of the compressed vector section header is not 1",
        ),
    ] {
        let r = zedi(&["info", s(&data.join(name))]);
        refused(&r, name, what);
    }
    // The fuzz seed's COPC file with its root node's hierarchy entry moved two bytes into its
    // chunk: the chunk table is intact, so only the bounded read meets the node, whose layer
    // sizes now read 4 251 385 856 bytes.
    let name = "copc-node-shifted.copc.laz";
    let out = tempfile::tempdir().unwrap();
    let kept = out.path().join("c.ply");
    let roi = "690900,691100,2342400,2342700,0,100";
    let r = zedi(&[
        "clean",
        s(&data.join(name)),
        "--roi",
        roi,
        "--out",
        s(&kept),
    ]);
    refused(
        &r,
        name,
        "COPC node 0-0-0-0 (at offset 699): its layers declare 4251385856 bytes, more than the 19901",
    );
    assert!(!kept.exists());
}

/// Issue 14: every option that takes a value, of each command of `commands` (its name and the
/// arguments it requires), refuses a value that is not one (NaN, a word, 1e300) with one line
/// naming the option, exit 2. The options are read from the command's --help, so that a new
/// option is checked too. Returns the cases checked.
fn every_option_value_is_checked(commands: &[(&str, Vec<&str>)]) -> usize {
    // Paths take any text.
    let paths = ["<FILE>", "<DIR>", "<P.toml>"];
    let mut checked = 0;
    for (command, required) in commands {
        let help = zedi(&[command, "--help"]);
        let help = String::from_utf8_lossy(&help.stdout).into_owned();
        let options: Vec<&str> = help
            .lines()
            .filter_map(|l| {
                let l = l
                    .trim_start()
                    .trim_start_matches("-v, ")
                    .trim_start_matches("-q, ");
                let (name, value) = l.strip_prefix("--")?.split_once(' ')?;
                let value = value.split_whitespace().next()?;
                (value.starts_with('<') && !paths.contains(&value)).then_some(name)
            })
            .collect();
        assert!(options.len() >= 3, "{command}: {options:?}");
        for option in options {
            let flag = format!("--{option}");
            for bad in ["nan", "word", "1e300"] {
                let mut args = vec![*command];
                args.extend_from_slice(required);
                let given = format!("{flag}={bad}");
                args.push(&given);
                let r = zedi(&args);
                usage_refused(&r, &args, &flag);
                checked += 1;
            }
        }
    }
    checked
}
