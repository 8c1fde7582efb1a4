//! Spires that are not the synthetic pagoda's, through `zedi::hough::hough`: the apex's error on
//! a cone, a square pyramid, a cone with ledge rings, a cone seen from one side (±72°), a cone
//! leaning 1° or 3°, each intact and broken at 70 % of its height, on a 15 m drum; 2 cm noise
//! across the surface (SIGMA=0.04 for 4 cm) at DENSITY points per m² (the default scene's spire
//! holds ≈ 166).
//!
//!   cargo run --release --example apex-shapes -- [SHAPE ...]    (default: all shapes)
//!   SEEDS=8 DENSITY=166 SIGMA=0.02 cargo run --release --example apex-shapes
//!
//! Prints one line per run: the apex's distance from the truth (cm), its parts, the height's
//! error (%), the flank lines used and the lowest height they reached.
use std::f64::consts::{PI, TAU};

use zedi::hough::{hough, HoughParams};

/// xorshift64 and Box–Muller: deterministic per seed.
struct Rng(u64);

impl Rng {
    fn u(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn n(&mut self) -> f64 {
        let (a, b) = (self.u().max(1e-300), self.u());
        (-2.0 * a.ln()).sqrt() * (TAU * b).cos()
    }
}

const C: [f64; 2] = [100.0, 200.0];
const APEX: f64 = 24.0;
const FOOT: f64 = 15.0;
const R0: f64 = 1.25;
const SHAPES: [&str; 6] = ["cone", "pyramid", "rings", "onesided", "lean1", "lean3"];

/// The cloud of `shape` (broken at `cut`, or intact for infinity) and its true apex.
fn cloud(shape: &str, density: f64, sigma: f64, seed: u64, cut: f64) -> (Vec<[f64; 3]>, [f64; 3]) {
    let mut g = Rng(seed * 2654435761 + 12345);
    let lean = shape
        .strip_prefix("lean")
        .map_or(0.0, |d| d.parse::<f64>().unwrap_or(0.0).to_radians());
    let onesided = shape == "onesided";
    let visible = |phi: f64| !onesided || phi.cos() > 0.3;
    let mut pts: Vec<[f64; 3]> = Vec::new();
    let mut push = |g: &mut Rng, p: [f64; 3], nrm: [f64; 3]| {
        let e = g.n() * sigma;
        pts.push([p[0] + e * nrm[0], p[1] + e * nrm[1], p[2] + e * nrm[2]]);
    };
    // The drum: a cylinder r = 3 up to the spire's foot, and the ring on top out to it.
    for _ in 0..(TAU * 3.0 * FOOT * density * 0.3) as usize {
        let (phi, z) = (g.u() * TAU, g.u() * FOOT);
        if visible(phi) {
            push(
                &mut g,
                [C[0] + 3.0 * phi.cos(), C[1] + 3.0 * phi.sin(), z],
                [phi.cos(), phi.sin(), 0.0],
            );
        }
    }
    for _ in 0..(PI * (9.0 - R0 * R0) * density) as usize {
        let phi = g.u() * TAU;
        let r = (R0 * R0 + g.u() * (9.0 - R0 * R0)).sqrt();
        if visible(phi) {
            push(
                &mut g,
                [C[0] + r * phi.cos(), C[1] + r * phi.sin(), FOOT],
                [0.0, 0.0, 1.0],
            );
        }
    }
    // The spire, uniform over its surface (density ∝ radius along the height).
    let h = APEX - FOOT;
    let k = R0 / h;
    let lateral = PI * R0 * (R0 * R0 + h * h).sqrt();
    let n = (lateral * density * if shape == "pyramid" { 4.0 / PI } else { 1.0 }) as usize;
    for _ in 0..n {
        let z = APEX - g.u().sqrt() * h;
        let phi = g.u() * TAU;
        if z > cut || !visible(phi) {
            continue;
        }
        let (x, y, nrm) = if shape == "pyramid" {
            let a = k * (APEX - z);
            let t = g.u() * 2.0 - 1.0;
            match (g.u() * 4.0) as usize {
                0 => (a, t * a, [1.0, 0.0, k]),
                1 => (-a, t * a, [-1.0, 0.0, k]),
                2 => (t * a, a, [0.0, 1.0, k]),
                _ => (t * a, -a, [0.0, -1.0, k]),
            }
        } else {
            let r = k * (APEX - z);
            (r * phi.cos(), r * phi.sin(), [phi.cos(), phi.sin(), k])
        };
        let nn = (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]).sqrt();
        let off = (z - FOOT) * lean.tan();
        push(&mut g, [C[0] + x + off, C[1] + y, z], nrm.map(|c| c / nn));
    }
    // Ledges 8 cm deep, 10 cm tall every 1.5 m up the spire.
    if shape == "rings" {
        for zr in [16.5, 18.0, 19.5, 21.0] {
            if zr > cut {
                continue;
            }
            let r = k * (APEX - zr);
            for _ in 0..(TAU * r * 0.18 * density) as usize {
                let phi = g.u() * TAU;
                let (rr, z, nrm) = if g.u() < 0.45 {
                    (r + 0.08 * g.u(), zr, [0.0, 0.0, 1.0])
                } else {
                    (r + 0.08, zr - 0.1 * g.u(), [phi.cos(), phi.sin(), 0.0])
                };
                push(
                    &mut g,
                    [C[0] + rr * phi.cos(), C[1] + rr * phi.sin(), z],
                    nrm,
                );
            }
        }
    }
    // The fracture surface: a disc at the break.
    if cut < APEX {
        let r = k * (APEX - cut);
        for _ in 0..(PI * r * r * density) as usize {
            let phi = g.u() * TAU;
            let rr = r * g.u().sqrt();
            let off = (cut - FOOT) * lean.tan();
            push(
                &mut g,
                [C[0] + off + rr * phi.cos(), C[1] + rr * phi.sin(), cut],
                [0.0, 0.0, 1.0],
            );
        }
    }
    (pts, [C[0] + h * lean.tan(), C[1], APEX])
}

fn env(name: &str, default: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let shapes: Vec<&str> = if args.is_empty() {
        SHAPES.to_vec()
    } else {
        args.iter().map(String::as_str).collect()
    };
    let (seeds, density, sigma) = (
        env("SEEDS", 4.0) as u64,
        env("DENSITY", 166.0),
        env("SIGMA", 0.02),
    );
    println!("shape     state   seed  apex(cm)  dx(cm)  dy(cm)  dz(cm) height(%) lines lowest(m)");
    for shape in shapes {
        for (state, cut) in [("intact", f64::INFINITY), ("broken", 0.7 * APEX)] {
            for seed in 1..=seeds {
                let (pts, truth) = cloud(shape, density, sigma, seed, cut);
                let params = HoughParams {
                    base_z: Some(0.0),
                    ..HoughParams::default()
                };
                let head = format!("{shape:9} {state:7} {seed:4}");
                match hough(&pts, &params) {
                    Err(e) => println!("{head}  error: {e}"),
                    Ok(r) => match r.apex {
                        None => println!("{head}  no apex: {}", r.notes.join("; ")),
                        Some(p) => {
                            let d: Vec<f64> = (0..3).map(|k| (p[k] - truth[k]) * 100.0).collect();
                            let lowest = r
                                .apex_lines
                                .iter()
                                .map(|l| l.ends[0][2].min(l.ends[1][2]))
                                .fold(f64::INFINITY, f64::min);
                            println!(
                                "{head} {:9.1} {:+7.1} {:+7.1} {:+7.1} {:+9.2} {:5} {:9.1}",
                                (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt(),
                                d[0],
                                d[1],
                                d[2],
                                (p[2] - APEX) / APEX * 100.0,
                                r.apex_lines.len(),
                                lowest
                            );
                        }
                    },
                }
            }
        }
    }
}
