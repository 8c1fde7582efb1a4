//! The elevation-drawing form of a profile: a dark silhouette on a light background, one width per
//! pixel row (how the published method gets the pre-earthquake volume from a standardised 2D
//! image), and the renderer that draws such a drawing from a profile.

use std::path::Path;

use serde::Deserialize;

use super::{Profile, Shape, Tier};
use crate::error::{Error, Result};

/// `[image]` in a profile file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ImageSpec {
    /// The PNG, relative to the profile file.
    path: String,
    /// Real height of the silhouette's top row above its bottom row, metres.
    height_m: f64,
    /// Shapes by height: each section applies up to its `to_m`.
    sections: Vec<Section>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Section {
    to_m: f64,
    shape: Shape,
}

/// A pixel is part of the silhouette when its luminance is below this (of 255).
const DARK: u8 = 128;

/// Turns the drawing into tiers: each run of pixel rows of equal width becomes a prism whose
/// width is the row's silhouette extent (leftmost to rightmost dark pixel) times the scale
/// `height_m / silhouette rows`.
pub(super) fn tiers_from_image(spec: &ImageSpec, profile: &Path, dir: &Path) -> Result<Vec<Tier>> {
    let path = dir.join(&spec.path);
    if !(spec.height_m.is_finite() && spec.height_m > 0.0) {
        return Err(Error::malformed(
            profile,
            format!("[image] height_m must be positive, not {}", spec.height_m),
        ));
    }
    if spec.sections.is_empty() {
        return Err(Error::malformed(
            profile,
            "[image] needs at least one section",
        ));
    }
    let mut last = 0.0;
    for s in &spec.sections {
        if s.to_m.partial_cmp(&last) != Some(std::cmp::Ordering::Greater) {
            return Err(Error::malformed(
                profile,
                format!("[image] sections must rise: to_m = {} after {last}", s.to_m),
            ));
        }
        last = s.to_m;
    }
    if last < spec.height_m - 1e-9 {
        return Err(Error::malformed(
            profile,
            format!(
                "[image] sections end at {last} m, below the drawing's height {} m",
                spec.height_m
            ),
        ));
    }
    let rows = silhouette_rows(&path)?;
    let top = rows.iter().position(Option::is_some);
    let bottom = rows.iter().rposition(Option::is_some);
    let (Some(top), Some(bottom)) = (top, bottom) else {
        return Err(Error::malformed(
            &path,
            "the elevation image has no dark silhouette",
        ));
    };
    let n = bottom - top + 1;
    let scale = spec.height_m / n as f64;
    let mut tiers: Vec<Tier> = Vec::new();
    for (k, row) in (top..=bottom).rev().enumerate() {
        let z0 = k as f64 * scale;
        let z1 = (k + 1) as f64 * scale;
        let width = rows[row].unwrap_or(0) as f64 * scale;
        let mid = (z0 + z1) / 2.0;
        let shape = spec
            .sections
            .iter()
            .find(|s| mid <= s.to_m)
            .map_or(Shape::Square, |s| s.shape);
        match tiers.last_mut() {
            Some(t) if t.shape == shape && t.width_top_m == width && t.width_bottom_m == width => {
                t.to_m = z1
            }
            _ => tiers.push(Tier {
                shape,
                from_m: z0,
                to_m: z1,
                width_bottom_m: width,
                width_top_m: width,
            }),
        }
    }
    Ok(tiers)
}

/// Largest decoded size of an interlaced drawing, bytes.
const MAX_INTERLACED_BYTES: usize = 1 << 28;

/// Largest side of an elevation drawing, pixels.
pub(super) const MAX_SIDE: u32 = 1 << 16;

/// The silhouette's extent (leftmost to rightmost dark pixel, inclusive) in every pixel row of
/// a PNG, top to bottom. Rows are decoded one at a time: memory is a row's, not the image's
/// (a 200 KB 1-bit PNG may hold 30 000 × 30 000 pixels).
fn silhouette_rows(path: &Path) -> Result<Vec<Option<usize>>> {
    crate::io::guard::note_input(path);
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let bad = |e: png::DecodingError| Error::malformed(path, format!("bad PNG: {e}"));
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    decoder.set_transformations(png::Transformations::normalize_to_color8());
    let mut reader = decoder.read_info().map_err(bad)?;
    let (w, h) = (reader.info().width, reader.info().height);
    if w > MAX_SIDE || h > MAX_SIDE {
        return Err(Error::malformed(
            path,
            format!("the drawing is {w} × {h} pixels; at most {MAX_SIDE} a side"),
        ));
    }
    let (color, _) = reader.output_color_type();
    let channels = color.samples();
    let w = w as usize;
    let dark = |px: &[u8]| {
        let l = match channels {
            1 | 2 => f32::from(px[0]),
            _ => 0.299 * f32::from(px[0]) + 0.587 * f32::from(px[1]) + 0.114 * f32::from(px[2]),
        };
        // Transparent pixels are background.
        let alpha = if channels == 2 || channels == 4 {
            px[channels - 1]
        } else {
            255
        };
        alpha >= 128 && (l as u8) < DARK
    };
    let extent = |row: &[u8]| {
        let first = row.chunks(channels).take(w).position(dark)?;
        let last = row.chunks(channels).take(w).rposition(dark)?;
        Some(last - first + 1)
    };
    let mut rows = Vec::with_capacity(h as usize);
    if reader.info().interlaced {
        // Interlaced rows come in passes: the whole frame is decoded, within a bound.
        let size = reader
            .output_buffer_size()
            .filter(|s| *s <= MAX_INTERLACED_BYTES)
            .ok_or_else(|| {
                Error::malformed(
                    path,
                    format!(
                        "an interlaced drawing of {w} × {h} pixels is over {} decoded; save it without interlacing",
                        crate::limits::size(MAX_INTERLACED_BYTES as u64)
                    ),
                )
            })?;
        let mut buf = vec![0; size];
        let info = reader.next_frame(&mut buf).map_err(bad)?;
        rows.extend(buf.chunks(info.line_size).take(h as usize).map(extent));
    } else {
        while let Some(row) = reader.next_row().map_err(bad)? {
            rows.push(extent(row.data()));
        }
    }
    Ok(rows)
}

/// Draws the profile as a standardised elevation drawing: an 8-bit grey PNG, black silhouette on
/// white, `px_per_m` pixels per metre, a margin of `margin` pixels. Every silhouette row is the
/// section width at the row's mid-height (at least one pixel where the monument exists), so
/// reading the drawing back gives the profile's volume to within the pixel size.
pub fn render_elevation(profile: &Profile, px_per_m: f64, margin: usize) -> Vec<u8> {
    let rows = (profile.height() * px_per_m).round().max(1.0) as usize;
    let dz = profile.height() / rows as f64;
    let inner = (profile.max_width() * px_per_m).ceil() as usize + 1;
    let (w, h) = (inner + 2 * margin, rows + 2 * margin);
    let mut img = vec![255u8; w * h];
    for j in 0..rows {
        let z = profile.height() - (j as f64 + 0.5) * dz;
        let Some((_, width)) = profile.section_at(z) else {
            continue;
        };
        if width <= 0.0 {
            continue;
        }
        // Width in pixels at the drawing's own scale (height / rows), at least one pixel.
        let px = ((width / dz).round() as usize).clamp(1, inner);
        let left = margin + (inner - px) / 2;
        img[(margin + j) * w + left..(margin + j) * w + left + px].fill(0);
    }
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w as u32, h as u32);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc
            .write_header()
            .expect("invariant: writing to memory cannot fail");
        writer
            .write_image_data(&img)
            .expect("invariant: the buffer has the declared size");
    }
    out
}
