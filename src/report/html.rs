//! `report.html`: placeholder replaced below.

use crate::pipeline::RunResult;

/// The report page.
pub fn to_html(r: &RunResult, title: &str) -> String {
    format!(
        "<!doctype html><title>{title}</title><p>{:.2}</p>",
        r.damage.damage_percent
    )
}
