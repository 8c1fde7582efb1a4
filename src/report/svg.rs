//! The report's drawings as hand-written inline SVG: axes with ticks and labels, colour bars,
//! scale bars and north arrows, so each drawing says what it shows and at what scale. (An SVG
//! plotting crate would add a dependency for a few lines and axes; these are small and exact.)

use std::fmt::Write;

use super::html::{base64, escape};
use super::sample::ViewSample;
use crate::damage::Views;
use crate::pipeline::RunResult;
use crate::profile::{Profile, Shape};

/// Colour stops of the damage ramp: share missing → colour. Small losses are already clearly
/// coloured (a 10 % loss along a line of sight is orange, not a faint pink).
const RAMP: [(f32, [u8; 3]); 5] = [
    (0.0, [250, 250, 245]),
    (0.02, [255, 237, 160]),
    (0.1, [254, 178, 76]),
    (0.3, [240, 59, 32]),
    (1.0, [103, 0, 13]),
];
/// Outside the reference.
const OUTSIDE: [u8; 3] = [222, 222, 222];

/// The ramp's colour at `t` in 0..1.
pub(crate) fn ramp(t: f32) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0);
    for w in RAMP.windows(2) {
        let ((a, ca), (b, cb)) = (w[0], w[1]);
        if t <= b {
            let f = (t - a) / (b - a);
            return [0, 1, 2]
                .map(|i| (f32::from(ca[i]) + f * (f32::from(cb[i]) - f32::from(ca[i]))) as u8);
        }
    }
    RAMP[RAMP.len() - 1].1
}

fn hex(c: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// Round tick values covering [lo, hi], about `n` of them, on steps of 1, 2 or 5 × 10^k.
pub(crate) fn ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if hi <= lo || !lo.is_finite() || !hi.is_finite() {
        return vec![lo];
    }
    let raw = (hi - lo) / n.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|i| i as f64 * step).collect()
}

/// A tick's label: as few decimals as its step needs.
fn label(v: f64, step: f64) -> String {
    let d = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    let s = format!("{v:.d$}");
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// A plot frame mapping data (x0..x1, y0..y1) into a pixel box.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Frame {
    pub(crate) x: [f64; 2],
    pub(crate) y: [f64; 2],
    /// Left, top, width, height of the box in pixels.
    pub(crate) px: [f64; 4],
}

impl Frame {
    pub(crate) fn fx(&self, x: f64) -> f64 {
        self.px[0] + self.px[2] * (x - self.x[0]) / (self.x[1] - self.x[0])
    }

    pub(crate) fn fy(&self, y: f64) -> f64 {
        self.px[1] + self.px[3] * (1.0 - (y - self.y[0]) / (self.y[1] - self.y[0]))
    }

    /// Pixels per data unit along x.
    pub(crate) fn sx(&self) -> f64 {
        self.px[2] / (self.x[1] - self.x[0])
    }

    /// The reference's outline `ring` (data coordinates), dashed.
    pub(crate) fn dashed_outline(&self, ring: &[[f64; 2]]) -> String {
        let pts: Vec<String> = ring
            .iter()
            .map(|p| format!("{:.1},{:.1}", self.fx(p[0]), self.fy(p[1])))
            .collect();
        format!(
            "<polygon points='{}' fill='none' stroke='#333' stroke-width='1.5' stroke-dasharray='6 3'/>",
            pts.join(" ")
        )
    }

    /// The box, its ticks with labels and the two axis titles.
    pub(crate) fn axes(&self, xtitle: &str, ytitle: &str) -> String {
        let [l, t, w, h] = self.px;
        let mut s = format!(
            "<rect x='{l:.1}' y='{t:.1}' width='{w:.1}' height='{h:.1}' fill='none' stroke='#444'/>"
        );
        // Ticks below the x axis, then left of the y axis.
        for along_x in [true, false] {
            let range = if along_x { self.x } else { self.y };
            let vals = ticks(range[0], range[1], 6);
            let step = vals.get(1).map_or(1.0, |b| b - vals[0]);
            for v in &vals {
                let (x1, y1, x2, y2, tx, ty, anchor) = if along_x {
                    let x = self.fx(*v);
                    (x, t + h, x, t + h + 5.0, x, t + h + 17.0, "middle")
                } else {
                    let y = self.fy(*v);
                    (l - 5.0, y, l, y, l - 7.0, y + 4.0, "end")
                };
                let _ = write!(
                    s,
                    "<line x1='{x1:.1}' y1='{y1:.1}' x2='{x2:.1}' y2='{y2:.1}' stroke='#444'/>\
<text x='{tx:.1}' y='{ty:.1}' font-size='11' text-anchor='{anchor}'>{}</text>",
                    label(*v, step)
                );
            }
        }
        let _ = write!(
            s,
            "<text x='{:.1}' y='{:.1}' font-size='12' text-anchor='middle'>{}</text>\
<text transform='translate({:.1},{:.1}) rotate(-90)' font-size='12' text-anchor='middle'>{}</text>",
            l + w / 2.0,
            t + h + 34.0,
            escape(xtitle),
            l - 38.0,
            t + h / 2.0,
            escape(ytitle)
        );
        s
    }
}

/// A vertical colour bar of the damage ramp at (x, y), `h` tall, labelled from 0 to `max`
/// in `unit`, titled `title`.
fn colour_bar(x: f64, y: f64, h: f64, max: f64, unit: &str, title: &str) -> String {
    let n = 60;
    let mut s = format!(
        "<text x='{x:.1}' y='{:.1}' font-size='11'>{}</text>",
        y - 8.0,
        escape(title)
    );
    // The bar's height is √t, so that the small shares, where the ramp changes most, get room.
    for i in 0..n {
        let t = ((i as f32 + 0.5) / n as f32).powi(2);
        let yy = y + h * (1.0 - (i + 1) as f64 / n as f64);
        let _ = write!(
            s,
            "<rect x='{x:.1}' y='{yy:.2}' width='14' height='{:.2}' fill='{}'/>",
            h / n as f64 + 0.3,
            hex(ramp(t))
        );
    }
    let _ = write!(
        s,
        "<rect x='{x:.1}' y='{y:.1}' width='14' height='{h:.1}' fill='none' stroke='#444'/>"
    );
    // Labels at the ramp's stops, where the colour changes character.
    for (t, _) in RAMP.iter().filter(|(t, _)| *t != 0.02) {
        let yy = y + h * (1.0 - f64::from(*t).sqrt());
        let v = f64::from(*t) * max;
        let txt = if unit == "%" {
            format!("{:.0} %", 100.0 * f64::from(*t))
        } else {
            format!("{v:.1} {unit}")
        };
        let _ = write!(
            s,
            "<line x1='{:.1}' y1='{yy:.1}' x2='{:.1}' y2='{yy:.1}' stroke='#444'/>\
<text x='{:.1}' y='{:.1}' font-size='11'>{txt}</text>",
            x + 14.0,
            x + 18.0,
            x + 21.0,
            yy + 4.0
        );
    }
    let _ = write!(
        s,
        "<rect x='{x:.1}' y='{:.1}' width='14' height='10' fill='{}' stroke='#444'/>\
<text x='{:.1}' y='{:.1}' font-size='11'>outside the reference</text>",
        y + h + 14.0,
        hex(OUTSIDE),
        x + 21.0,
        y + h + 23.0
    );
    s
}

/// The largest of 1, 2 or 5 × 10^k at most `v` (`v` itself when it is not a positive number).
fn round_below(v: f64) -> f64 {
    if !(v.is_finite() && v > 0.0) {
        return v;
    }
    let mag = 10f64.powf(v.log10().floor());
    [5.0, 2.0, 1.0]
        .iter()
        .map(|m| m * mag)
        .find(|c| *c <= v)
        .unwrap_or(mag)
}

/// A scale bar of a round length near a quarter of the frame's width, at its lower left.
pub(crate) fn scale_bar(f: &Frame) -> String {
    let want = (f.x[1] - f.x[0]) / 4.0;
    let len = round_below(want * 1.2);
    let (x, y) = (f.px[0] + 12.0, f.px[1] + f.px[3] - 14.0);
    let w = len * f.sx();
    format!(
        "<rect x='{:.1}' y='{:.1}' width='{:.1}' height='22' fill='white' fill-opacity='0.8'/>\
<rect x='{x:.1}' y='{y:.1}' width='{:.1}' height='5' fill='#222'/>\
<rect x='{:.1}' y='{y:.1}' width='{:.1}' height='5' fill='white' stroke='#222'/>\
<text x='{:.1}' y='{:.1}' font-size='11' text-anchor='middle'>{} m</text>",
        x - 4.0,
        y - 14.0,
        w + 8.0,
        w / 2.0,
        x + w / 2.0,
        w / 2.0,
        x + w / 2.0,
        y - 3.0,
        label(len, len)
    )
}

/// A north arrow at (x, y) pointing to grid north rotated by `bearing` degrees clockwise (0:
/// up), labelled N.
pub(crate) fn north_arrow(x: f64, y: f64, bearing: f64) -> String {
    format!(
        "<g transform='translate({x:.1},{y:.1}) rotate({bearing:.1})'>\
<circle r='17' fill='white' fill-opacity='0.85' stroke='#444'/>\
<path d='M0,-14 L6,8 L0,4 L-6,8 Z' fill='#222'/><text y='-19' font-size='12' font-weight='600' text-anchor='middle'>N</text></g>"
    )
}

/// An RGB PNG of `rgb` (rows from the bottom), as a data URI.
fn png_uri(width: usize, height: usize, rgb: &[u8]) -> String {
    format!(
        "data:image/png;base64,{}",
        base64(&super::html::png(width, height, rgb))
    )
}

/// The reference's elevation outline, ±width/2 at each tier's ends, from the base up.
fn reference_outline(profile: &Profile) -> Vec<[f64; 2]> {
    let mut right = Vec::new();
    for t in &profile.tiers {
        right.push([t.width_bottom_m / 2.0, t.from_m]);
        right.push([t.width_top_m / 2.0, t.to_m]);
    }
    let mut left: Vec<[f64; 2]> = right.iter().rev().map(|p| [-p[0], p[1]]).collect();
    right.append(&mut left);
    right
}

/// The measured outline seen across the faces: per 0.25 m of height, the 1st and 99th
/// percentiles of the sample's position along the faces (u), from the base up; `None` where a
/// band holds fewer than 8 points.
pub(crate) fn measured_outline(
    r: &RunResult,
    sample: &ViewSample,
    band: f64,
) -> Vec<(f64, Option<[f64; 2]>)> {
    let pl = &r.damage.placement;
    let (sin, cos) = pl.yaw_deg.to_radians().sin_cos();
    let top = sample
        .points
        .iter()
        .map(|p| p[2] - pl.base_z)
        .fold(0.0, f64::max);
    let n = ((top / band).ceil() as usize).clamp(1, 4000);
    let mut bins: Vec<Vec<f64>> = vec![Vec::new(); n];
    for p in &sample.points {
        let z = p[2] - pl.base_z;
        if z < 0.0 {
            continue;
        }
        let (dx, dy) = (p[0] - pl.center[0], p[1] - pl.center[1]);
        let u = cos * dx + sin * dy;
        bins[((z / band) as usize).min(n - 1)].push(u);
    }
    bins.into_iter()
        .enumerate()
        .map(|(i, mut b)| {
            let z = (i as f64 + 0.5) * band;
            if b.len() < 8 {
                return (z, None);
            }
            b.sort_by(f64::total_cmp);
            let q = |f: f64| b[((b.len() - 1) as f64 * f).round() as usize];
            (z, Some([q(0.01), q(0.99)]))
        })
        .collect()
}

/// Heights of the elevation view's rows: the height above the base of row 0's bottom. Rows are
/// the lattice's slabs; the first row inside the reference is the first slab row of the
/// comparison.
fn elevation_z0(r: &RunResult) -> f64 {
    let v = &r.damage.views;
    let n = v.elev_nx.max(1);
    let k0 = v
        .elev_reference
        .chunks(n)
        .position(|row| row.iter().any(|b| *b))
        .unwrap_or(0);
    r.damage.slabs.first().map_or(0.0, |s| s.from_m) - k0 as f64 * r.volume.slice_m
}

/// The elevation drawing: the share missing along each line of sight across the faces inside
/// the reference's silhouette, the reference's outline dashed, the measured outline over it,
/// the guard height, axes in metres, a colour bar and the direction of view.
pub(crate) fn elevation(r: &RunResult, profile: &Profile, sample: Option<&ViewSample>) -> String {
    let d = &r.damage;
    let v = &d.views;
    let nx = v.elev_nx.max(1);
    let rows = v.elev_missing.len() / nx;
    let z0 = elevation_z0(r);
    let z1 = z0 + rows as f64 * r.volume.slice_m;
    let u1 = v.elev_u0 + nx as f64 * v.elev_cell_m;
    let ztop = profile.height().max(d.height_m) * 1.04 + 0.5;
    let f = elevation_frame(v.elev_u0, u1, ztop);
    let mut s = elevation_image(&f, v, rows, [z0, z1]);
    s += &f.dashed_outline(&reference_outline(profile));
    if let Some(sample) = sample {
        s += &outline_polygons(&f, measured_outline(r, sample, 0.25));
    }
    s += &guard_line(&f, d.params.guard_m);
    s += "</g>";
    s += &f.axes(
        "along the faces from the centre, m",
        "height above the base, m",
    );
    let lx = f.px[0] + f.px[2] + 22.0;
    s += &colour_bar(lx, 30.0, 160.0, 1.0, "%", "share missing in depth");
    // Legend and the direction of view: looking along +v, whose bearing is −yaw.
    let bearing = (-d.placement.yaw_deg).rem_euclid(360.0);
    let ly = 240.0;
    s += &elevation_legend(lx, ly, sample.is_some());
    s += &view_compass(lx + 40.0, ly + 85.0, bearing);
    s + "</svg>"
}

/// The elevation's frame: along the faces from `u0` to `u1`, heights from 0 to `ztop`.
fn elevation_frame(u0: f64, u1: f64, ztop: f64) -> Frame {
    let (uw, zh) = (u1 - u0, ztop);
    // Equal scales along both axes: it is a drawing.
    let scale = (340.0 / uw).min(420.0 / zh);
    Frame {
        x: [u0, u1],
        y: [0.0, ztop],
        px: [58.0, 14.0, uw * scale, zh * scale],
    }
}

/// The drawing's opening: its size, the frame's clip (a group left open for the outlines),
/// and the share missing as an image of `rows` rows spanning the frame's width and heights
/// `z[0]` to `z[1]`.
fn elevation_image(f: &Frame, v: &Views, rows: usize, z: [f64; 2]) -> String {
    let nx = v.elev_nx.max(1);
    let mut rgb = Vec::with_capacity(nx * rows * 3);
    for (miss, inside) in v.elev_missing.iter().zip(&v.elev_reference) {
        rgb.extend_from_slice(&if *inside { ramp(*miss) } else { OUTSIDE });
    }
    let (w, h) = (
        f.px[0] + f.px[2] + 205.0,
        (f.px[1] + f.px[3] + 48.0).max(390.0),
    );
    let [u0, u1] = f.x;
    let [z0, z1] = z;
    format!(
        "<svg width='{w:.0}' height='{h:.0}' role='img' aria-label='elevation drawing'>\
<defs><clipPath id='elev-clip'><rect x='{:.1}' y='{:.1}' width='{:.1}' height='{:.1}'/></clipPath></defs>\
<g clip-path='url(#elev-clip)'><rect x='{:.1}' y='{:.1}' width='{:.1}' height='{:.1}' fill='{}'/>\
<image href='{}' x='{:.1}' y='{:.1}' width='{:.1}' height='{:.1}' preserveAspectRatio='none' style='image-rendering:pixelated'/>",
        f.px[0],
        f.px[1],
        f.px[2],
        f.px[3],
        f.px[0],
        f.px[1],
        f.px[2],
        f.px[3],
        hex(OUTSIDE),
        png_uri(nx, rows.max(1), &rgb),
        f.fx(u0),
        f.fy(z1),
        f.fx(u1) - f.fx(u0),
        f.fy(z0) - f.fy(z1),
    )
}

/// The stretches of a measured outline with both edges in every band, in order up the height.
fn outline_runs(outline: Vec<(f64, Option<[f64; 2]>)>) -> Vec<Vec<(f64, [f64; 2])>> {
    let mut runs: Vec<Vec<(f64, [f64; 2])>> = vec![Vec::new()];
    for (z, e) in outline {
        match e {
            Some(e) => runs.last_mut().map_or((), |run| run.push((z, e))),
            None if runs.last().is_some_and(|x| !x.is_empty()) => runs.push(Vec::new()),
            None => {}
        }
    }
    runs
}

/// The measured outline drawn as one polygon per stretch of more than one band: up its right
/// edge, down its left.
fn outline_polygons(f: &Frame, outline: Vec<(f64, Option<[f64; 2]>)>) -> String {
    let mut s = String::new();
    for run in outline_runs(outline).iter().filter(|x| x.len() > 1) {
        let mut pts: Vec<String> = run
            .iter()
            .map(|(z, e)| format!("{:.1},{:.1}", f.fx(e[1]), f.fy(*z)))
            .collect();
        pts.extend(
            run.iter()
                .rev()
                .map(|(z, e)| format!("{:.1},{:.1}", f.fx(e[0]), f.fy(*z))),
        );
        let _ = write!(
            s,
            "<polygon points='{}' fill='none' stroke='#1f5fbf' stroke-width='2'/>",
            pts.join(" ")
        );
    }
    s
}

/// The guard height `g` across the frame, dotted.
fn guard_line(f: &Frame, g: f64) -> String {
    format!(
        "<line x1='{:.1}' y1='{:.1}' x2='{:.1}' y2='{:.1}' stroke='#555' stroke-dasharray='2 3'/>",
        f.px[0],
        f.fy(g),
        f.px[0] + f.px[2],
        f.fy(g)
    )
}

/// The legend of the elevation's lines at (lx, ly): the reference, the measured outline
/// (`measured`: drawn from a sample) and the guard.
fn elevation_legend(lx: f64, ly: f64, measured: bool) -> String {
    format!(
        "<line x1='{lx:.1}' y1='{ly:.1}' x2='{:.1}' y2='{ly:.1}' stroke='#333' stroke-width='1.5' stroke-dasharray='6 3'/>\
<text x='{:.1}' y='{:.1}' font-size='11'>reference</text>\
<line x1='{lx:.1}' y1='{:.1}' x2='{:.1}' y2='{:.1}' stroke='#1f5fbf' stroke-width='2'/>\
<text x='{:.1}' y='{:.1}' font-size='11'>{}</text>\
<line x1='{lx:.1}' y1='{:.1}' x2='{:.1}' y2='{:.1}' stroke='#555' stroke-dasharray='2 3'/>\
<text x='{:.1}' y='{:.1}' font-size='11'>guard: below, extrapolated</text>",
        lx + 22.0,
        lx + 27.0,
        ly + 4.0,
        ly + 18.0,
        lx + 22.0,
        ly + 18.0,
        lx + 27.0,
        ly + 22.0,
        if measured {
            "measured outline"
        } else {
            "measured outline (no sample)"
        },
        ly + 36.0,
        lx + 22.0,
        ly + 36.0,
        lx + 27.0,
        ly + 40.0,
    )
}

/// The view's direction on a compass centred at (cx, cy): the arrow is the line of sight,
/// `bearing` degrees clockwise from north.
fn view_compass(cx: f64, cy: f64, bearing: f64) -> String {
    format!(
        "<g transform='translate({cx:.1},{cy:.1})'><circle r='24' fill='white' stroke='#444'/>\
<text y='-28' font-size='11' font-weight='600' text-anchor='middle'>N</text>\
<g transform='rotate({bearing:.1})'><path d='M0,14 L0,-14 M-5,-7 L0,-16 L5,-7' stroke='#b00' stroke-width='2' fill='none'/></g></g>\
<text x='{:.1}' y='{:.1}' font-size='11' text-anchor='middle'>looking toward {bearing:.0}°</text>",
        cx,
        cy + 40.0
    )
}

/// The reference's footprint (the base tier's section), absolute x, y, as a closed ring.
fn footprint(profile: &Profile, center: [f64; 2], yaw_deg: f64) -> Vec<[f64; 2]> {
    let t = &profile.tiers[0];
    let h = t.width_bottom_m / 2.0;
    let ring: Vec<[f64; 2]> = match t.shape {
        Shape::Square => vec![[h, h], [-h, h], [-h, -h], [h, -h]],
        Shape::Octagon => (0..8)
            .map(|i| {
                let a = (22.5 + 45.0 * i as f64).to_radians();
                let r = h / 22.5f64.to_radians().cos();
                [r * a.cos(), r * a.sin()]
            })
            .collect(),
        Shape::Circle => (0..48)
            .map(|i| {
                let a = (7.5 * i as f64).to_radians();
                [h * a.cos(), h * a.sin()]
            })
            .collect(),
    };
    let (sin, cos) = yaw_deg.to_radians().sin_cos();
    ring.iter()
        .map(|[u, v]| [center[0] + cos * u - sin * v, center[1] + sin * u + cos * v])
        .collect()
}

/// The top view: missing height per cell, north up, with the footprint, axes in metres from
/// the centre, a colour bar, a scale bar and a north arrow.
pub(crate) fn top(r: &RunResult, profile: &Profile) -> String {
    let d = &r.damage;
    let v: &Views = &d.views;
    let n = v.top_nx.max(1);
    let max = v.top_reference_m.iter().copied().fold(1e-6, f32::max);
    let mut rgb = Vec::with_capacity(n * n * 3);
    for (miss, reference) in v.top_missing_m.iter().zip(&v.top_reference_m) {
        rgb.extend_from_slice(&if *reference <= 0.0 {
            OUTSIDE
        } else {
            ramp(miss / max)
        });
    }
    let c = d.placement.center;
    let span = n as f64 * v.top_cell_m;
    let (x0, y0) = (v.top_origin[0] - c[0], v.top_origin[1] - c[1]);
    let size = 360.0;
    let f = Frame {
        x: [x0, x0 + span],
        y: [y0, y0 + span],
        px: [58.0, 14.0, size, size],
    };
    let mut s = format!(
        "<svg width='{:.0}' height='{:.0}' role='img' aria-label='top view'>\
<image href='{}' x='{:.1}' y='{:.1}' width='{size}' height='{size}' preserveAspectRatio='none' style='image-rendering:pixelated'/>",
        f.px[0] + size + 175.0,
        f.px[1] + size + 48.0,
        png_uri(n, n, &rgb),
        f.px[0],
        f.px[1],
    );
    s += &f.dashed_outline(&footprint(profile, [0.0, 0.0], d.placement.yaw_deg));
    s += &f.axes("east of the centre, m", "north of the centre, m");
    s += &scale_bar(&f);
    s += &north_arrow(f.px[0] + size - 26.0, f.px[1] + 34.0, 0.0);
    s += &colour_bar(
        f.px[0] + size + 22.0,
        40.0,
        200.0,
        f64::from(max),
        "m",
        "missing height",
    );
    s + "</svg>"
}

/// Reference, measured-inside and measured areas against height (height up, as the monument
/// stands), with the guard band shaded.
pub(crate) fn area_by_height(r: &RunResult, profile: &Profile) -> String {
    let rows = &r.damage.slabs;
    let ztop = profile.height().max(r.damage.height_m) * 1.04 + 0.5;
    let amax = rows
        .iter()
        .map(|x| x.reference_area_m2.max(x.inside_area_m2))
        .fold(1e-9, f64::max)
        * 1.08;
    let f = Frame {
        x: [0.0, amax],
        y: [0.0, ztop],
        px: [58.0, 14.0, 340.0, 360.0],
    };
    let g = r.damage.params.guard_m.clamp(0.0, ztop);
    let mut s = format!(
        "<svg width='{:.0}' height='{:.0}' role='img' aria-label='area by height'>\
<rect x='{:.1}' y='{:.1}' width='{:.1}' height='{:.1}' fill='#eee'/>",
        f.px[0] + f.px[2] + 20.0,
        f.px[1] + f.px[3] + 112.0,
        f.px[0],
        f.fy(g),
        f.px[2],
        f.fy(0.0) - f.fy(g)
    );
    let step = |get: &dyn Fn(&crate::damage::SlabRow) -> f64| {
        rows.iter()
            .flat_map(|x| {
                let a = f.fx(get(x));
                [
                    format!("{a:.1},{:.1}", f.fy(x.from_m.max(0.0))),
                    format!("{a:.1},{:.1}", f.fy(x.to_m)),
                ]
            })
            .collect::<Vec<_>>()
            .join(" ")
    };
    let _ = write!(
        s,
        "<polyline points='{}' fill='none' stroke='#999' stroke-width='4'/>\
<polyline points='{}' fill='none' stroke='#8fb3e8' stroke-width='1.2' stroke-dasharray='4 2'/>\
<polyline points='{}' fill='none' stroke='#1f5fbf' stroke-width='1.6'/>",
        step(&|x| x.reference_area_m2),
        step(&|x| x.measured_area_m2),
        step(&|x| x.inside_area_m2)
    );
    s += &f.axes("cross-section area, m²", "height above the base, m");
    let (lx, ly) = (f.px[0], f.px[1] + f.px[3] + 50.0);
    for (i, (stroke, width, dash, text)) in [
        ("#999", 4.0, "", "reference section"),
        (
            "#1f5fbf",
            1.6,
            "",
            "measured, inside the reference (counts)",
        ),
        (
            "#8fb3e8",
            1.2,
            "4 2",
            "measured, all (debris and scaffolding too)",
        ),
    ]
    .iter()
    .enumerate()
    {
        let y = ly + 15.0 * i as f64;
        let _ = write!(
            s,
            "<line x1='{lx:.1}' y1='{y:.1}' x2='{:.1}' y2='{y:.1}' stroke='{stroke}' stroke-width='{width}' stroke-dasharray='{dash}'/>\
<text x='{:.1}' y='{:.1}' font-size='11'>{text}</text>",
            lx + 24.0,
            lx + 30.0,
            y + 4.0
        );
    }
    let y = ly + 45.0;
    let _ = write!(
        s,
        "<rect x='{lx:.1}' y='{:.1}' width='24' height='9' fill='#eee' stroke='#ccc'/>\
<text x='{:.1}' y='{:.1}' font-size='11'>below the guard height: extrapolated from the slabs above</text>",
        y - 4.0,
        lx + 30.0,
        y + 4.0
    );
    s + "</svg>"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        assert_eq!(ticks(0.0, 24.0, 6), vec![0.0, 5.0, 10.0, 15.0, 20.0]);
        assert_eq!(ticks(0.0, 430.0, 6), vec![0.0, 100.0, 200.0, 300.0, 400.0]);
        let t = ticks(-14.5, 14.5, 6);
        assert_eq!(t, vec![-10.0, -5.0, 0.0, 5.0, 10.0]);
        assert_eq!(label(2.5, 0.5), "2.5");
        assert_eq!(label(-0.0, 5.0), "0");
        assert_eq!(round_below(108.0 * 1.2), 100.0);
        assert_eq!(round_below(7.3), 5.0);
        assert_eq!(round_below(2.0), 2.0);
    }

    #[test]
    fn the_ramp_shows_small_losses() {
        assert_eq!(ramp(0.0), RAMP[0].1);
        assert_eq!(ramp(1.0), RAMP[4].1);
        // A tenth missing is orange: far from the white of nothing missing.
        let c = ramp(0.1);
        assert!(c[2] < 100 && c[0] > 240, "{c:?}");
    }
}
