//! Issue 15, units: a cloud in feet is measured as the same cloud in metres (`--units`, or the
//! file's CRS), the options are read in the cloud's units, report.json says which units were
//! used and where they came from, and a file that states none is taken as metres, as before.

use std::path::Path;

use serde_json::Value;

use crate::util::*;

/// Metres in an international foot.
const FOOT: f64 = 0.3048;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// A damaged synthetic pagoda written as XYZ text twice, in metres (`m.xyz`) and in feet
/// (`ft.xyz`), from the same points; its profile is `s.profile.toml`.
fn scene(dir: &Path) {
    synth_scene(
        dir,
        "s.ply",
        &["--seed", "2", "--points", "300000", "--damage", "spire:30%"],
    );
    write_in_units(&dir.join("s.ply"), &dir.join("m.xyz"), 1.0);
    write_in_units(&dir.join("s.ply"), &dir.join("ft.xyz"), FOOT);
}

/// `zedi run` on DIR/NAME with EXTRA: report.json and stderr.
fn run(dir: &Path, name: &str, out: &str, extra: &[&str]) -> (Value, String) {
    let out = dir.join(out);
    let mut args = vec!["--view-points", "0", "--force"];
    args.extend_from_slice(extra);
    let r = zedi_run(&dir.join(name), &dir.join("s.profile.toml"), &out, &args);
    assert_eq!(r.status.code(), Some(0), "{name} {extra:?}: {}", stderr(&r));
    let json = serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    (json, stderr(&r))
}

#[test]
fn a_cloud_in_feet_is_measured_as_the_same_cloud_in_metres() {
    let d = tempfile::tempdir().unwrap();
    scene(d.path());
    let (m, m_err) = run(d.path(), "m.xyz", "m", &[]);
    let (ft, ft_err) = run(d.path(), "ft.xyz", "ft", &["--units", "ft", "--keep-cloud"]);

    // The units, and where they came from.
    assert_eq!(m["units"]["from"], "default");
    assert_eq!(m["units"]["metres_per_unit"], 1.0);
    assert_eq!(m["parameters"]["units"], "auto");
    assert_eq!(ft["units"]["from"], "option");
    assert_eq!(ft["units"]["name"], "foot");
    assert_eq!(ft["units"]["metres_per_unit"], FOOT);
    assert_eq!(ft["units"]["vertical_metres_per_unit"], FOOT);
    assert_eq!(ft["parameters"]["units"], "ft");
    // Told once, and only for the cloud in feet.
    assert_eq!(
        ft_err
            .matches("coordinates in foot, 0.3048 m each (--units ft)")
            .count(),
        1,
        "{ft_err}"
    );
    assert!(!m_err.contains("coordinates in"), "{m_err}");

    // The same figures: damage within 0.1 points (measured: 3e-7), volumes in m³ within 1 %
    // (measured: 4e-9), the reference's volume exactly.
    let dm = num(&m["damage_percent"]);
    let df = num(&ft["damage_percent"]);
    eprintln!(
        "units: damage {dm} % in metres, {df} % in feet; volume {} m³, {} m³",
        m["volume_m3"], ft["volume_m3"]
    );
    assert!(
        (dm - df).abs() < 0.1,
        "damage {dm} % in metres, {df} % in feet"
    );
    assert_eq!(m["reference_volume_m3"], ft["reference_volume_m3"]);
    for key in [
        "volume_m3",
        "measured_volume_m3",
        "damaged_volume_m3",
        "height_m",
    ] {
        let (a, b) = (num(&m[key]), num(&ft[key]));
        assert!((a - b).abs() <= 0.01 * a.abs(), "{key}: {a} vs {b}");
    }
    assert_eq!(m["status"], ft["status"]);
    // Lengths and coordinates in metres, as in the metre run.
    for (a, b) in [
        (&m["placement"]["center"][0], &ft["placement"]["center"][0]),
        (&m["placement"]["base_z"], &ft["placement"]["base_z"]),
        (&m["lattice"]["cell_m"], &ft["lattice"]["cell_m"]),
    ] {
        assert!((num(a) - num(b)).abs() < 1e-3, "{a} vs {b}");
    }

    // The monument's cloud is written in the cloud's own units.
    let monument = collect(
        &d.path().join("ft/monument.ply"),
        &zedi::stream::StreamOptions::with_threads(2),
    )
    .unwrap();
    let n = monument.pts.len() as f64;
    let mean_x = monument.pts.iter().map(|p| p[0]).sum::<f64>() / n;
    let centre_ft = num(&ft["placement"]["center"][0]) / FOOT;
    assert!((mean_x - centre_ft).abs() < 10.0, "{mean_x} vs {centre_ft}");

    // `--units m` on a file without a CRS is what no option gives: today's behaviour.
    let (given, given_err) = run(d.path(), "m.xyz", "given", &["--units", "m"]);
    assert_eq!(given["units"]["from"], "option");
    for key in ["damage_percent", "volume_m3", "damage_percent_interval"] {
        assert_eq!(given[key], m[key], "{key}");
    }
    assert!(!given_err.contains("coordinates in"), "{given_err}");
}

/// Each option that is a length or a coordinate is read in the cloud's units: given in feet
/// to the cloud in feet, it selects and keeps what the same value in metres does in metres.
#[test]
fn options_are_read_in_the_clouds_units() {
    let d = tempfile::tempdir().unwrap();
    scene(d.path());
    let clean = |name: &str, extra: &[&str]| {
        let out = d.path().join(format!("{name}.ply"));
        let input = d.path().join(name);
        let mut args = vec![s(&input), "--out", s(&out)];
        args.extend_from_slice(extra);
        zedi_json("clean", &args)
    };
    let auto = clean("m.xyz", &[]);
    let roi = &auto["roi"];
    let bx = [roi["min"][0].clone(), roi["max"][0].clone()]
        .iter()
        .chain(&[roi["min"][1].clone(), roi["max"][1].clone()])
        .map(num)
        .collect::<Vec<f64>>();
    let in_units = |k: f64| {
        let b: Vec<String> = bx.iter().map(|v| format!("{:.6}", v / k)).collect();
        let v = |x: f64| format!("{:.9}", x / k);
        vec![
            "--roi".to_string(),
            b.join(","),
            "--plane-distance".into(),
            v(0.25),
            "--cluster-distance".into(),
            v(0.5),
            "--roi-margin".into(),
            v(3.0),
            "--voxel".into(),
            v(1.5),
        ]
    };
    let m_args = in_units(1.0);
    let mut ft_args = in_units(FOOT);
    ft_args.extend(["--units".into(), "ft".into()]);
    fn refs(v: &[String]) -> Vec<&str> {
        v.iter().map(String::as_str).collect()
    }
    let m = clean("m.xyz", &refs(&m_args));
    let ft = clean("ft.xyz", &refs(&ft_args));
    assert_eq!(ft["units"]["from"], "option");
    let close = |a: &Value, b: &Value, what: &str| {
        assert!((num(a) - num(b)).abs() < 1e-5, "{what}: {a} vs {b}");
    };
    let (pm, pf) = (&m["params"], &ft["params"]);
    close(
        &pm["plane"]["max_distance"],
        &pf["plane"]["max_distance"],
        "plane",
    );
    assert!((num(&pf["plane"]["max_distance"]) - 0.25).abs() < 1e-9);
    close(
        &pm["cluster_distance_m"],
        &pf["cluster_distance_m"],
        "cluster",
    );
    close(&pm["roi_margin_m"], &pf["roi_margin_m"], "roi margin");
    close(&pm["voxel_m"], &pf["voxel_m"], "voxel");
    for a in 0..2 {
        close(&m["roi"]["min"][a], &ft["roi"]["min"][a], "roi min");
        close(&m["roi"]["max"][a], &ft["roi"]["max"][a], "roi max");
    }
    for key in ["points_roi", "ground", "outliers", "points_kept"] {
        assert_eq!(m[key], ft[key], "{key}");
    }
}

/// A file that states no units is measured as today, in its own units taken as metres: the
/// volume of the monument in feet is then in cubic feet.
#[test]
fn a_file_without_units_is_taken_as_metres() {
    let d = tempfile::tempdir().unwrap();
    scene(d.path());
    let monument = d.path().join("mon.ply");
    zedi_json(
        "clean",
        &[s(&d.path().join("m.xyz")), "--out", s(&monument)],
    );
    write_in_units(&monument, &d.path().join("mon_m.xyz"), 1.0);
    write_in_units(&monument, &d.path().join("mon_ft.xyz"), FOOT);
    let vol = |name: &str, extra: &[&str]| {
        let input = d.path().join(name);
        let mut args = vec![s(&input)];
        args.extend_from_slice(extra);
        let r = zedi(&[&["volume", "--json", "--quiet"], &args[..]].concat());
        assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
        serde_json::from_slice::<Value>(&r.stdout).unwrap()
    };
    let m = vol("mon_m.xyz", &[]);
    let raw = vol("mon_ft.xyz", &[]);
    let ft = vol("mon_ft.xyz", &["--units", "ft"]);
    assert_eq!(m["units"]["from"], "default");
    assert_eq!(raw["units"]["from"], "default");
    assert_eq!(raw["units"]["metres_per_unit"], 1.0);
    assert_eq!(ft["units"]["from"], "option");
    let v = num(&m["volume_m3"]);
    let v_ft = num(&ft["volume_m3"]);
    assert!((v - v_ft).abs() < 0.01 * v, "{v} m³ vs {v_ft} m³");
    // Without --units: cubic feet (the lattice follows the spacing, in any units).
    let cubic_feet = num(&raw["volume_m3"]) * FOOT.powi(3);
    assert!((cubic_feet - v).abs() < 0.02 * v, "{cubic_feet} vs {v}");
}

/// A LAS file in feet with a CRS (autzen) picks its units automatically; `--units` overrides
/// them, with a warning that it contradicts the CRS.
#[test]
fn a_las_file_in_feet_takes_its_units_from_its_crs() {
    let Some(dir) = shared_data() else { return };
    let las = dir.join("autzen_trim.las");
    let info_of = |p: &Path| {
        let r = zedi(&["info", "--json", "--quiet", s(p)]);
        assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
        serde_json::from_slice::<Value>(&r.stdout).unwrap()
    };
    let info = info_of(&las);
    assert_eq!(info["units"]["from"], "crs");
    assert_eq!(info["units"]["name"], "foot");
    assert_eq!(info["units"]["metres_per_unit"], FOOT);
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("c.las");
    let r = zedi(&["clean", "--json", s(&las), "--out", s(&out)]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let w = stderr(&r);
    assert_eq!(
        w.matches("coordinates in foot, 0.3048 m each (from the CRS ")
            .count(),
        1,
        "{w}"
    );
    let v: Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(v["units"]["from"], "crs");
    assert_eq!(v["units"]["option"], "auto");
    // The cleaned points are written in feet, as the input.
    let (inb, outb) = (&info["bounds"], &info_of(&out)["bounds"]);
    for a in 0..3 {
        assert!(num(&outb["min"][a]) >= num(&inb["min"][a]) - 1e-6, "{a}");
        assert!(num(&outb["max"][a]) <= num(&inb["max"][a]) + 1e-6, "{a}");
    }
    let r = zedi(&[
        "clean",
        "--json",
        "--force",
        "--units",
        "m",
        s(&las),
        "--out",
        s(&out),
    ]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let w = stderr(&r);
    assert!(
        w.contains("--units m says metre, but the file's CRS"),
        "{w}"
    );
    assert!(!w.contains("coordinates in"), "{w}");
    let v: Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(v["units"]["from"], "option");
}

#[test]
fn a_bad_units_option_is_a_one_line_usage_error() {
    for bad in ["yards", "0", "1e6", "nan"] {
        let r = zedi(&["volume", "--units", bad, "nowhere.ply"]);
        assert_eq!(r.status.code(), Some(2), "{bad}");
        let e = stderr(&r);
        assert_eq!(e.trim_end().lines().count(), 1, "{e}");
        assert!(e.contains("--units"), "{e}");
    }
}

/// A survey of a mosaic in feet, its catalog's site in feet and `units = "ft"` on the site,
/// gives the metre survey's figures (and says once what it did).
#[test]
fn a_survey_in_feet_gives_the_metre_figures() {
    let d = tempfile::tempdir().unwrap();
    synth_scene(
        d.path(),
        "mo.ply",
        &["--sites", "1", "--points", "200000", "--seed", "2"],
    );
    let mosaic = d.path().join("mo.ply");
    write_in_units(&mosaic, &d.path().join("m.xyz"), 1.0);
    write_in_units(&mosaic, &d.path().join("ft.xyz"), FOOT);
    let text = std::fs::read_to_string(d.path().join("mo.sites.toml")).unwrap();
    let feet = text
        .replace(
            "center = [690500.000, 2340500.000]",
            &format!("center = [{}, {}]", 690500.0 / FOOT, 2340500.0 / FOOT),
        )
        .replace("radius_m = 40.000", &format!("radius_m = {}", 40.0 / FOOT));
    assert_ne!(
        feet, text,
        "the catalog's site is where the test expects it"
    );
    std::fs::write(d.path().join("ft.sites.toml"), feet + "units = \"ft\"\n").unwrap();
    let survey = |catalog: &str, cloud: &str, out: &str| {
        let out = d.path().join(out);
        let r = zedi(&[
            "survey",
            s(&d.path().join(catalog)),
            s(&d.path().join(cloud)),
            "--out",
            s(&out),
            "--view-points",
            "0",
        ]);
        assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
        let report: Value =
            serde_json::from_slice(&std::fs::read(out.join("site-01/report.json")).unwrap())
                .unwrap();
        (report, stderr(&r))
    };
    let (m, _) = survey("mo.sites.toml", "m.xyz", "m");
    let (ft, err) = survey("ft.sites.toml", "ft.xyz", "ft");
    assert_eq!(err.matches("coordinates in foot").count(), 1, "{err}");
    assert_eq!(m["units"]["from"], "default");
    assert_eq!(ft["units"]["from"], "option");
    assert_eq!(ft["parameters"]["units"], "ft");
    let (dm, df) = (num(&m["damage_percent"]), num(&ft["damage_percent"]));
    assert!((dm - df).abs() < 0.1, "{dm} vs {df}");
    let (vm, vf) = (num(&m["volume_m3"]), num(&ft["volume_m3"]));
    assert!((vm - vf).abs() < 0.01 * vm, "{vm} vs {vf}");
}
