//! `report.html`: one self-contained page (inline SVG charts, PNG views as data URIs; no script,
//! no network) that a browser on a field laptop opens as it is.

use std::fmt::Write;

use crate::damage::Views;
use crate::pipeline::RunResult;

const STYLE: &str = "body{font:15px/1.45 system-ui,sans-serif;margin:2em auto;max-width:1000px;color:#222}\
h1{font-size:1.5em}h2{font-size:1.15em;margin-top:1.6em}table{border-collapse:collapse}\
td,th{padding:.2em .7em;border-bottom:1px solid #ddd;text-align:right}th:first-child,td:first-child{text-align:left}\
.big{font-size:2.2em;font-weight:600}.muted{color:#666}.row{display:flex;gap:2em;flex-wrap:wrap;align-items:flex-start}\
figure{margin:0}figcaption{color:#555;font-size:.9em}img{image-rendering:pixelated;border:1px solid #ccc}";

/// The report page.
pub fn to_html(r: &RunResult, title: &str) -> String {
    let d = &r.damage;
    let mut s = String::new();
    let _ = write!(
        s,
        "<!doctype html><html lang=en><meta charset=utf-8><title>zedi: {t}</title><style>{STYLE}</style><body>\
<h1>zedi report: {t}</h1>\
<p class=big>{:.2} % missing <span class=muted>[{:.2} – {:.2} %]</span></p>\
<p>Remaining volume {:.1} m³ of the reference {:.1} m³ (missing {:.1} m³). Remaining height {:.2} m. \
zedi {}.</p>",
        d.damage_percent,
        r.interval[0],
        r.interval[1],
        d.remaining_volume_m3,
        d.reference_volume_m3,
        d.damaged_volume_m3,
        d.height_m,
        env!("CARGO_PKG_VERSION"),
        t = escape(title),
    );
    if !r.warnings.is_empty() {
        s += "<h2>Warnings</h2><ul>";
        for w in &r.warnings {
            let _ = write!(s, "<li>{}</li>", escape(w));
        }
        s += "</ul>";
    }
    s += "<div class=row><figure>";
    s += &pie(d.remaining_volume_m3, d.damaged_volume_m3.max(0.0));
    s += "<figcaption>Remaining and missing volume</figcaption></figure><figure>";
    s += &stage_bars(r);
    s += "<figcaption>Seconds per stage</figcaption></figure></div>";
    s += "<h2>Cross-section area by height</h2><figure>";
    s += &area_plot(r);
    s += "<figcaption>Reference section (grey) and the measured section inside it (blue), per slab; \
shaded: below the guard height, extrapolated.</figcaption></figure>";
    s += "<h2>Where the volume is missing</h2><div class=row>";
    let v = &d.views;
    let _ = write!(
        s,
        "<figure><img alt='top view' width='400' src='data:image/png;base64,{}'>\
<figcaption>Top view: missing height per cell (white none, red = the full reference height); grey outside the footprint. North up, {:.2} m cells.</figcaption></figure>",
        base64(&top_png(v)),
        v.top_cell_m
    );
    let _ = write!(
        s,
        "<figure><img alt='elevation view' width='400' src='data:image/png;base64,{}'>\
<figcaption>Elevation, looking across the faces (yaw {:.1}°): share of the section missing at each height and position; grey outside the reference.</figcaption></figure></div>",
        base64(&elevation_png(v)),
        d.placement.yaw_deg
    );
    s += "<h2>Per tier</h2><table><tr><th>tier</th><th>shape</th><th>from m</th><th>to m</th><th>reference m³</th><th>remaining m³</th><th>damage %</th></tr>";
    for t in &d.tiers {
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{:?}</td><td>{:.2}</td><td>{:.2}</td><td>{:.2}</td><td>{:.2}</td><td>{:.2}</td></tr>",
            t.tier, t.shape, t.from_m, t.to_m, t.reference_volume_m3, t.remaining_volume_m3, t.damage_percent
        );
    }
    s += "</table>";
    let pl = &d.placement;
    let _ = write!(
        s,
        "<h2>Method figures</h2><table><tr><th>figure</th><th>damage %</th><th>note</th></tr>\
<tr><td>slices vs reference (zedi)</td><td>{:.2}</td><td>interval {:.2} – {:.2}</td></tr>\
<tr><td>pixel fill (eq. 5.2)</td><td>{:.2}</td><td>{} of {} silhouette pixels empty</td></tr>\
<tr><td>rectangle model</td><td>{:.2}</td><td>{:.2} × {:.2} × {:.2} m = {:.1} m³ vs {:.1} m³</td></tr>{}</table>\
<h2>Placement and uncertainty</h2><p>Reference centre ({:.3}, {:.3}) {}, base z {:.3} {}, yaw {:.2}° {}; \
fitted on heights {:.2}–{:.2} m, width residual {:.3} m.</p><table><tr><th>varied</th><th>change, pp</th></tr>",
        d.damage_percent,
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
        pl.center[0],
        pl.center[1],
        pl.how.center,
        pl.base_z,
        pl.how.base_z,
        pl.yaw_deg,
        pl.how.yaw_deg,
        pl.fit_band_m[0],
        pl.fit_band_m[1],
        pl.width_residual_m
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
<p class=muted>Cells {:.3} m, slabs {:.3} m, tolerance {:.3} m, guard {:.2} m.</p></body></html>",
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
    s.push('\n');
    s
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
        "<tr><td>3-D Hough baseline (silhouette to the apex)</td><td>{pct}</td><td>{} · {:.1} s (slices: {:.1} s)</td></tr>",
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

/// A two-slice pie.
fn pie(remaining: f64, missing: f64) -> String {
    let total = (remaining + missing).max(f64::MIN_POSITIVE);
    let f = (missing / total).clamp(0.0, 1.0);
    let (cx, cy, r) = (110.0, 110.0, 100.0);
    let a = f * std::f64::consts::TAU;
    let (x, y) = (cx + r * a.sin(), cy - r * a.cos());
    let large = u8::from(f > 0.5);
    let slice = if f >= 1.0 {
        format!("<circle cx='{cx}' cy='{cy}' r='{r}' fill='#d33'/>")
    } else if f <= 0.0 {
        String::new()
    } else {
        format!(
            "<path d='M{cx},{cy} L{cx},{} A{r},{r} 0 {large} 1 {x:.2},{y:.2} Z' fill='#d33'/>",
            cy - r
        )
    };
    format!(
        "<svg width='440' height='230' role='img'><circle cx='{cx}' cy='{cy}' r='{r}' fill='#4a90d9'/>{slice}\
<rect x='230' y='80' width='14' height='14' fill='#4a90d9'/><text x='250' y='92'>remaining {:.1} %</text>\
<rect x='230' y='110' width='14' height='14' fill='#d33'/><text x='250' y='122'>missing {:.1} %</text></svg>",
        100.0 * (1.0 - f),
        100.0 * f
    )
}

/// Horizontal bars of seconds per stage.
fn stage_bars(r: &RunResult) -> String {
    let max = r.stages.iter().map(|s| s.seconds).fold(1e-9, f64::max);
    let h = 20 * r.stages.len() + 10;
    let mut s = format!("<svg width='520' height='{h}' role='img'>");
    for (i, st) in r.stages.iter().enumerate() {
        let y = 5 + 20 * i;
        let w = 300.0 * st.seconds / max;
        let _ = write!(
            s,
            "<text x='105' y='{}' text-anchor='end' font-size='13'>{}</text><rect x='110' y='{y}' width='{w:.1}' height='15' fill='#6a6'/>\
<text x='{:.1}' y='{}' font-size='12'>{:.3} s</text>",
            y + 12,
            escape(st.name),
            115.0 + w,
            y + 12,
            st.seconds
        );
    }
    s + "</svg>"
}

/// Reference and inside areas against height.
fn area_plot(r: &RunResult) -> String {
    let rows = &r.damage.slabs;
    let (w, h, m) = (900.0, 320.0, 45.0);
    let zmax = rows.last().map_or(1.0, |x| x.to_m).max(1e-9);
    let amax = rows
        .iter()
        .map(|x| x.reference_area_m2.max(x.inside_area_m2))
        .fold(1e-9, f64::max);
    let px = |z: f64| m + (w - 2.0 * m) * z / zmax;
    let py = |a: f64| h - m + (2.0 * m - h) * a / amax;
    let line = |f: &dyn Fn(&crate::damage::SlabRow) -> f64| {
        rows.iter()
            .map(|x| format!("{:.1},{:.1}", px((x.from_m + x.to_m) / 2.0), py(f(x))))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let guard = r.damage.params.guard_m.clamp(0.0, zmax);
    format!(
        "<svg width='{w}' height='{h}' role='img'><rect x='{m}' y='{m}' width='{:.1}' height='{:.1}' fill='#eee'/>\
<polyline points='{}' fill='none' stroke='#999' stroke-width='3'/><polyline points='{}' fill='none' stroke='#2a6fd6' stroke-width='1.5'/>\
<line x1={m} y1={:.1} x2={:.1} y2={:.1} stroke='#333'/><line x1={m} y1={m} x2={m} y2={:.1} stroke='#333'/>\
<text x='{:.1}' y='{:.1}' text-anchor='middle'>height above the base, m (0 – {zmax:.1})</text>\
<text x='5' y='{:.1}'>{amax:.0} m²</text><text x='5' y='{:.1}'>0</text></svg>",
        px(guard) - m,
        h - 2.0 * m,
        line(&|x| x.reference_area_m2),
        line(&|x| x.inside_area_m2),
        h - m,
        w - m,
        h - m,
        h - m,
        w / 2.0,
        h - 10.0,
        m + 5.0,
        h - m
    )
}

/// RGB PNG of a row-major grid, flipped so the first row is at the bottom.
fn png(width: usize, height: usize, rgb: &[u8]) -> Vec<u8> {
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

/// White → red by `t` in 0..1.
fn heat(t: f32) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0);
    [255, (255.0 * (1.0 - t)) as u8, (255.0 * (1.0 - t)) as u8]
}

fn top_png(v: &Views) -> Vec<u8> {
    let n = v.top_nx;
    let max = v.top_reference_m.iter().copied().fold(1e-6, f32::max);
    let mut rgb = Vec::with_capacity(n * n * 3);
    for (miss, reference) in v.top_missing_m.iter().zip(&v.top_reference_m) {
        if *reference <= 0.0 {
            rgb.extend_from_slice(&[200, 200, 200]);
        } else {
            rgb.extend_from_slice(&heat(miss / max));
        }
    }
    png(n, n.max(1), &rgb)
}

fn elevation_png(v: &Views) -> Vec<u8> {
    let n = v.elev_nx.max(1);
    let rows = v.elev_missing.len() / n;
    let mut rgb = Vec::with_capacity(n * rows * 3);
    for (miss, inside) in v.elev_missing.iter().zip(&v.elev_reference) {
        if *inside {
            rgb.extend_from_slice(&heat(*miss));
        } else {
            rgb.extend_from_slice(&[200, 200, 200]);
        }
    }
    png(n, rows.max(1), &rgb)
}

/// Standard base64 (RFC 4648) for the data URIs.
fn base64(bytes: &[u8]) -> String {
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
