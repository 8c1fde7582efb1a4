//! The range of every numeric option, in one table that the command line and the survey
//! catalog both check against, and the one parser of memory sizes.
//!
//! A value outside its range is refused before any work, with one line that names the option
//! (or the catalog key) and the range. The ranges are wide enough for any survey in metres,
//! feet or millimetres; what they exclude cannot work (NaN, infinities, zero sizes) or would
//! make zedi allocate or compute without bound (a tolerance of 10¹² units, 20 000 threads). What
//! an allocation needs beyond that (the tile tables, the chunks in flight, the views of the
//! comparison) is checked against `--memory` where it is planned.

/// The allowed values of one numeric option.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// The catalog's key, `zedi run`'s option with `_` for `-` (`sor_k` is `--sor-k`).
    pub key: &'static str,
    /// Smallest value.
    pub min: f64,
    /// Whether `min` itself is excluded (the value must be above it).
    pub above_min: bool,
    /// Largest value.
    pub max: f64,
}

const fn closed(key: &'static str, min: f64, max: f64) -> Range {
    Range {
        key,
        min,
        above_min: false,
        max,
    }
}

const fn positive(key: &'static str, max: f64) -> Range {
    Range {
        key,
        min: 0.0,
        above_min: true,
        max,
    }
}

/// Worker threads.
pub const THREADS: Range = closed("threads", 1.0, 1024.0);
/// Points per chunk of the stream.
pub const CHUNK_POINTS: Range = closed("chunk_points", 1.0, 16_777_216.0);
/// Side of a cleaning tile.
pub const TILE: Range = positive("tile", 1e5);
/// Side of a voxel column.
pub const VOXEL: Range = positive("voxel", 1e6);
/// Tolerance outside the reference section.
pub const TOLERANCE: Range = closed("tolerance", 0.0, 1000.0);
/// Raster cell side of the slice integrator.
pub const CELL: Range = closed("cell", 1e-3, 100.0);
/// Slab thickness of the slice integrator.
pub const SLICE: Range = closed("slice", 1e-3, 100.0);
/// Closing radius, cells.
pub const CLOSING: Range = closed("closing", 0.0, 16.0);
/// Longest opening bridged by a chord.
pub const BRIDGE: Range = closed("bridge", 0.0, 1e4);
/// Neighbours of statistical outlier removal.
pub const SOR_K: Range = closed("sor_k", 1.0, 256.0);
/// Statistical outlier threshold ratio.
pub const SOR_STD_RATIO: Range = positive("sor_std_ratio", 100.0);
/// Largest distance of a ground-plane inlier.
pub const PLANE_DISTANCE: Range = positive("plane_distance", 1e4);
/// Largest angle of the ground's normal from the reference, degrees.
pub const PLANE_MAX_ANGLE: Range = closed("plane_max_angle", 0.0, 90.0);
/// Cluster distance.
pub const CLUSTER_DISTANCE: Range = positive("cluster_distance", 1e4);
/// Smallest cluster.
pub const MIN_CLUSTER_POINTS: Range = closed("min_cluster_points", 0.0, 4_294_967_295.0);
/// Margin around an automatic ROI.
pub const ROI_MARGIN: Range = closed("roi_margin", 0.0, 1e4);
/// Radius of radius-outlier removal.
pub const RADIUS: Range = positive("radius_outliers", 1e4);
/// Neighbours radius-outlier removal asks for.
pub const RADIUS_MIN: Range = closed("radius_outliers", 0.0, 1000.0);
/// Absolute height of a monument's base (the highest and lowest ground on Earth in
/// millimetres fit).
pub const BASE_Z: Range = closed("base_z", -1e7, 1e7);
/// Rotation of a monument's faces, degrees.
pub const YAW: Range = closed("yaw", -360.0, 360.0);
/// A coordinate of a monument's centre (any projected grid in feet or metres fits).
pub const CENTER: Range = closed("center", -1e9, 1e9);
/// Hough anchor spacing.
pub const DX: Range = positive("dx", 1e4);
/// Points a Hough line needs.
pub const MIN_VOTES: Range = closed("min_votes", 2.0, 1e9);
/// Most Hough lines.
pub const LINES: Range = closed("lines", 0.0, 1e5);
/// Points the Hough transform runs on.
pub const MAX_POINTS: Range = closed("max_points", 2.0, 1e8);
/// Top fraction searched for the spire's flanks.
pub const APEX_BAND: Range = Range {
    key: "apex_band",
    min: 0.0,
    above_min: true,
    max: 1.0,
};
/// Pixel of the Hough silhouette.
pub const PIXEL: Range = closed("pixel", 1e-4, 100.0);
/// Points of a synthetic scene.
pub const POINTS: Range = closed("points", 1.0, 1e9);
/// Monuments of a synthetic mosaic.
pub const SITES: Range = closed("sites", 1.0, 1000.0);
/// Distance between the monuments of a synthetic mosaic.
pub const SPACING: Range = positive("spacing", 1e5);
/// LAS/LAZ output scale.
pub const LAS_SCALE: Range = closed("las_scale", 1e-9, 1e3);

/// Smallest `--memory`.
pub const MEMORY_MIN: u64 = 1 << 20;
/// Largest `--memory` (1 PiB).
pub const MEMORY_MAX: u64 = 1 << 50;
/// The chunks in flight of commands without `--memory` stay within this.
pub const DEFAULT_MEMORY: u64 = 1 << 30;

impl Range {
    /// `--sor-k` for `sor_k`.
    pub fn option(&self) -> String {
        format!("--{}", self.key.replace('_', "-"))
    }

    /// Whether `v` is allowed.
    pub fn holds(&self, v: f64) -> bool {
        let low = if self.above_min {
            v > self.min
        } else {
            v >= self.min
        };
        v.is_finite() && low && v <= self.max
    }

    /// What is allowed, in words: `a number from 1 to 256`.
    pub fn allowed(&self) -> String {
        if self.above_min {
            format!(
                "a number above {} and at most {}",
                num(self.min),
                num(self.max)
            )
        } else {
            format!("a number from {} to {}", num(self.min), num(self.max))
        }
    }

    /// `v` if allowed, else `NAME must be a number from … to …, not V`, naming the value by
    /// `name` (an option or a catalog key).
    pub fn check(&self, name: &str, v: f64) -> std::result::Result<f64, String> {
        if self.holds(v) {
            Ok(v)
        } else {
            Err(format!("{name} must be {}, not {}", self.allowed(), num(v)))
        }
    }

    /// [`Range::check`] naming the command-line option.
    pub fn check_option(&self, v: f64) -> std::result::Result<f64, String> {
        self.check(&self.option(), v)
    }
}

/// A number as a user would write it: `1e12`, `20000`, `5e-4`, `0.17`, not `1000000000000`.
pub fn num(v: f64) -> String {
    let a = v.abs();
    if !a.is_finite() || a == 0.0 {
        return format!("{v}");
    }
    let power_of_ten = a.log10().round();
    if a >= 1e4 && 10f64.powf(power_of_ten) == a {
        format!("{}1e{power_of_ten}", if v < 0.0 { "-" } else { "" })
    } else if v.fract() == 0.0 && a < 1e15 {
        format!("{v}")
    } else if !(1e-3..1e6).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// The bytes of a memory size: `256M`, `1G`, `512k`, `2T` (binary units), or bytes; from
/// [`MEMORY_MIN`] to [`MEMORY_MAX`]. The error says what is wrong with `s`, naming `--memory`.
pub fn memory_bytes(s: &str) -> std::result::Result<u64, String> {
    let t = s.trim();
    let (num, mult) = match t.char_indices().last() {
        Some((i, 'k' | 'K')) => (&t[..i], 1u64 << 10),
        Some((i, 'm' | 'M')) => (&t[..i], 1 << 20),
        Some((i, 'g' | 'G')) => (&t[..i], 1 << 30),
        Some((i, 't' | 'T')) => (&t[..i], 1 << 40),
        _ => (t, 1),
    };
    let v: Option<f64> = num.trim().parse().ok();
    match v {
        Some(v) if v.is_finite() && v > 0.0 => {
            let bytes = v * mult as f64;
            if bytes < MEMORY_MIN as f64 || bytes > MEMORY_MAX as f64 {
                Err(format!(
                    "--memory '{s}': must be from {} to {}",
                    size(MEMORY_MIN),
                    size(MEMORY_MAX)
                ))
            } else {
                Ok(bytes as u64)
            }
        }
        _ => Err(format!(
            "--memory '{s}': expected a size such as 256M or 1G"
        )),
    }
}

/// A byte count in the largest binary unit that keeps it at least 1: `1.5 GiB`, `64 MiB`.
pub fn size(bytes: u64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = bytes as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < units.len() {
        v /= 1024.0;
        u += 1;
    }
    let text = format!("{v:.1}");
    format!("{} {}", text.strip_suffix(".0").unwrap_or(&text), units[u])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_refuse_what_cannot_work() {
        for v in [f64::NAN, f64::INFINITY, -1.0, 1e12] {
            assert!(!TOLERANCE.holds(v), "{v}");
        }
        assert!(TOLERANCE.holds(0.0) && !TILE.holds(0.0) && TILE.holds(1e-9));
        assert_eq!(
            TOLERANCE.check_option(1e12).unwrap_err(),
            "--tolerance must be a number from 0 to 1000, not 1e12"
        );
        assert_eq!(
            SOR_K.check("sor_k", 0.0).unwrap_err(),
            "sor_k must be a number from 1 to 256, not 0"
        );
        assert_eq!(MIN_CLUSTER_POINTS.option(), "--min-cluster-points");
    }

    #[test]
    fn memory_sizes_parse_in_binary_units() {
        assert_eq!(memory_bytes("256M"), Ok(256 << 20));
        assert_eq!(memory_bytes(" 1.5g"), Ok(3 << 29));
        assert_eq!(memory_bytes("2T"), Ok(2 << 40));
        assert_eq!(memory_bytes("1048576"), Ok(1 << 20));
        assert!(memory_bytes("lots")
            .unwrap_err()
            .contains("expected a size"));
        assert!(memory_bytes("nanG").is_err());
        assert!(memory_bytes("1k").unwrap_err().contains("from 1 MiB"));
        assert!(memory_bytes("1e30G").unwrap_err().contains("to 1 PiB"));
        assert_eq!(size(64 << 20), "64 MiB");
        assert_eq!(size(3 << 29), "1.5 GiB");
        assert_eq!(num(100000.0), "1e5");
        assert_eq!(num(20000.0), "20000");
        assert_eq!(num(-1e7), "-1e7");
        assert_eq!(num(0.0005), "5e-4");
        assert_eq!(num(0.17), "0.17");
    }
}
