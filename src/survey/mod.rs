//! Surveys: a catalog of sites measured over whole mosaics in one pass, run after run.
//!
//! - [`catalog`]: `sites.toml`, the sites and their areas, references and parameters;
//! - [`route`]: the one pass over the mosaics that writes each site's points to its own file;
//! - [`state`]: the content keys that let a re-run skip up-to-date sites, and the folder lock;
//! - [`summary`]: `summary.json`, `summary.csv` and `index.html` over all sites.
//!
//! Each site is then measured by [`crate::pipeline::run`] on its own file, exactly as `zedi run`
//! measures a cloud; the command (`zedi survey`) ties the steps together.

pub mod catalog;
pub mod route;
pub mod state;
pub mod summary;

pub use catalog::{check_id, Area, Catalog, Site, SiteParams};
pub use state::{Fnv, SiteResult};

/// The shard (0-based, of `n`) that site `id` belongs to: FNV-1a of the id modulo `n`. A hash,
/// not the position in the catalog, so that adding or reordering sites moves no other site to
/// another shard (its outputs and state stay where they are).
pub fn shard_of(id: &str, n: usize) -> usize {
    (Fnv::of(id) % n.max(1) as u64) as usize
}

/// The content key of one site's result, hex: see [`state`] for what it covers.
pub fn content_key(
    mosaics: &[String],
    site: &Site,
    reference: &[u8],
    profile: &str,
    params: &str,
) -> String {
    let mut h = Fnv::default();
    h.field(b"zedi-survey-1")
        .field(env!("CARGO_PKG_VERSION").as_bytes());
    for m in mosaics {
        h.field(m.as_bytes());
    }
    let entry = serde_json::to_string(site).expect("invariant: a site serialises");
    h.field(entry.as_bytes())
        .field(reference)
        .field(profile.as_bytes())
        .field(params.as_bytes());
    format!("{:016x}", h.finish())
}
