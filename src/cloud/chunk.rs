//! `PointChunk`: a run of consecutive points of one source, column by column.
//!
//! ```text
//! origin: [f64; 3]            one per source, chosen when the file is opened
//! x: [f32; n]  ─┐
//! y: [f32; n]   ├ coordinates relative to `origin`
//! z: [f32; n]  ─┘
//! rgb: [[u16; 3]; n] or []    16-bit full range (an 8-bit value v is stored as v * 257)
//! intensity: [u16; n] or []
//! classification: [u8; n] or []
//! las: [u8; n × las_record_len] or []   the source's LAS point records, when asked for
//! ```
//!
//! Why f32 relative to an origin: kernels read one to three columns, and f32 halves the bytes in
//! flight (the memory bound is chunk size × buffers). An absolute f32 at UTM magnitudes
//! (x ≈ 690 000 m) has a spacing of 0.06 m, far too coarse; relative to an origin within a few
//! kilometres it is finer than 0.5 mm, below any survey's noise. Sums and moments are kept in f64
//! by the stages that compute them. The origin is a multiple of 1024 m, so that a float input
//! coordinate is represented exactly.

/// Consecutive points of one source in structure-of-arrays form.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointChunk {
    /// Position of this chunk in the stream (0, 1, 2, …): chunks are delivered in this order.
    pub seq: u64,
    /// Index in the file of the record this chunk starts at.
    pub first_record: u64,
    /// Records of the file this chunk covers (points plus any dropped non-finite ones).
    pub records: u64,
    /// The source's origin: absolute coordinate = origin + relative coordinate.
    pub origin: [f64; 3],
    /// x relative to `origin[0]`, metres or the file's own units.
    pub x: Vec<f32>,
    /// y relative to `origin[1]`.
    pub y: Vec<f32>,
    /// z relative to `origin[2]`.
    pub z: Vec<f32>,
    /// Colour, empty when the source has none or it was not asked for.
    pub rgb: Vec<[u16; 3]>,
    /// Intensity, empty when absent.
    pub intensity: Vec<u16>,
    /// Classification (ASPRS classes for LAS), empty when absent.
    pub classification: Vec<u8>,
    /// The source's own LAS point records (uncompressed, `las_record_len` bytes each, extra bytes
    /// included), when [`Columns::las_records`](crate::cloud::Columns) was asked for and the
    /// source is LAS or LAZ: a LAS writer copies every field from them. Empty otherwise.
    pub las: Vec<u8>,
    /// Bytes per record in `las` (0 when `las` is empty).
    pub las_record_len: usize,
}

impl PointChunk {
    /// Number of points held.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when the chunk holds no point.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Empties every column but keeps its allocation, so a recycled buffer costs nothing.
    pub fn clear(&mut self) {
        self.x.clear();
        self.y.clear();
        self.z.clear();
        self.rgb.clear();
        self.intensity.clear();
        self.classification.clear();
        self.las.clear();
        self.records = 0;
    }

    /// The absolute coordinates of point `i`.
    pub fn absolute(&self, i: usize) -> [f64; 3] {
        [
            self.origin[0] + f64::from(self.x[i]),
            self.origin[1] + f64::from(self.y[i]),
            self.origin[2] + f64::from(self.z[i]),
        ]
    }

    /// Appends one point given in absolute coordinates (used by the text readers and tests).
    pub fn push_absolute(&mut self, p: [f64; 3]) {
        self.x.push((p[0] - self.origin[0]) as f32);
        self.y.push((p[1] - self.origin[1]) as f32);
        self.z.push((p[2] - self.origin[2]) as f32);
    }

    /// Removes the points with a NaN or infinite coordinate, keeping the order of the rest, and
    /// returns the index within the chunk of the first one removed (if any) and how many were.
    ///
    /// A coordinate too large for f32 relative to the origin became infinite when decoded, so it
    /// is caught here too.
    pub fn drop_nonfinite(&mut self) -> Option<(usize, usize)> {
        // Almost every chunk is all finite: a branch-free scan of each column decides that at
        // memory speed; only a chunk that has a bad point pays for finding and removing it.
        if all_finite(&self.x) && all_finite(&self.y) && all_finite(&self.z) {
            return None;
        }
        let bad =
            |i: usize| !(self.x[i].is_finite() && self.y[i].is_finite() && self.z[i].is_finite());
        let first = (0..self.len()).find(|&i| bad(i))?;
        let n = self.len();
        let mut keep = vec![true; n];
        let mut removed = 0;
        for (i, k) in keep.iter_mut().enumerate().skip(first) {
            if bad(i) {
                *k = false;
                removed += 1;
            }
        }
        self.retain(&keep);
        Some((first, removed))
    }

    /// Keeps point `i` where `keep[i]` (one flag per point), in order, in every column held.
    pub fn retain(&mut self, keep: &[bool]) {
        retain(&mut self.x, keep);
        retain(&mut self.y, keep);
        retain(&mut self.z, keep);
        retain(&mut self.rgb, keep);
        retain(&mut self.intensity, keep);
        retain(&mut self.classification, keep);
        if self.las_record_len > 0 && !self.las.is_empty() {
            let len = self.las_record_len;
            let mut k = 0;
            for (i, &keep) in keep.iter().enumerate() {
                if keep {
                    self.las.copy_within(i * len..(i + 1) * len, k * len);
                    k += 1;
                }
            }
            self.las.truncate(k * len);
        }
    }
}

/// True when no value is NaN or infinite. Eight independent lanes without early exit, so the
/// loop vectorises.
fn all_finite(v: &[f32]) -> bool {
    let mut bad = [false; 8];
    let mut blocks = v.chunks_exact(8);
    for b in &mut blocks {
        for l in 0..8 {
            bad[l] |= !b[l].is_finite();
        }
    }
    !(bad.iter().any(|&b| b) || blocks.remainder().iter().any(|v| !v.is_finite()))
}

/// Reserves room for exactly `n` more points in the columns asked for, so a chunk's buffers
/// never grow past the configured chunk size (plain `reserve` may double them).
pub fn reserve(chunk: &mut PointChunk, n: usize, columns: crate::cloud::Columns) {
    chunk.x.reserve_exact(n);
    chunk.y.reserve_exact(n);
    chunk.z.reserve_exact(n);
    if columns.rgb {
        chunk.rgb.reserve_exact(n);
    }
    if columns.intensity {
        chunk.intensity.reserve_exact(n);
    }
    if columns.classification {
        chunk.classification.reserve_exact(n);
    }
}

impl PointChunk {
    /// The LAS record of point `i`, if the chunk carries records.
    pub fn las_record(&self, i: usize) -> Option<&[u8]> {
        let len = self.las_record_len;
        (len > 0).then(|| self.las.get(i * len..(i + 1) * len))?
    }
}

/// Keeps `v[i]` where `keep[i]`; a column that is empty (absent) stays empty.
fn retain<T: Copy>(v: &mut Vec<T>, keep: &[bool]) {
    if v.is_empty() {
        return;
    }
    let mut j = 0;
    for i in 0..v.len() {
        if keep[i] {
            v[j] = v[i];
            j += 1;
        }
    }
    v.truncate(j);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drop_nonfinite_keeps_order_and_columns_aligned() {
        let mut c = PointChunk {
            x: vec![1.0, f32::NAN, 3.0, 4.0, f32::INFINITY],
            y: vec![1.0, 2.0, f32::NEG_INFINITY, 4.0, 5.0],
            z: vec![1.0, 2.0, 3.0, 4.0, 5.0],
            rgb: vec![[1, 1, 1], [2, 2, 2], [3, 3, 3], [4, 4, 4], [5, 5, 5]],
            ..Default::default()
        };
        assert_eq!(c.drop_nonfinite(), Some((1, 3)));
        assert_eq!(c.x, vec![1.0, 4.0]);
        assert_eq!(c.rgb, vec![[1, 1, 1], [4, 4, 4]]);
        assert!(c.intensity.is_empty());
        assert_eq!(c.drop_nonfinite(), None);
    }

    #[test]
    fn absolute_adds_origin() {
        let mut c = PointChunk {
            origin: [690_176.0, 2_339_840.0, 0.0],
            ..Default::default()
        };
        c.push_absolute([690_200.25, 2_340_000.5, 12.125]);
        assert_eq!(c.absolute(0), [690_200.25, 2_340_000.5, 12.125]);
    }
}
