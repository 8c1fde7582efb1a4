//! Writes the small sample clouds committed under `tests/data/` (seeded, so reruns give the same
//! bytes): `cargo run --example gen-fixtures -- tests/data`.
//!
//! `sample.ply` is a toy survey of a stepped pagoda in UTM zone 46N coordinates (Bagan): three
//! square terraces, a bell and a spire over tilted ground, double x/y/z and uchar colour, as a
//! binary little-endian PLY of 3000 points (≈ 80 KB). It is the built-in example of the README.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

/// SplitMix64: a tiny, well-mixed, seeded generator (no dependency needed for fixtures).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

const CENTRE: [f64; 3] = [690_512.0, 2_340_256.0, 48.0];

/// A point on the pagoda's surface (relative to its base centre) and its colour.
fn pagoda_point(r: &mut Rng) -> ([f64; 3], [u8; 3]) {
    // Terraces: (half width, bottom, top); then a cone from 9 m to 18 m.
    const TIERS: [(f64, f64, f64); 3] = [(9.0, 0.0, 3.0), (7.0, 3.0, 6.0), (5.0, 6.0, 9.0)];
    let k = (r.next() * 4.0) as usize;
    if k < 3 {
        let (h, z0, z1) = TIERS[k];
        // A side wall or the top of the terrace.
        let u = 2.0 * r.next() - 1.0;
        if r.next() < 0.7 {
            let side = (r.next() * 4.0) as usize;
            let z = z0 + (z1 - z0) * r.next();
            let p = match side {
                0 => [h, u * h, z],
                1 => [-h, u * h, z],
                2 => [u * h, h, z],
                _ => [u * h, -h, z],
            };
            (p, [196, 150, 110])
        } else {
            let v = 2.0 * r.next() - 1.0;
            ([u * h, v * h, z1], [180, 140, 100])
        }
    } else {
        let t = r.next();
        let z = 9.0 + 9.0 * t;
        let radius = 4.0 * (1.0 - t);
        let a = std::f64::consts::TAU * r.next();
        ([radius * a.cos(), radius * a.sin(), z], [220, 190, 90])
    }
}

fn write_sample(path: &Path) -> std::io::Result<()> {
    let n = 3000;
    let mut r = Rng(7);
    let mut w = BufWriter::new(File::create(path)?);
    write!(
        w,
        "ply\nformat binary_little_endian 1.0\ncomment zedi sample: a stepped pagoda on tilted ground, UTM 46N\nelement vertex {n}\n\
         property double x\nproperty double y\nproperty double z\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n"
    )?;
    for i in 0..n {
        let noise = |r: &mut Rng| 0.02 * (r.next() + r.next() + r.next() - 1.5);
        let (p, c) = if i % 3 == 0 {
            // Ground around the monument, tilted 2° along x.
            let x = 60.0 * r.next() - 30.0;
            let y = 60.0 * r.next() - 30.0;
            ([x, y, x * 0.035], [120, 110, 80])
        } else {
            pagoda_point(&mut r)
        };
        for (a, v) in p.iter().enumerate() {
            w.write_all(&(CENTRE[a] + v + noise(&mut r)).to_le_bytes())?;
        }
        w.write_all(&c)?;
    }
    w.flush()
}

fn main() {
    let dir = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "tests/data".into());
    let path = Path::new(&dir).join("sample.ply");
    if let Err(e) = write_sample(&path) {
        eprintln!("gen-fixtures: {}: {e}", path.display());
        std::process::exit(1);
    }
    println!("wrote {}", path.display());
}
