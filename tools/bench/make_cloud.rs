//! Writes a large synthetic point cloud for benchmarks: a binary little-endian PLY laid out as
//! Pix4D writes it (`float x, y, z; uchar red, green, blue`, 15 bytes per vertex).
//!
//! ```text
//! cargo run --release --example make-cloud -- OUT.ply N [SEED]
//! ```
//!
//! The scene is a stepped pyramid (nine 3 m tiers) standing on rough ground, in UTM-like
//! coordinates: x in 690 000 + [0, 100) m, y in 2 340 000 + [0, 100) m, z in [0, 30) m. Points
//! come from a seeded splitmix64 generator, so the same N and SEED always give the same bytes.
//! Records are produced in batches and streamed through a `BufWriter`: memory stays a few MiB
//! whatever N is. The file is written beside OUT under a temporary name and renamed when
//! complete, so an interrupted run never leaves a short file behind.
//!
//! Absolute coordinates are stored as f32, whose spacing is 0.0625 m at x ≈ 690 000 and 0.25 m at
//! y ≈ 2 340 000: coarse, but this file exists to measure read speed, not to be surveyed.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// Bytes per vertex record: three f32 and three u8.
const RECORD: usize = 15;
/// Records assembled in memory before each write.
const BATCH: usize = 64 * 1024;

/// Easting and northing of the scene's south-west corner.
const X0: f64 = 690_000.0;
const Y0: f64 = 2_340_000.0;
/// The scene is `SIZE` metres square.
const SIZE: f64 = 100.0;
/// Pyramid: centre, half-width of its base, tiers, tier height and inset per tier.
const CENTRE: f64 = 50.0;
const BASE_HALF: f64 = 40.0;
const TIERS: u32 = 9;
const TIER_HEIGHT: f64 = 3.0;
const TIER_INSET: f64 = BASE_HALF / (TIERS as f64 + 1.0);

/// splitmix64: tiny, fast, and good enough to scatter points.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

/// One vertex, relative to the scene's corner (x, y in [0, SIZE), z in [0, 30)).
struct Point {
    x: f64,
    y: f64,
    z: f64,
    rgb: [u8; 3],
}

/// Top of the tier the horizontal position (x, y) stands on; 0 on the ground around the pyramid.
fn surface_height(x: f64, y: f64) -> f64 {
    let d = (x - CENTRE).abs().max((y - CENTRE).abs());
    if d >= BASE_HALF {
        return 0.0;
    }
    let tier = (((BASE_HALF - d) / TIER_INSET) as u32 + 1).min(TIERS);
    f64::from(tier) * TIER_HEIGHT
}

/// A colour around `base`, varied by up to ±`spread` per channel.
fn tint(rng: &mut SplitMix64, base: [u8; 3], spread: i32) -> [u8; 3] {
    let jitter = rng.next_u64();
    let mut out = [0u8; 3];
    for (c, (o, b)) in out.iter_mut().zip(base).enumerate() {
        let j = ((jitter >> (16 * c)) & 0xffff) as i32 % (2 * spread + 1) - spread;
        *o = (i32::from(b) + j).clamp(0, 255) as u8;
    }
    out
}

/// Draws the next point: ground (about 30 %), tier tops (about 55 %) or tier risers (15 %).
fn next_point(rng: &mut SplitMix64) -> Point {
    let kind = rng.unit();
    if kind < 0.85 {
        // A height field: ground outside the pyramid, tier tops inside. Ground gets a little
        // roughness, dressed stone a few centimetres.
        let x = rng.range(0.0, SIZE);
        let y = rng.range(0.0, SIZE);
        let top = surface_height(x, y);
        if top == 0.0 {
            let z = rng.range(0.0, 0.4);
            Point {
                x,
                y,
                z,
                rgb: tint(rng, [112, 98, 64], 24),
            }
        } else {
            let z = (top - rng.range(0.0, 0.05)).max(0.0);
            Point {
                x,
                y,
                z,
                rgb: tint(rng, [196, 172, 128], 16),
            }
        }
    } else {
        // A vertical riser of tier k, on one of its four sides.
        let k = 1 + (rng.next_u64() % u64::from(TIERS)) as u32;
        let half = BASE_HALF - f64::from(k - 1) * TIER_INSET;
        let along = rng.range(-half, half);
        let (dx, dy) = match rng.next_u64() % 4 {
            0 => (-half, along),
            1 => (half, along),
            2 => (along, -half),
            _ => (along, half),
        };
        let z = rng.range(f64::from(k - 1) * TIER_HEIGHT, f64::from(k) * TIER_HEIGHT);
        // Keep strictly inside the scene's half-open ranges.
        let x = (CENTRE + dx).clamp(0.0, SIZE - 1e-3);
        let y = (CENTRE + dy).clamp(0.0, SIZE - 1e-3);
        Point {
            x,
            y,
            z,
            rgb: tint(rng, [168, 146, 108], 20),
        }
    }
}

fn header(n: u64, seed: u64) -> String {
    format!(
        "ply\nformat binary_little_endian 1.0\n\
         comment zedi make-cloud: stepped pyramid on ground, seed {seed}\n\
         element vertex {n}\n\
         property float x\nproperty float y\nproperty float z\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\n\
         end_header\n"
    )
}

/// Writes `n` points to `out`, streaming: at most one batch of records is held at a time.
fn write_cloud(out: impl Write, n: u64, seed: u64) -> std::io::Result<u64> {
    let mut w = BufWriter::with_capacity(1 << 20, out);
    let head = header(n, seed);
    w.write_all(head.as_bytes())?;
    let mut rng = SplitMix64(seed);
    let mut batch = Vec::with_capacity(BATCH * RECORD);
    let mut left = n;
    while left > 0 {
        let take = left.min(BATCH as u64);
        batch.clear();
        for _ in 0..take {
            let p = next_point(&mut rng);
            batch.extend_from_slice(&((X0 + p.x) as f32).to_le_bytes());
            batch.extend_from_slice(&((Y0 + p.y) as f32).to_le_bytes());
            batch.extend_from_slice(&(p.z as f32).to_le_bytes());
            batch.extend_from_slice(&p.rgb);
        }
        w.write_all(&batch)?;
        left -= take;
    }
    w.flush()?;
    Ok(head.len() as u64 + n * RECORD as u64)
}

/// `OUT.tmp-make-cloud` beside `out`.
fn temp_path(out: &Path) -> PathBuf {
    let mut name = out.file_name().unwrap_or_default().to_os_string();
    name.push(".tmp-make-cloud");
    out.with_file_name(name)
}

fn run(out: &Path, n: u64, seed: u64) -> Result<(), String> {
    let started = Instant::now();
    let tmp = temp_path(out);
    let file = File::create(&tmp).map_err(|e| format!("{}: {e}", tmp.display()))?;
    let written = write_cloud(&file, n, seed)
        .and_then(|b| file.sync_all().map(|()| b))
        .map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            format!("{}: {e}", tmp.display())
        })?;
    std::fs::rename(&tmp, out).map_err(|e| format!("{}: {e}", out.display()))?;
    let secs = started.elapsed().as_secs_f64();
    eprintln!(
        "make-cloud: wrote {n} points ({:.1} MB) to {} in {secs:.2} s",
        written as f64 / 1e6,
        out.display()
    );
    Ok(())
}

const USAGE: &str = "usage: make-cloud OUT.ply N [SEED]";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.iter().any(|a| a == "-h" || a == "--help") {
        println!("{USAGE}");
        return ExitCode::SUCCESS;
    }
    if !(2..=3).contains(&args.len()) {
        eprintln!("{USAGE}");
        return ExitCode::from(2);
    }
    let Ok(n) = args[1].parse::<u64>() else {
        eprintln!(
            "make-cloud: N must be a whole number, not '{}'\n{USAGE}",
            args[1]
        );
        return ExitCode::from(2);
    };
    let seed = match args.get(2).map(|s| s.parse::<u64>()) {
        None => 1,
        Some(Ok(s)) => s,
        Some(Err(_)) => {
            eprintln!(
                "make-cloud: SEED must be a whole number, not '{}'\n{USAGE}",
                args[2]
            );
            return ExitCode::from(2);
        }
    };
    match run(Path::new(&args[0]), n, seed) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("make-cloud: {e}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_stay_in_the_scene() {
        let mut rng = SplitMix64(7);
        for _ in 0..100_000 {
            let p = next_point(&mut rng);
            assert!((0.0..SIZE).contains(&p.x), "x {}", p.x);
            assert!((0.0..SIZE).contains(&p.y), "y {}", p.y);
            assert!((0.0..30.0).contains(&p.z), "z {}", p.z);
        }
    }

    #[test]
    fn output_is_deterministic_and_sized() {
        let mut a = Vec::new();
        let mut b = Vec::new();
        let len = write_cloud(&mut a, 1000, 3).unwrap();
        write_cloud(&mut b, 1000, 3).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.len() as u64, len);
        assert_eq!(len, header(1000, 3).len() as u64 + 15_000);
    }
}
