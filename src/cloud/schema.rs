//! What a cloud carries besides x, y, z, and what a consumer asks the reader to decode.

/// How the source stores its coordinates; writers use it to keep precision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CoordKind {
    /// 32-bit floats (most PLY files from photogrammetry).
    F32,
    /// 64-bit floats.
    F64,
    /// Scaled integers, as in LAS: value = integer × scale + offset.
    Scaled {
        /// Scale per axis.
        scale: [f64; 3],
        /// Offset per axis.
        offset: [f64; 3],
    },
    /// Decimal text (XYZ, ASCII PLY): `decimals` is the most digits seen after the point in the
    /// first lines, which the text writer reproduces.
    Text {
        /// Decimal digits after the point.
        decimals: u8,
    },
}

impl CoordKind {
    /// `v` (a coordinate on `axis` recovered from a chunk) rounded to what the source can hold:
    /// the LAS grid, the float it was read from, or the decimals of the text. Removes the last-bit
    /// noise of the f32-relative representation from reported values such as bounds.
    pub fn canonical(self, v: f64, axis: usize) -> f64 {
        match self {
            CoordKind::F32 => f64::from(v as f32),
            CoordKind::F64 => v,
            CoordKind::Scaled { scale, offset } if scale[axis] > 0.0 => {
                // Round to the decimals of the scale too, so 0.01 prints as 406.26, not 406.2600…01.
                let q = ((v - offset[axis]) / scale[axis]).round() * scale[axis] + offset[axis];
                let d = (-scale[axis].log10()).ceil().clamp(0.0, 15.0) as i32;
                let m = 10f64.powi(d);
                (q * m).round() / m
            }
            CoordKind::Scaled { .. } => v,
            // Text decimals are only sniffed from the first lines: rounding to them could cut
            // digits that later lines have.
            CoordKind::Text { .. } => v,
        }
    }
}

/// The optional columns a source has, and how its coordinates are stored.
#[derive(Debug, Clone, PartialEq)]
pub struct Schema {
    /// Colour bit depth, if the source has colour: 8 or 16.
    pub rgb_bits: Option<u8>,
    /// The source has an intensity column.
    pub intensity: bool,
    /// The source has a classification column.
    pub classification: bool,
    /// How coordinates are stored.
    pub coords: CoordKind,
}

/// Which optional columns a consumer wants decoded. Asking for fewer makes reading faster and the
/// chunks smaller; a column the source lacks stays empty whatever is asked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Columns {
    /// Decode colour.
    pub rgb: bool,
    /// Decode intensity.
    pub intensity: bool,
    /// Decode classification.
    pub classification: bool,
    /// Carry the source's raw LAS point records (LAS and LAZ sources only; see
    /// [`PointChunk::las`](crate::cloud::PointChunk)), for writers that keep every field.
    pub las_records: bool,
}

impl Columns {
    /// Only x, y, z.
    pub const XYZ: Columns = Columns {
        rgb: false,
        intensity: false,
        classification: false,
        las_records: false,
    };
    /// Every column the source has.
    pub const ALL: Columns = Columns {
        rgb: true,
        intensity: true,
        classification: true,
        las_records: false,
    };

    /// The columns asked for that the source actually has.
    pub fn present_in(self, schema: &Schema) -> Columns {
        Columns {
            rgb: self.rgb && schema.rgb_bits.is_some(),
            intensity: self.intensity && schema.intensity,
            classification: self.classification && schema.classification,
            las_records: self.las_records,
        }
    }

    /// Bytes one point occupies in a chunk with these columns.
    pub fn bytes_per_point(self) -> usize {
        12 + 6 * usize::from(self.rgb)
            + 2 * usize::from(self.intensity)
            + usize::from(self.classification)
            // A LAS record is 20–67 bytes plus any extra bytes: 48 is a typical one.
            + 48 * usize::from(self.las_records)
    }
}
