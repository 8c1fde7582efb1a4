//! `zedi info --json` agrees with the real files in ../shared/data (counts and bounds from their
//! manifest). Skipped with a note when the folder is absent.

use crate::util::*;

#[test]
fn info_agrees_with_the_manifest() {
    let Some(dir) = shared_data() else { return };
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap();
    let mut checked = 0;
    for entry in manifest.as_array().unwrap() {
        let name = entry["file"].as_str().unwrap();
        let path = dir.join(name);
        let out = zedi(&["info", "--json", "--quiet", path.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(0), "{name}: {}", stderr(&out));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let want = entry["points"]
            .as_u64()
            .or_else(|| entry["vertices"].as_u64());
        if let Some(n) = want {
            assert_eq!(v["points"].as_u64(), Some(n), "{name}");
        }
        let expected_format = match entry["kind"].as_str() {
            Some("las") if entry["compressed"].as_bool() == Some(true) => Some("laz"),
            Some("las") => Some("las"),
            _ => None,
        };
        if let Some(f) = expected_format {
            assert_eq!(v["format"], f, "{name}");
        }
        for (key, side) in [("bounds_min", "min"), ("bounds_max", "max")] {
            if let Some(b) = entry[key].as_array() {
                for a in 0..3 {
                    let want = b[a].as_f64().unwrap();
                    let got = v["bounds"][side][a].as_f64().unwrap();
                    // The manifest rounds some bounds to five significant digits.
                    assert!(
                        (got - want).abs() <= 2e-4 * want.abs() + 1e-7,
                        "{name} {side}[{a}]: {got} vs {want}"
                    );
                }
            }
        }
        checked += 1;
    }
    assert!(checked >= 15, "manifest lists the shared files");
}

/// The LAZ file decodes to exactly the points of its LAS twin.
#[test]
fn laz_equals_las() {
    let Some(dir) = shared_data() else { return };
    let opts = zedi::stream::StreamOptions::with_threads(2);
    let las = collect(&dir.join("autzen_trim.las"), &opts).unwrap();
    let laz = collect(&dir.join("autzen_trim.laz"), &opts).unwrap();
    let las7 = collect(&dir.join("autzen_trim_7.las"), &opts).unwrap();
    assert_eq!(las.pts.len(), 110_000);
    assert_eq!(las, laz);
    assert_eq!(las, las7);
}
