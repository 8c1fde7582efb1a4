//! Model fitting: planes by MSAC with a least-squares refit.

mod msac;
mod plane;

pub use msac::{fit_plane_msac, MsacParams, PlaneFit};
pub use plane::{least_squares_plane, Plane};
