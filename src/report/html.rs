//! `report.html`: one self-contained page (inline SVG charts, PNG views as data URIs; no script,
//! no network) that a browser on a field laptop opens as it is.

use std::fmt::Write;

use super::sample::ViewSample;
use super::svg;
use crate::damage::verdict::Status;
use crate::io::srs::Srs;
use crate::pipeline::RunResult;
use crate::profile::Profile;

const STYLE: &str = "body{font:15px/1.45 system-ui,sans-serif;margin:2em auto;max-width:1200px;padding:0 1em;color:#222}\
h1{font-size:1.45em;margin-bottom:.2em}h2{font-size:1.15em;margin-top:1.8em;border-bottom:1px solid #ccc}\
table{border-collapse:collapse}td,th{padding:.2em .7em;border-bottom:1px solid #ddd;text-align:right}\
th:first-child,td:first-child{text-align:left}.big{font-size:2em;font-weight:600;margin:.2em 0}\
.muted{color:#666}.row{display:flex;gap:2em;flex-wrap:wrap;align-items:flex-start}\
figure{margin:0}figcaption{color:#555;font-size:.9em;max-width:560px}img{image-rendering:pixelated}\
.verdict{border-left:8px solid #3a3;background:#f3faf3;padding:.6em 1.2em;margin:1em 0}\
.verdict.unreliable{border-color:#d80;background:#fff7ea}.verdict .status{font-weight:600}\
table.small{font-size:.88em}.view3d canvas{display:block;width:100%;border:1px solid #ccc;cursor:grab;touch-action:none}\
.view3d-bar{display:flex;gap:1.2em;flex-wrap:wrap;align-items:center;margin:.4em 0;font-size:.92em}code{background:#f2f2f2;padding:0 .25em}.files{font-size:.9em;color:#555;word-break:break-all}";

/// What the page shows besides the run's result: where the figures came from.
pub struct Page<'a> {
    /// The page's title (the input and the reference's name; escaped here).
    pub title: &'a str,
    /// The input, as the user named it.
    pub input: &'a str,
    /// The reference file.
    pub reference: &'a str,
    /// The reference profile.
    pub profile: &'a Profile,
    /// The input's coordinate system, when its file states one.
    pub srs: Option<&'a Srs>,
    /// The kept points, sampled (the 3-D view and the measured outline); `None`: no view.
    pub sample: Option<&'a ViewSample>,
}

/// The report page: the verdict first, then the drawings, the published method's figures, the
/// placement and the timings last.
pub fn to_html(r: &RunResult, page: &Page) -> String {
    let d = &r.damage;
    let mut s = String::new();
    let _ = write!(
        s,
        "<!doctype html><html lang=en><meta charset=utf-8><title>zedi: {t}</title><style>{STYLE}</style><body>\
<h1>zedi report: {t}</h1><p class=files>cloud <code>{}</code> · reference <code>{}</code> · coordinates {}{} · zedi {}</p>",
        escape(page.input),
        escape(page.reference),
        escape(&srs_name(page.srs)),
        escape(&units_note(&r.units)),
        env!("CARGO_PKG_VERSION"),
        t = escape(page.title),
    );
    s += &verdict(r, page.profile);
    let reasons: Vec<&str> = r
        .verdict
        .reasons
        .iter()
        .map(|x| x.message.as_str())
        .collect();
    let other: Vec<&String> = r
        .warnings
        .iter()
        .filter(|w| !reasons.iter().any(|m| w.ends_with(m)))
        .collect();
    if !other.is_empty() {
        s += "<h2>Warnings</h2><ul>";
        for w in other {
            let _ = write!(s, "<li>{}</li>", escape(w));
        }
        s += "</ul>";
    }
    if let Some(sample) = page.sample.filter(|x| !x.points.is_empty()) {
        s += "<h2>The monument in 3-D</h2>";
        s += &super::view3d::section(r, page.profile, sample);
        s += "<p class=muted>The kept points in their colours, the reference as it stood (blue, translucent), \
and in red where it is gone: the reference's volume outside the kept points' outline, layer by layer \
(a drawing of where the loss is; the figure above comes from the slices).</p>";
    }
    s += "<h2>The monument against its reference</h2><div class=row><figure>";
    s += &svg::elevation(r, page.profile, page.sample);
    let _ = write!(
        s,
        "<figcaption>Elevation drawing, looking across the faces: inside the reference's outline (dashed), \
the colour is the share of the section missing along each line of sight (a corner broken off shows \
where it was, in proportion to its depth). The blue line is the outline of the kept points.</figcaption></figure>{}</div>",
        tier_table(r)
    );
    s += "<h2>Where the volume is missing, and how much at each height</h2><div class=row><figure>";
    s += &svg::top(r, page.profile);
    let _ = write!(
        s,
        "<figcaption>Seen from above, north up: the height missing over each {:.2} m cell, \
the reference's base outline dashed. Centre ({:.2}, {:.2}).</figcaption></figure><figure>",
        d.views.top_cell_m, d.placement.center[0], d.placement.center[1]
    );
    s += &svg::area_by_height(r, page.profile);
    s += "<figcaption>The cross-section area of each slab: where the blue line falls short of the grey, \
volume is missing.</figcaption></figure></div>";
    s += &published(r);
    let pl = &d.placement;
    let _ = write!(
        s,
        "<h2>Placement and uncertainty</h2><p>Reference centre ({:.3}, {:.3}) {}, base z {:.3} {}, yaw {:.2}° {}; \
fitted on heights {:.2}–{:.2} m, width residual {:.3} m.</p>\
<p>The interval is the figure ± the root sum of squares of how much it moves when each of the method's judgement calls is varied, \
plus a floor of {:.1} points for the spread between scans of one scene:</p><table><tr><th>varied</th><th>change, points</th></tr>",
        pl.center[0],
        pl.center[1],
        pl.how.center,
        pl.base_z,
        pl.how.base_z,
        pl.yaw_deg,
        pl.how.yaw_deg,
        pl.fit_band_m[0],
        pl.fit_band_m[1],
        pl.width_residual_m,
        crate::pipeline::INTERVAL_FLOOR_PP,
    );
    for x in &r.sensitivities {
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{:.3}</td></tr>",
            escape(x.varied),
            x.change_pp
        );
    }
    let c = &r.clean;
    let _ = write!(
        s,
        "</table><h2>Points</h2><table><tr><th>stage</th><th>points</th></tr>\
<tr><td>input</td><td>{}</td></tr><tr><td>region of interest</td><td>{}</td></tr>\
<tr><td>ground</td><td>{}</td></tr><tr><td>outliers</td><td>{}</td></tr><tr><td>monument</td><td>{}</td></tr></table>\
<p class=muted>Cells {:.3} m, slabs {:.3} m, tolerance {:.3} m, guard {:.2} m.</p>",
        c.points_in,
        c.points_roi,
        c.ground,
        c.outliers,
        c.points_kept,
        r.volume.cell_m,
        r.volume.slice_m,
        d.params.tolerance_m,
        d.params.guard_m
    );
    let total: f64 = r.stages.iter().map(|st| st.seconds).sum();
    let _ = write!(
        s,
        "<h2>Timings</h2><figure>{}<figcaption>Seconds per stage; {total:.1} s in all.</figcaption></figure></body></html>",
        stage_bars(r)
    );
    s.push('\n');
    s
}

/// The coordinate system in a few words.
/// ", in foot, 0.3048 m each (from the CRS), measured in metres" for a cloud not in metres.
fn units_note(u: &crate::io::units::CloudUnits) -> String {
    if u.is_metres() {
        return String::new();
    }
    let from = match u.from {
        crate::io::units::UnitsFrom::Crs => "from the CRS".to_string(),
        crate::io::units::UnitsFrom::Option => format!("--units {}", u.option),
        crate::io::units::UnitsFrom::Default => "by default".to_string(),
    };
    format!(", in {} ({from}); figures in metres", u.describe())
}

pub(crate) fn srs_name(srs: Option<&Srs>) -> String {
    match srs {
        None => "not stated by the file".into(),
        Some(x) => match (&x.name, x.epsg) {
            (Some(n), Some(e)) => format!("{n} (EPSG:{e})"),
            (Some(n), None) => n.clone(),
            (None, Some(e)) => format!("EPSG:{e}"),
            (None, None) => "stated, unnamed".into(),
        },
    }
}

/// The verdict block: the figure, its interval, the run's status and reasons, in words.
fn verdict(r: &RunResult, profile: &Profile) -> String {
    let d = &r.damage;
    let ok = r.verdict.status == Status::Ok;
    let mut s = format!(
        "<section class='verdict{}'><p class=big>{:.1} % of the monument is missing</p>\
<p>Most likely between {:.1} % and {:.1} %: the figure moves that much when the method's judgement calls vary. \
{:.0} m³ of the {:.0} m³ the intact monument would have are gone; {:.0} m³ remain. \
It stands {:.1} m high where the reference is {:.1} m.</p>",
        if ok { "" } else { " unreliable" },
        d.damage_percent,
        r.interval[0],
        r.interval[1],
        d.damaged_volume_m3.max(0.0),
        d.reference_volume_m3,
        d.remaining_volume_m3,
        d.height_m,
        profile.height()
    );
    let mut lost: Vec<_> = d
        .tiers
        .iter()
        .filter(|t| t.damage_percent >= 1.0 && t.reference_volume_m3 > 0.0)
        .collect();
    lost.sort_by(|a, b| {
        let m = |t: &&crate::damage::TierRow| t.reference_volume_m3 - t.remaining_volume_m3;
        m(b).total_cmp(&m(a))
    });
    if !lost.is_empty() {
        let parts: Vec<String> = lost
            .iter()
            .map(|t| {
                let gone = t.reference_volume_m3 - t.remaining_volume_m3;
                let share = if t.damage_percent >= 99.5 {
                    "all of it".to_string()
                } else {
                    format!("{:.0} % of it", t.damage_percent)
                };
                format!(
                    "tier {} ({:.1}–{:.1} m), {gone:.1} m³, {share}",
                    t.tier, t.from_m, t.to_m
                )
            })
            .collect();
        let _ = write!(s, "<p>Missing, largest first: {}.</p>", parts.join("; "));
    }
    if ok {
        s += "<p class=status>✔ Every check zedi makes on its own evidence passed: the figure can be used.</p>";
    } else {
        let _ = write!(
            s,
            "<p class=status>⚠ Unreliable: do not act on this figure without a look. {} of zedi's checks on its own evidence failed:</p><ul>",
            r.verdict.reasons.len()
        );
        for x in &r.verdict.reasons {
            let _ = write!(
                s,
                "<li>{} <span class=muted>({})</span></li>",
                escape(&x.message),
                x.code
            );
        }
        s += "</ul>";
    }
    s + "</section>"
}

/// The per-tier table.
fn tier_table(r: &RunResult) -> String {
    let mut s = String::from(
        "<table class=small><caption>Per tier, from the top down</caption><tr><th>tier</th><th>shape</th><th>from m</th><th>to m</th>\
<th>reference m³</th><th>remaining m³</th><th>missing %</th></tr>",
    );
    for t in r.damage.tiers.iter().rev() {
        let cells = [
            t.tier.to_string(),
            format!("{:?}", t.shape).to_lowercase(),
            format!("{:.2}", t.from_m),
            format!("{:.2}", t.to_m),
            format!("{:.1}", t.reference_volume_m3),
            format!("{:.1}", t.remaining_volume_m3),
            format!("{:.1}", t.damage_percent),
        ];
        s += "<tr>";
        cells.iter().for_each(|c| s += &format!("<td>{c}</td>"));
        s += "</tr>";
    }
    s + "</table>"
}

/// The published method's figures, what each measures and why they differ from zedi's.
fn published(r: &RunResult) -> String {
    let d = &r.damage;
    format!(
        "<h2>The published method's figures</h2>\
<p>The study zedi follows published two simpler figures; they are here to compare with its tables, \
not to act on. They measure shapes, not volume, so they differ from the figure above by design:</p>\
<table><tr><th>figure</th><th>missing %</th><th style='text-align:left'>what it measures</th></tr>\
<tr><td>zedi: slices against the reference</td><td>{:.2}</td><td style='text-align:left'>the volume: each {:.2} m slab's measured section inside the placed reference, summed (interval {:.2} – {:.2} %)</td></tr>\
<tr><td>pixel fill (eq. 5.2)</td><td>{:.2}</td><td style='text-align:left'>the side view's area: {} of {} pixels of the reference's elevation silhouette have no point behind them. \
A pixel counts whole or not at all whatever the depth behind it, and a tall thin part weighs by its height, not its volume.</td></tr>\
<tr><td>rectangle model</td><td>{:.2}</td><td style='text-align:left'>the bounding box: {:.2} × {:.2} × {:.2} m = {:.1} m³ against the reference's box {:.1} m³ (widest width² × height). \
A tapering monument fills a small part of its box, and a lost top lowers the whole box.</td></tr>{}</table>",
        d.damage_percent,
        r.volume.slice_m,
        r.interval[0],
        r.interval[1],
        d.pixel_fill.damage_percent,
        d.pixel_fill.missing_pixels,
        d.pixel_fill.silhouette_pixels,
        d.rectangle.damage_percent,
        d.rectangle.length_m,
        d.rectangle.width_m,
        d.rectangle.height_m,
        d.rectangle.volume_m3,
        d.rectangle.reference_volume_m3,
        hough_rows(r),
    )
}

/// The Hough baseline's rows of the method table, and the slice method's time beside it.
fn hough_rows(r: &RunResult) -> String {
    let Some(h) = &r.hough else {
        return String::new();
    };
    let pct = h.damage_percent.map_or("–".into(), |d| format!("{d:.2}"));
    let apex = match (h.apex, h.intact_height_m) {
        (Some(a), Some(ih)) => format!(
            "apex ({:.2}, {:.2}, {:.2}), intact height {ih:.2} m",
            a[0], a[1], a[2]
        ),
        _ => "no apex found".into(),
    };
    format!(
        "<tr><td>3-D Hough baseline (silhouette to the apex)</td><td>{pct}</td><td style='text-align:left'>the height: lines fitted to the faces meet at the intact apex; {} · {:.1} s (slices: {:.1} s)</td></tr>",
        escape(&apex),
        h.seconds,
        r.slice_seconds
    )
}

/// `s` with HTML's special characters escaped, for text and quoted attributes.
pub(crate) fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('\'', "&#39;")
        .replace('"', "&quot;")
}

/// Horizontal bars of seconds per stage.
fn stage_bars(r: &RunResult) -> String {
    let max = r.stages.iter().map(|s| s.seconds).fold(1e-9, f64::max);
    let h = 20 * r.stages.len() + 10;
    // Room for the longest stage name ("structure bounds") at about 7.5 px a character.
    let left = 8.0 + 7.5 * r.stages.iter().map(|s| s.name.len()).max().unwrap_or(8) as f64;
    let mut s = format!("<svg width='{:.0}' height='{h}' role='img'>", left + 400.0);
    for (i, st) in r.stages.iter().enumerate() {
        let y = 5 + 20 * i;
        let w = 300.0 * st.seconds / max;
        let _ = write!(
            s,
            "<text x='{:.1}' y='{}' text-anchor='end' font-size='13'>{}</text><rect x='{left:.1}' y='{y}' width='{w:.1}' height='15' fill='#6a6'/>\
<text x='{:.1}' y='{}' font-size='12'>{:.3} s</text>",
            left - 5.0,
            y + 12,
            escape(st.name),
            left + 5.0 + w,
            y + 12,
            st.seconds
        );
    }
    s + "</svg>"
}

/// RGB PNG of a row-major grid, flipped so the first row is at the bottom.
pub(crate) fn png(width: usize, height: usize, rgb: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width as u32, height as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut flipped = Vec::with_capacity(rgb.len());
        for row in rgb.chunks(width * 3).rev() {
            flipped.extend_from_slice(row);
        }
        if let Ok(mut w) = enc.write_header() {
            let _ = w.write_image_data(&flipped);
        }
    }
    out
}

/// Standard base64 (RFC 4648) for the data URIs.
pub(crate) fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (u32::from(c[0]) << 16)
            | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
            | u32::from(*c.get(2).unwrap_or(&0));
        for (i, shift) in [18, 12, 6, 0].into_iter().enumerate() {
            if i <= c.len() {
                s.push(A[(n >> shift) as usize & 63] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc_4648_vectors() {
        for (raw, enc) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(raw.as_bytes()), enc);
        }
    }
}
