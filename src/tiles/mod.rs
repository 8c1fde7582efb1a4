//! The horizontal grid a cloud is cut into: per-voxel statistics (a column of the grid: count,
//! mean and spread of z, lowest and highest z), and tiles of whole cells for neighbourhood work.

mod voxels;

pub use voxels::{CellStats, ColumnCounts, GridSummary, VoxelGrid};
