//! The survey state that a survey folder holds between runs, read back by the code zedi runs:
//! `state.json` (content keys, results, mosaic boxes) by `State::load`, a shard's
//! `summary.json` by `Summary::load` (survey-merge), the `.lock` by `Lock::acquire`. The first
//! byte picks the file. What loads must hold ids that name a folder inside the survey's (no
//! path, no escape), and must turn into the summary's CSV, HTML and GeoJSON and back into the
//! same JSON without a panic.
use std::path::{Component, Path};

use zedi::survey::state::{lock_owner, Lock, Locked, State};
use zedi::survey::summary::{Summary, SummarySite};
use zedi::survey::Area;

/// `id` is one plain folder name: `dir.join(id)` stays directly inside `dir`.
fn contained(id: &str) {
    assert!(zedi::survey::check_id(id).is_ok(), "{id:?}");
    let mut parts = Path::new(id).components();
    assert!(
        matches!(parts.next(), Some(Component::Normal(_))) && parts.next().is_none(),
        "{id:?}"
    );
}

/// Every output of a summary, as the survey writes them; then its JSON reads back the same.
fn outputs(s: &Summary, dir: &Path) {
    let _ = s.to_csv();
    let _ = s.to_html("fuzz");
    let _ = s.to_geojson();
    let json = serde_json::to_string_pretty(s).expect("a summary serialises");
    let back = Summary::parse(json.as_bytes(), &dir.join("summary.json"))
        .unwrap_or_else(|e| panic!("what was accepted does not read back: {e}"));
    assert_eq!(back.sites, s.sites);
}

fn state(dir: &Path, bytes: &[u8]) {
    zedi_fuzz::put(dir, "state.json", bytes);
    let Ok(st) = State::load(dir) else {
        return;
    };
    for (id, e) in &st.sites {
        contained(id);
        assert_eq!(&e.result.id, id);
        let _ = e.is_current(&e.key, 1 << 30);
    }
    // As the survey does with the results of the sites it skips.
    let sites: Vec<SummarySite> = st
        .sites
        .values()
        .map(|e| SummarySite {
            result: e.result.clone(),
            name: e.result.id.clone(),
            area: Area::Circle {
                center: [0.0, 0.0],
                radius_m: 1.0,
            },
        })
        .collect();
    let s = Summary {
        sites,
        seconds: 0.0,
        mosaics: st.mosaic_bounds.values().copied().collect(),
        zedi_version: String::new(),
        srs: None,
    };
    outputs(&s, dir);
    // What was accepted is written as the survey writes it, and reads back.
    st.save(dir).expect("the state saves");
    let again = State::load(dir).unwrap_or_else(|e| panic!("a saved state does not load: {e}"));
    assert_eq!(again.sites.len(), st.sites.len());
}

fn summary(dir: &Path, bytes: &[u8]) {
    zedi_fuzz::put(dir, "summary.json", bytes);
    let Ok(s) = Summary::load(dir) else {
        return;
    };
    for site in &s.sites {
        contained(&site.result.id);
        if let Some(r) = &site.result.report {
            assert_eq!(*r, format!("{}/report.json", site.result.id));
        }
    }
    outputs(&s, dir);
}

fn lock(dir: &Path, bytes: &[u8]) {
    let path = zedi_fuzz::put(dir, ".lock", bytes);
    let _ = std::str::from_utf8(bytes).map(lock_owner);
    match Lock::acquire(dir) {
        Ok(Locked::Acquired { lock, .. }) => {
            drop(lock);
            assert!(!path.exists(), "the lock stays after its drop");
        }
        Ok(Locked::Busy { .. }) | Err(_) => {}
    }
    let _ = std::fs::remove_file(&path);
}

fn main() {
    let dir = zedi_fuzz::scratch();
    afl::fuzz_nohook!(|data: &[u8]| {
        let Some((&pick, bytes)) = data.split_first() else {
            return;
        };
        match pick % 3 {
            0 => state(&dir, bytes),
            1 => summary(&dir, bytes),
            _ => lock(&dir, bytes),
        }
    });
}
