//! The in-memory shape of points: chunks in structure-of-arrays form, what columns a cloud carries,
//! and its bounding box.

mod bounds;
mod chunk;
mod schema;

pub use bounds::Bounds;
pub use chunk::{reserve, PointChunk};
pub use schema::{Columns, CoordKind, Schema};
