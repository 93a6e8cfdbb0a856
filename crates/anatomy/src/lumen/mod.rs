//! Lumen queries: signed distance to the vessel wall and the outward wall normal.
//!
//! The simulator asks these for every rod node at every solver iteration, so the concrete
//! indexes here precompute what they can. The [`Lumen`] trait is all that `physics` sees,
//! so the mechanics can also run in analytic tubes.

use glam::DVec3;

/// The wall as seen from one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallSample {
    /// Signed distance to the wall, mm: negative inside the lumen, positive outside.
    pub signed_distance_mm: f64,
    /// Unit outward wall normal (direction of increasing signed distance).
    pub normal: DVec3,
}

/// Anything that can say where the vessel wall is.
pub trait Lumen: Sync {
    /// Signed distance (mm, negative inside) and outward normal at `p_mm`.
    fn wall(&self, p_mm: DVec3) -> WallSample;
}

mod bvh;
mod case_lumen;
mod centerline;
mod grid;
mod mesh_sdf;
mod tube;

pub use case_lumen::CaseLumen;
pub use centerline::{CenterlineIndex, CenterlineLocation};
pub use grid::GridStats;
pub use mesh_sdf::MeshLumen;
pub(crate) use tube::RoundCone;
pub use tube::{brute_force_wall, TubeLumen, TubeLumenParams};
