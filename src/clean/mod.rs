//! Cleaning a survey cloud down to the monument (placeholder: see `tiled`).

pub mod tiled;
