//! The pages people read: report.html and the survey's index.html, summary.csv and
//! summary.geojson, checked through the binary on a small synthetic survey whose names and file
//! names carry HTML and CSV's special characters.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use serde_json::Value;

use crate::util::*;

/// A site name and a file-name part that would break a page or a CSV row unescaped.
const NASTY_NAME: &str = "<script>alert(\"x\")</script> & 'q', Bagan";
const NASTY_FILE: &str = "m<script>'\"x";

struct Fixture {
    dir: PathBuf,
    /// The survey's folder (twelve sites, the first named NASTY_NAME).
    survey: PathBuf,
    /// A `zedi run` report of a single monument in a file named with NASTY_FILE.
    run: PathBuf,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("report-fixture");
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        // Twelve sites in UTM 46N (synth's LAS states EPSG:32646).
        let mosaic = dir.join(format!("{NASTY_FILE}.las"));
        let r = zedi(&[
            "synth",
            "--quiet",
            "--sites",
            "12",
            "--points",
            "300000",
            "--seed",
            "3",
            "--out",
            mosaic.to_str().unwrap(),
        ]);
        assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
        let catalog = dir.join(format!("{NASTY_FILE}.sites.toml"));
        let text = std::fs::read_to_string(&catalog).unwrap();
        let toml_name = NASTY_NAME.replace('\\', "\\\\").replace('"', "\\\"");
        let text = text.replacen("Synthetic pagoda 1", &toml_name, 1);
        std::fs::write(&catalog, text).unwrap();
        let survey = dir.join("survey");
        let r = zedi(&[
            "survey",
            "--quiet",
            catalog.to_str().unwrap(),
            mosaic.to_str().unwrap(),
            "--out",
            survey.to_str().unwrap(),
        ]);
        assert!(matches!(r.status.code(), Some(0 | 5)), "{}", stderr(&r));
        let scene = dir.join(format!("{NASTY_FILE}-one.ply"));
        let r = zedi(&[
            "synth",
            "--quiet",
            "--points",
            "600000",
            "--seed",
            "7",
            "--damage",
            "spire:35%,corner:1:2:3",
            "--out",
            scene.to_str().unwrap(),
        ]);
        assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
        let run = dir.join("run");
        let r = run_one(&dir, &run, &[]);
        assert!(matches!(r.status.code(), Some(0 | 5)), "{}", stderr(&r));
        Fixture { dir, survey, run }
    })
}

/// `zedi run` on the fixture's single monument (in `dir`) into `out`.
fn run_one(dir: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let scene = dir.join(format!("{NASTY_FILE}-one.ply"));
    let reference = dir.join(format!("{NASTY_FILE}-one.profile.toml"));
    zedi_run(&scene, &reference, out, extra)
}

/// Nothing the page could fetch: the only URL in it is the XHTML namespace three.js names when
/// it makes a canvas (`createElementNS`), which is not a request.
pub fn assert_no_network(html: &str) {
    let urls = html.matches("http://").count() + html.matches("https://").count();
    let namespace = html.matches("http://www.w3.org/1999/xhtml").count();
    assert_eq!(urls, namespace, "a URL in the page");
    assert!(namespace <= 1);
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn json(p: &Path) -> Value {
    serde_json::from_str(&read(p)).unwrap()
}

/// The escaped form of `s` in HTML text and attributes.
fn escaped(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('\'', "&#39;")
        .replace('"', "&quot;")
}

#[test]
fn report_names_and_paths_are_escaped_in_html_and_csv() {
    let f = fixture();
    // A site name in the survey's pages and its own report.
    let index = read(&f.survey.join("index.html"));
    let site = read(&f.survey.join("site-01/report.html"));
    for (what, page) in [("index.html", &index), ("site-01/report.html", &site)] {
        assert!(
            page.contains(&escaped(NASTY_NAME)),
            "{what} lacks the escaped name"
        );
        assert!(!page.contains("<script>alert"), "{what} holds the raw name");
        assert!(!page.contains(NASTY_FILE), "{what} holds the raw file name");
        assert!(
            page.contains(&escaped(NASTY_FILE)),
            "{what}: the mosaic's name"
        );
    }
    // A file name in a run's report.
    let run = read(&f.run.join("report.html"));
    assert!(!run.contains(NASTY_FILE) && !run.contains("<script>alert"));
    assert!(run.contains(&escaped(&format!("{NASTY_FILE}-one.ply"))));
    // summary.csv: the name quoted, its quotes doubled, one row per site.
    let csv = read(&f.survey.join("summary.csv"));
    let quoted = format!("\"{}\"", NASTY_NAME.replace('"', "\"\""));
    assert!(csv.contains(&format!("site-01,{quoted},")), "{csv}");
    assert_eq!(csv.lines().count(), 13, "{csv}");
    let _ = &f.dir;
}

#[test]
fn report_states_the_verdict_first_in_words() {
    let f = fixture();
    let html = read(&f.run.join("report.html"));
    let r = json(&f.run.join("report.json"));
    let d = r["damage_percent"].as_f64().unwrap();
    let [lo, hi] = [0, 1].map(|i| r["damage_percent_interval"][i].as_f64().unwrap());
    let verdict = html.find("class='verdict").expect("a verdict block");
    let headline = format!("{d:.1} % of the monument is missing");
    let at = html.find(&headline).expect("the figure in words");
    assert!(
        at > verdict && at < html.find("<h2>").unwrap(),
        "the figure comes first"
    );
    assert!(html.contains(&format!("between {lo:.1} % and {hi:.1} %")));
    match r["status"].as_str().unwrap() {
        "ok" => assert!(html.contains("the figure can be used")),
        _ => {
            assert!(html.contains("Unreliable"));
            for reason in r["reasons"].as_array().unwrap() {
                assert!(html.contains(&escaped(reason["message"].as_str().unwrap())));
            }
        }
    }
    // The sections in the order a reader needs them; timings last.
    let order = [
        "The monument against its reference",
        "The published method",
        "Placement and uncertainty",
        "Timings",
    ];
    let pos: Vec<usize> = order.iter().map(|h| html.find(h).expect(h)).collect();
    assert!(pos.windows(2).all(|w| w[0] < w[1]), "{pos:?}");
    assert!(html.contains("pixel fill") && html.contains("what it measures"));
}

#[test]
fn report_drawings_have_axes_scales_and_legends() {
    let f = fixture();
    let html = read(&f.run.join("report.html"));
    for what in [
        // The elevation drawing, the top view and the area plot: axis titles.
        "height above the base, m",
        "along the faces from the centre, m",
        "east of the centre, m",
        "north of the centre, m",
        "cross-section area, m²",
        // Colour bars, the north arrow, the direction of view, the legend.
        "share missing in depth",
        "missing height",
        "font-weight='600' text-anchor='middle'>N</text>",
        "looking toward",
        "measured outline",
        "outside the reference",
    ] {
        assert!(html.contains(what), "report.html lacks {what:?}");
    }
    // Tick labels along the height: 0, 5, 10, 15, 20 (the demo pagoda is 24 m).
    for t in ["0", "5", "10", "15", "20"] {
        assert!(
            html.contains(&format!("text-anchor='end'>{t}</text>")),
            "no height tick {t}"
        );
    }
    // A scale bar of round metres.
    assert!(
        html.contains(" m</text>") && html.contains("10 m</text>") || html.contains("5 m</text>")
    );
}

/// The catalog's sites: id → centre.
fn catalog_centres(f: &Fixture) -> Vec<(String, [f64; 2])> {
    let text = read(&f.dir.join(format!("{NASTY_FILE}.sites.toml")));
    let v: toml::Value = toml::from_str(&text).unwrap();
    v["site"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            let c = s["center"].as_array().unwrap();
            (
                s["id"].as_str().unwrap().to_string(),
                [c[0].as_float().unwrap(), c[1].as_float().unwrap()],
            )
        })
        .collect()
}

#[test]
fn report_survey_geojson_has_each_site_at_its_place_in_its_crs() {
    let f = fixture();
    let g = json(&f.survey.join("summary.geojson"));
    let summary = json(&f.survey.join("summary.json"));
    assert_eq!(g["type"], "FeatureCollection");
    // The CRS the mosaic's LAS states, named as GeoJSON 2008 did (RFC 7946 has no member).
    assert_eq!(summary["srs"]["epsg"], 32646);
    assert_eq!(g["crs"]["type"], "name");
    assert_eq!(
        g["crs"]["properties"]["name"],
        "urn:ogc:def:crs:EPSG::32646"
    );
    let features = g["features"].as_array().unwrap();
    let centres = catalog_centres(f);
    assert_eq!(features.len(), 12);
    assert_eq!(centres.len(), 12);
    for ((id, c), (feat, site)) in centres
        .iter()
        .zip(features.iter().zip(summary["sites"].as_array().unwrap()))
    {
        assert_eq!(feat["type"], "Feature");
        assert_eq!(feat["geometry"]["type"], "Point");
        let p = &feat["properties"];
        assert_eq!(p["id"], id.as_str());
        let xy = &feat["geometry"]["coordinates"];
        assert_eq!([xy[0].as_f64().unwrap(), xy[1].as_f64().unwrap()], *c);
        for key in [
            "status",
            "damage_percent",
            "volume_m3",
            "reference_volume_m3",
            "name",
        ] {
            assert_eq!(p[key], site[key], "{id}: {key}");
        }
        assert_eq!(p["damage_lo"], site["damage_percent_interval"][0]);
        assert_eq!(p["report"], format!("{id}/report.html"));
    }
    assert_eq!(features[0]["properties"]["name"], NASTY_NAME);
    // summary.csv: x and y last, as the catalog has them.
    let csv = read(&f.survey.join("summary.csv"));
    assert!(csv.lines().next().unwrap().ends_with(",error,x,y"));
    for (id, c) in &centres {
        let row = csv
            .lines()
            .find(|l| l.starts_with(&format!("{id},")))
            .unwrap();
        assert!(row.ends_with(&format!(",{:.3},{:.3}", c[0], c[1])), "{row}");
    }
    // index.html: a map with a scale bar, a north arrow and the CRS named.
    let index = read(&f.survey.join("index.html"));
    assert!(index.contains("EPSG:32646") && index.contains("North up"));
    assert!(index.contains(">N</text>") && index.contains(" m</text>"));
    assert_eq!(index.matches("<circle cx=").count(), 12);
    // GDAL's own reading, where it is installed (Debian's gdal-bin).
    if let Ok(o) = std::process::Command::new("ogrinfo")
        .args(["-so", "-al"])
        .arg(f.survey.join("summary.geojson"))
        .output()
    {
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "{out}");
        assert!(out.contains("Feature Count: 12"), "{out}");
        assert!(
            out.contains("Geometry: Point") && out.contains("UTM zone 46N"),
            "{out}"
        );
    }
}

/// The page's 3-D view as headless Chromium draws it: `drawn` when the canvas holds pixels other
/// than its background (the page's own check, read from the DOM). `None` without chromium.
fn chromium_view3d(page: &Path) -> Option<String> {
    let browser = ["chromium", "chromium-browser"].into_iter().find(|b| {
        std::process::Command::new(b)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
    })?;
    let profile = tempfile::tempdir().unwrap();
    let o = std::process::Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            "--virtual-time-budget=8000",
            "--window-size=1280,2000",
            "--dump-dom",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    let dom = String::from_utf8_lossy(&o.stdout).to_string();
    let at = dom.find("data-view3d=\"")? + "data-view3d=\"".len();
    Some(dom[at..].split('"').next().unwrap_or("").to_string())
}

#[test]
fn report_3d_view_is_embedded_bounded_and_draws() {
    let f = fixture();
    let page = f.run.join("report.html");
    let html = read(&page);
    // One file: three.js inside, no network, the data inline.
    assert!(html.contains("id=view3d-three") && html.contains("Three.js Authors"));
    assert!(html.contains("id=view3d-data") && html.contains("id=v3-reset"));
    for layer in ["v3-points", "v3-reference", "v3-missing"] {
        assert!(html.contains(&format!("id={layer} checked")), "{layer}");
    }
    assert_no_network(&html);
    assert!(html.len() < 5 << 20, "{} bytes", html.len());
    let at = html.find("id=view3d-data>").unwrap() + "id=view3d-data>".len();
    let data: Value = serde_json::from_str(html[at..].split("</script>").next().unwrap()).unwrap();
    let r = json(&f.run.join("report.json"));
    let kept = r["points"]["structure"].as_u64().unwrap();
    assert_eq!(data["seen"].as_u64(), Some(kept));
    assert_eq!(
        data["count"].as_u64(),
        Some(kept.min(250_000)),
        "every kept point up to the default"
    );
    // The damaged demo pagoda lost its spire: many missing voxels.
    assert!(data["voxels"].as_str().unwrap().len() > 1000);
    match chromium_view3d(&page) {
        Some(state) => assert_eq!(state, "drawn", "the canvas is blank in headless Chromium"),
        None => eprintln!("chromium not installed: the 3-D view's pixel check is skipped"),
    }

    // --view-points 0 leaves the view out; more than the bound is a usage error.
    let out = f.dir.join("run-no-view");
    let r = run_one(&f.dir, &out, &["--quiet", "--view-points", "0"]);
    assert!(matches!(r.status.code(), Some(0 | 5)), "{}", stderr(&r));
    let small = read(&out.join("report.html"));
    assert!(!small.contains("id=view3d-data") && small.len() < 300_000);
    let r = run_one(&f.dir, &out, &["--force", "--view-points", "2000000"]);
    assert_eq!(r.status.code(), Some(2), "{}", stderr(&r));
    assert!(stderr(&r).contains("--view-points"), "{}", stderr(&r));
}
