//! zedi measures how much of a monument is missing, from the point cloud of a drone survey.
//!
//! The library is organised as a one-way pipeline: [`io`] opens a file as a source of records,
//! [`stream`] decodes it into [`cloud::PointChunk`]s on worker threads and hands them, in order
//! and with bounded memory, to a consumer; later stages consume that stream.

#![deny(unsafe_code)]
#![warn(missing_docs, unreachable_pub)]

pub mod clean;
pub mod cloud;
pub mod cluster;
pub mod damage;
pub mod error;
pub mod filter;
pub mod fit;
pub mod hough;
pub mod index;
pub mod io;
pub mod limits;
pub mod memory;
pub mod pipeline;
pub mod profile;
pub mod report;
pub mod reservoir;
pub(crate) mod rng;
pub mod stream;
pub mod survey;
pub mod synth;
pub mod volume;
pub mod voxels;

pub use error::{Error, Result};
